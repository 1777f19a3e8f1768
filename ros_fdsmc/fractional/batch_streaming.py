"""Streaming Grünwald–Letnikov differintegral vectorised over many channels with their own order.

:class:`BatchedStreamingGL` is :class:`~ros_fdsmc.fractional.StreamingDifferintegral`
(``kind='gl'``, ``method='fast'``) for ``C`` channels at once, where channel ``c`` has its own
order ``q[c]``. Every channel uses the same near field (``n0`` weights of
:func:`~ros_fdsmc.fractional.weights.gl_weights`) and the same exponential far field
(:func:`~ros_fdsmc.fractional.soe.gl_tail_exponentials`, sized for the same ``max_history``)
as the scalar operator of that order, so channel ``c`` equals a scalar operator of order
``q[c]`` up to rounding (≲ 1e-13 relative to max|output|, tests/atlas).

The far field only reads samples at least ``n0`` steps old, so it is computed in blocks of
``n0`` steps by matrix products (state -> next ``n0`` outputs, the block's inputs -> outputs
through the Toeplitz matrix of ``sum_i c_i x_i^m``, inputs -> state after the block) instead of
``n0`` one-pole updates of all ``J`` poles, at BLAS speed. The two ``n0 x J`` maps between the
``J`` pole states and a block of ``n0`` samples are numerically of low rank (exponentials
``x_i^j`` sampled on only ``n0`` points): each is applied through its singular value
decomposition truncated at :data:`RANK_TOL` relative, after scaling every pole by the size its
state can reach (``min(1 / s_i, max_history)`` for a bounded input), so the truncation is below
the rounding of the products themselves. 15-18 of ``J`` ≈ 150-220 singular values are kept:
less than half the operations of the full products. The near field (``n0`` taps, including the
newest sample) is split the same way: its taps on the samples before the current block join the
block's Toeplitz product (one ``n0 x n0`` matrix, no extra cost), so each step sums only the
samples of its own block so far (``n0 / 2`` on average).

The whole part ``m = floor(q)`` must be the same for every channel (the FDSMC's ``lam`` and
``-lam`` each satisfy this for ``lam`` in (0, 1)).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ros_fdsmc.errors import ParameterError
from ros_fdsmc.fractional.schemes import check_dt, check_q, split_order
from ros_fdsmc.fractional.soe import gl_tail_exponentials
from ros_fdsmc.fractional.weights import gl_weights

#: Column padding of the far field's matrix products.
PAD = 16
#: Singular values of the far field's block maps kept: those above this fraction of the largest
#: (of the pole-scaled maps; see the module docstring). 1e-16 keeps 15 and 18 of the ~170 and
#: moves the outputs by <= 2e-16 of max|output| from the full products (1e-15 would move them
#: by 3e-15; tests/atlas).
RANK_TOL = 1e-16


def _low_rank(a: np.ndarray, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``a ≈ P @ Q`` with ``P`` (m, r), ``Q`` (r, n): the SVD of ``diag(left) a diag(right)``
    truncated at :data:`RANK_TOL`, unscaled."""
    # gesvd: the divide-and-conquer driver's small singular values have a noise floor near
    # 1e-16 relative, above the truncation level
    u, sv, vt = scipy.linalg.svd(left[:, None] * a * right[None, :], full_matrices=False,
                                 lapack_driver="gesvd")
    r = max(1, int((sv > RANK_TOL * sv[0]).sum()))
    return (u[:, :r] * sv[:r]) / left[:, None], vt[:r] / right[None, :]


class BatchedStreamingGL:
    """``D^q`` (Grünwald–Letnikov, full memory from t = 0) of ``C`` channels, one sample each.

    Parameters
    ----------
    q : array_like, shape (C,)
        Order of each channel, in (-2, 2), all with the same ``floor(q)``.
    dt : float
        Sample period (s).
    near_field : int
        ``n0``, as in the scalar operator (default 64).
    max_history : int
        History the far field is sized for (samples), as in the scalar operator (default 1e8).

    Raises
    ------
    ParameterError
        An order out of range, or orders with different whole parts.
    """

    def __init__(self, q, dt: float, *, near_field: int = 64, max_history: int = 10**8) -> None:
        q = np.atleast_1d(np.asarray(q, dtype=float))
        for v in np.unique(q):
            check_q(float(v))
        self.dt = check_dt(dt)
        parts = {split_order(float(v))[0] for v in np.unique(q)}
        if len(parts) != 1:
            raise ParameterError(f"orders `q` = {sorted(set(q.tolist()))} must share floor(q)")
        self.m = parts.pop()
        self.q = q
        self.channels = C = q.size
        self._scale = np.array([dt ** -float(v) for v in q])
        r = np.array([split_order(float(v))[1] for v in q])
        self._has_frac = bool(np.any(r > 0.0))
        if np.any(r > 0.0) and np.any(r == 0.0):
            raise ParameterError("orders `q` mix whole and fractional values")
        self._prev = np.zeros(C)
        self._acc = [np.zeros(C) for _ in range(max(0, -self.m))]
        if self._has_frac:
            self._build_far(r, near_field, max_history)

    def _build_far(self, r: np.ndarray, n0: int, max_history: int) -> None:
        C = self.channels
        self._n0 = n0
        self._n = 0
        self._len = n0 + 1
        self._width = -(-C // PAD) * PAD  # padded channel count (see _block)
        self._buf = np.zeros((2 * self._len, self._width))
        self._pos = 0
        self._window = self._buf[1 : 1 + self._len]
        self._near = np.zeros((n0 + 1, C))
        self._far = np.zeros((n0, C))
        self._groups = []
        values = np.unique(r)
        for v in values:
            soe, near = gl_tail_exponentials(float(v), n0, max_history), gl_weights(float(v), n0)
            cols = slice(None) if len(values) == 1 else np.flatnonzero(r == v)
            self._near[1:, cols] = near[::-1, None]
            x, c = soe.pole, soe.coef
            j = np.arange(n0)
            pw = x[None, :] ** (j[:, None] + 1)  # (K, J): x_i^(j+1)
            to_far = pw * c[None, :]  # far[j] from the state before the block
            w = np.concatenate([[c.sum()], to_far[:-1].sum(axis=1)])  # sum_i c_i x_i^m
            lag = j[:, None] - j[None, :]
            toeplitz = np.where(lag >= 0, w[np.clip(lag, 0, None)], 0.0)  # (K, K)
            # plus the near field's taps on the samples before the block (see _fractional):
            # output j of the block takes w_(j + n0 - p) of old sample p > j
            taps = np.where(lag < 0, near[np.clip(j[:, None] + n0 - j[None, :], 0, n0 - 1)], 0.0)
            toeplitz = toeplitz + taps
            to_state = x[:, None] ** (n0 - 1 - j[None, :])  # (J, K)
            reach = np.minimum(1.0 / soe.rate, float(max_history))  # a state's size
            ones = np.ones(n0)
            far_maps = _low_rank(to_far, ones, reach)  # (K, r) @ (r, J)
            state_maps = _low_rank(to_state, 1.0 / reach, ones)  # (J, r) @ (r, K)
            width = self._width if len(values) == 1 else -(-len(cols) // PAD) * PAD
            J = len(x)
            buf = {name: np.zeros(shape) for name, shape in (
                ("state", (J, width)), ("state_in", (J, width)), ("far", (n0, width)),
                ("near_in", (n0, width)), ("padded", (n0, width)),
                ("rf", (far_maps[1].shape[0], width)), ("rs", (state_maps[1].shape[0], width)))}
            self._groups.append((cols, far_maps, toeplitz, state_maps, x[:, None] ** n0, buf))
        self._shared = len(values) == 1
        if self._shared:
            self._near_vec = self._near[:, 0].copy()
        else:
            self._near_groups = [(cols, self._near[:, cols[0]].copy(),
                                  np.zeros((n0 + 1, g[5]["state"].shape[1])))
                                 for cols, g in zip([g[0] for g in self._groups], self._groups,
                                                    strict=True)]

    def _block(self, old: np.ndarray) -> None:
        """Far field of the next ``n0`` samples, whose far inputs ``old`` (n0, C) are known.

        The matrix products run on column counts padded to a multiple of :data:`PAD`: with
        OpenBLAS that keeps every column off the edge kernels, so a channel's value does not
        depend on how many channels the batch has (tests/atlas checks this bit for bit).
        """
        for cols, (pf, qf), toeplitz, (ps, qs), decay, buf in self._groups:
            state = buf["state"]
            if self._shared:
                padded = old
            else:
                padded = buf["padded"]
                padded[:, : len(cols)] = old[:, cols]
            # in place, into buffers kept from block to block (fresh arrays of this size cost
            # page faults): far = pf qf state + toeplitz padded, state = decay state + ps qs padded
            far = np.matmul(pf, np.matmul(qf, state, out=buf["rf"]), out=buf["far"])
            far += np.matmul(toeplitz, padded, out=buf["near_in"])
            state *= decay
            state += np.matmul(ps, np.matmul(qs, padded, out=buf["rs"]), out=buf["state_in"])
            if self._shared:
                self._far = far
            else:
                self._far[:, cols] = far[:, : len(cols)]

    def update(self, x: np.ndarray) -> np.ndarray:
        """Take sample ``f[n]`` of every channel (shape (C,)) and return ``D^q f`` at ``n dt``.

        No finiteness check (the batched simulators freeze a diverged member and feed it
        zeros); a non-finite channel never touches the others.
        """
        g = x
        if self.m == 1:
            g = x - self._prev
            self._prev = x.copy()
        for i in range(len(self._acc)):
            self._acc[i] = self._acc[i] + g
            g = self._acc[i]
        if self._has_frac:
            g = self._fractional(g)
        return self._scale * g

    def _fractional(self, g: np.ndarray) -> np.ndarray:
        n, n0 = self._n, self._n0
        self._n = n + 1
        j = n % n0
        if j == 0:  # the far field only reads samples at least n0 steps old
            self._block(self._window[1:])
        i, ln = self._pos, self._len
        buf = self._buf
        C = self.channels
        buf[i, :C] = g
        buf[i + ln, :C] = g
        self._pos = i + 1 if i + 1 < ln else 0
        window = self._window = buf[i + 1 : i + 1 + ln]
        # the near field's taps on the samples of this block so far (j + 1 of them, the newest
        # last); those on the samples before the block are in the far field's block product
        r = n0 - j
        if self._shared:  # one BLAS product over the padded columns (see _block)
            near = self._near_vec[r:] @ window[r:]
        else:  # the same product per order, on its columns gathered and padded
            near = np.empty(C)
            for cols, vec, sub in self._near_groups:
                sub[r:, : len(cols)] = window[r:, cols]
                near[cols] = (vec[r:] @ sub[r:])[: len(cols)]
        return near[:C] + self._far[j, :C]
