"""Streaming differintegral: one new sample in, the current value of ``D^q f`` out.

The output at sample n equals :func:`~ros_fdsmc.fractional.series.differintegral` at sample n
for the same ``kind`` (up to rounding for ``method='direct'``, up to the exponential-sum error
≲ 1e-12 relative for ``method='fast'``). The memory is the full history from t = 0.

``method='fast'`` factorises the generating function (Lubich 1986 notation)

    (1 - z)**q = (1 - z)**m * (1 - z)**r,   m = floor(q), 0 <= r < 1,

(times ``(3/2)**q (1 - z/3)**q`` for the BDF2 schemes, a 40-tap FIR filter). ``(1 - z)**m`` is a
difference (m = 1) or one or two running sums (m = -1, -2), exact. ``(1 - z)**r`` is split into a
near field — the last ``n0`` weights, summed directly — and a far field whose weights are a sum of
exponentials (:mod:`~ros_fdsmc.fractional.soe`, after Lubich & Schädle 2002 and Jiang et al.
2017), each term a one-pole recursive filter fed with the sample ``n0`` steps back. Cost and
memory per step are O(n0 + J) with J ≈ 4 (log N + 37 / (1 + r)) poles sized for a history of
``max_history`` samples: constant in the history length, logarithmic in the size it is built for.

``method='direct'`` keeps the whole history and evaluates the O(n) convolution sum each step.
"""

from __future__ import annotations

import math

import numpy as np

from ros_fdsmc.core.validate import positive_int
from ros_fdsmc.errors import DataError
from ros_fdsmc.fractional.schemes import (
    check_dt,
    check_kind,
    check_method,
    check_q,
    split_order,
    start_coefficients,
    start_slope,
    three_point,
)
from ros_fdsmc.fractional.soe import gl_tail_exponentials
from ros_fdsmc.fractional.weights import bdf2_factor, bdf2_weights, gl_weights


class _Fir:
    """``out[n] = sum_k taps[k] u[n-k]`` with a doubled ring buffer (contiguous window)."""

    def __init__(self, taps: np.ndarray, channels: int) -> None:
        self._rev = np.ascontiguousarray(taps[::-1])
        self._len = len(taps)
        self._buf = np.zeros((2 * self._len, channels))
        self._pos = 0

    def __call__(self, u: np.ndarray) -> np.ndarray:
        i, n = self._pos, self._len
        buf = self._buf
        buf[i] = u
        buf[i + n] = u
        self._pos = i + 1 if i + 1 < n else 0
        return self._rev @ buf[i + 1 : i + 1 + n]


class _Difference:
    """``(1 - z)``: ``u[n] - u[n-1]`` with ``u[-1] = 0``."""

    def __init__(self, channels: int) -> None:
        self._prev = np.zeros(channels)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        out = u - self._prev
        self._prev = u.copy()
        return out


class _RunningSum:
    """``(1 - z)**-1``: ``sum_{k <= n} u[k]``."""

    def __init__(self, channels: int) -> None:
        self._acc = np.zeros(channels)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        self._acc = self._acc + u
        return self._acc


class _FastFractional:
    """``(1 - z)**r``, 0 < r < 1: exact near field of ``n0`` weights + exponential far field."""

    def __init__(self, r: float, n0: int, max_history: int, channels: int) -> None:
        soe = gl_tail_exponentials(r, n0, max_history)
        near = gl_weights(r, n0)
        # window = [g[n-n0], g[n-n0+1], ..., g[n]]; the oldest feeds the far field only
        self._near = np.concatenate([[0.0], near[::-1]])
        self._len = n0 + 1
        self._buf = np.zeros((2 * self._len, channels))
        self._pos = 0
        self._pole = soe.pole[:, None].copy()
        self._coef = soe.coef.copy()
        self._state = np.zeros((len(soe.pole), channels))
        self.n_poles = len(soe.pole)

    def __call__(self, g: np.ndarray) -> np.ndarray:
        i, n = self._pos, self._len
        buf = self._buf
        buf[i] = g
        buf[i + n] = g
        self._pos = i + 1 if i + 1 < n else 0
        window = buf[i + 1 : i + 1 + n]
        state = self._state
        state *= self._pole
        state += window[0]
        return self._near @ window + self._coef @ state


class _DirectConvolution:
    """``sum_{k=0}^{n} omega_k u[n-k]`` over the whole stored history (O(n) per step)."""

    def __init__(self, weights, channels: int) -> None:
        self._weights_of = weights
        self._cap = 1024
        self._w = weights(self._cap)
        self._hist = np.zeros((self._cap, channels))
        self._n = 0

    def __call__(self, u: np.ndarray) -> np.ndarray:
        n = self._n
        if n == self._cap:
            self._cap *= 2
            self._w = self._weights_of(self._cap)
            hist = np.zeros((self._cap, self._hist.shape[1]))
            hist[:n] = self._hist
            self._hist = hist
        self._hist[n] = u
        self._n = n + 1
        return self._w[n::-1] @ self._hist[: n + 1]


class StreamingDifferintegral:
    """Differintegral ``D^q`` of a sampled signal, one sample at a time, full memory from t = 0.

    Parameters
    ----------
    q : float
        Order in the open interval (-2, 2) (whole orders allowed; q = 0 is the identity).
    dt : float
        Sample period (s), > 0.
    channels : int
        Number of independent channels (e.g. 2 for the robot's two joints).
    kind : {'gl', 'rl', 'caputo'}
        Scheme, as in :func:`~ros_fdsmc.fractional.series.differintegral`; see
        :mod:`~ros_fdsmc.fractional.schemes` for definitions and orders.
    method : {'fast', 'direct'}
        ``'fast'``: constant cost per step (near field + sum of exponentials), agreeing with
        ``'direct'`` to ≲ 1e-12 relative to max|output|. ``'direct'``: the exact O(n) sum.
    near_field : int
        Number of most recent samples convolved directly by the fast method (``n0``).
    max_history : int
        History length (samples) the fast method's accuracy is sized for; longer runs keep
        working with slowly growing error (see :mod:`~ros_fdsmc.fractional.soe`).

    Raises
    ------
    ParameterError
        Any parameter out of range or unknown.

    Examples
    --------
    >>> op = StreamingDifferintegral(0.7, 1e-3, channels=2)
    >>> y = op.update([0.0, 1.0])
    """

    def __init__(
        self,
        q: float,
        dt: float,
        *,
        channels: int = 1,
        kind: str = "gl",
        method: str = "fast",
        near_field: int = 64,
        max_history: int = 10**8,
    ) -> None:
        self.q = check_q(q)
        self.dt = check_dt(dt)
        self.channels = positive_int("channels", channels)
        self.kind = check_kind(kind)
        self.method = check_method(method)
        self.near_field = positive_int("near_field", near_field)
        self.max_history = positive_int("max_history", max_history)
        self._shape = (self.channels,)
        self._scale = self.dt**-self.q
        if self.kind != "gl" and self.method == "fast":
            self._scale *= 1.5**self.q  # the (3/2)**q of the BDF2 generating function
        self._corrected = self.kind != "gl"
        if self._corrected:
            self._a0, self._a1 = start_coefficients(self.q, self.kind)
            # value at t = 0 for 'rl', q > 0: dt**-q * omega_0 * f[0] (omega_0 = (3/2)**q)
            self._first = self.dt**-self.q * float(bdf2_weights(self.q, 1)[0])
        self.n_poles = 0
        self.reset()

    @property
    def n_samples(self) -> int:
        """Number of samples taken since construction or the last :meth:`reset`."""
        return self._n

    def reset(self) -> None:
        """Forget the whole history (back to t = 0)."""
        self._n = 0
        self._f0 = np.zeros(self.channels)
        self._slope = np.zeros(self.channels)
        self._x1 = np.zeros(self.channels)
        self._stages = self._build_stages()

    def _build_stages(self) -> list:
        q, ch = self.q, self.channels
        if q == 0.0:
            return []
        if self.method == "direct":
            weights = gl_weights if self.kind == "gl" else bdf2_weights
            return [_DirectConvolution(lambda n: weights(q, n), ch)]
        stages: list = []
        if self._corrected:
            stages.append(_Fir(bdf2_factor(q), ch))
        m, r = split_order(q)
        if m == 1:
            stages.append(_Difference(ch))
        for _ in range(-m):
            stages.append(_RunningSum(ch))
        if r > 0.0:
            fast = _FastFractional(r, self.near_field, self.max_history, ch)
            self.n_poles = fast.n_poles
            stages.append(fast)
        return stages

    def update(self, x: object) -> np.ndarray:
        """Take sample ``f[n]`` and return ``D^q f`` at ``t = n * dt``.

        Parameters
        ----------
        x : array_like, shape (channels,)
            The new sample (a scalar is accepted when ``channels == 1``).

        Returns
        -------
        numpy.ndarray, shape (channels,)

        Raises
        ------
        DataError
            ``x`` of the wrong shape or not finite; the state is left unchanged.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != self._shape:
            if x.size != self.channels:
                raise DataError(
                    f"sample of shape {x.shape} does not match channels = {self.channels}"
                )
            x = x.reshape(self._shape)
        if not all(map(math.isfinite, x.tolist())):
            raise DataError(f"non-finite sample {x.tolist()} rejected; state unchanged")
        n = self._n
        self._n = n + 1
        if not self._stages:  # q == 0: identity
            return x.copy()
        if not self._corrected:
            g = x
            for stage in self._stages:
                g = stage(g)
            return self._scale * g
        # 'rl' / 'caputo': convolve f - p, p(t) = f0 + s t, then add D^q p exactly
        g = self._residual(n, x)
        for stage in self._stages:
            g = stage(g)
        if n == 0:
            if self.q > 0.0 and self.kind == "rl":
                return self._first * x
            return np.zeros(self.channels)
        t = n * self.dt
        return (
            self._scale * g
            + (self._a0 * t**-self.q) * self._f0
            + (self._a1 * t ** (1.0 - self.q)) * self._slope
        )

    def _residual(self, n: int, x: np.ndarray) -> np.ndarray:
        """``f[n] - f0 - s t_n``, learning ``f0`` at n = 0 and the slope ``s`` at n = 1.

        For Caputo 1 < q < 2 the slope is re-estimated from three samples at n = 2
        (:func:`~ros_fdsmc.fractional.schemes.start_slope`), and the stages are rebuilt and
        fed samples 0 and 1 again with it, as the batch scheme does.
        """
        if n == 0:
            self._f0 = x.copy()
            self._x1 = x.copy()
            return np.zeros(self.channels)
        if n == 1:
            self._x1 = x.copy()
            self._slope = start_slope(np.stack([self._f0, x]), self.dt, False)
        elif n == 2 and three_point(self.q, self.kind):
            self._slope = start_slope(np.stack([self._f0, self._x1, x]), self.dt, True)
            self._stages = self._build_stages()
            for g in (np.zeros(self.channels), self._x1 - self._f0 - self._slope * self.dt):
                for stage in self._stages:
                    g = stage(g)
        return x - self._f0 - self._slope * (n * self.dt)

    def update_block(self, x: object) -> np.ndarray:
        """Feed samples ``x`` of shape (m, channels) (or (m,) for one channel) in order.

        Returns
        -------
        numpy.ndarray, shape (m, channels)
            The outputs of :meth:`update` for each sample.
        """
        arr = np.asarray(x, dtype=float)
        arr = arr.reshape(arr.shape[0], -1) if arr.ndim else arr.reshape(1, 1)
        out = np.empty((arr.shape[0], self.channels))
        for i in range(arr.shape[0]):
            out[i] = self.update(arr[i])
        return out
