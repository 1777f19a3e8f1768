"""Dead time as a delay line of whole control periods: one ring buffer, scalar or batched.

A torque commanded at sample ``k`` (time ``k h``) reaches the joints at sample ``k + d``, where
``L = d h``. Before ``t = 0`` the history is zero (``tau = 0``), so the joints see no torque on
``[0, L)`` and the first commanded torque from ``t = L`` on (the paper's history: theta =
dtheta = 0 and tau = 0 for t < 0).

:func:`ring_exchange` is the one delay-line primitive: the scalar :class:`DelayLine` (reference
simulation, controller's commands in flight), its batched form (one depth per robot, the chaos
sweep) and the Lyapunov map's ring held inside the perturbed state all call it.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def ring_exchange(ring: Any, k: int, sample: Any, d: Any) -> Any:
    """Store command ``u[k]`` in a ring of ``R`` slots and return ``u[k - d]``.

    Parameters
    ----------
    ring : list or ndarray, shape (R, ...)
        Slot ``j mod R`` holds ``u[j]``; initially the zero history. Needs ``R >= max(d)``.
        Written in place (a numpy ring may be a view into a larger state).
    k : int
        Sample index of ``sample`` (0, 1, 2, ... without gaps).
    sample : tuple or ndarray
        ``u[k]``: a tuple of floats (scalar line) or an array of the ring's slot shape.
    d : int or ndarray of int, shape (B,)
        Delay in periods; an array gives each row ``b`` of a batched ring ``(R, B, w)`` its
        own delay.

    Returns
    -------
    The value commanded ``d`` samples ago (a copy for numpy rings; ``sample`` itself for
    ``d = 0``).

    Notes
    -----
    Read before write: slot ``(k - d) mod R`` was last written at ``k - d`` (the next write to
    it is at ``k - d + R >= k``, after the read), so ``R = max(d)`` slots suffice.
    """
    R = len(ring)
    if isinstance(d, np.ndarray):
        out = ring[(k - d) % max(R, 1), np.arange(d.size)] if R else np.array(sample)
        now = d == 0
        if now.any():
            out[now] = sample[now]
        if R:
            ring[k % R] = sample
        return out
    if d == 0:
        return sample
    out = ring[(k - d) % R]
    if isinstance(ring, np.ndarray):
        out = out.copy()
    ring[k % R] = sample
    return out


class DelayLine:
    """FIFO of ``depth`` samples, initially zero (a :func:`ring_exchange` ring).

    Parameters
    ----------
    depth : int or array_like of int, shape (B,)
        Dead time in control periods, ``d = L / h >= 0``; one per robot when ``batch`` rows.
    width : int
        Values per sample (2 joints).
    batch : int, optional
        Number of robots: samples are then ndarrays of shape (B, width) and ``depth`` may
        differ per robot. Without it samples are tuples of ``width`` floats.
    """

    def __init__(self, depth: Any, width: int = 2, batch: int | None = None) -> None:
        self.width = width
        self.k = 0
        if batch is None:
            if int(depth) < 0:
                raise ValueError("`depth` must be >= 0")
            self.depth: Any = int(depth)
            self._ring: Any = [(0.0,) * width] * self.depth
        else:
            d = np.broadcast_to(np.asarray(depth, dtype=np.int64), (batch,)).copy()
            if (d < 0).any():
                raise ValueError("`depth` must be >= 0")
            self.depth = d
            self._ring = np.zeros((int(d.max()), batch, width))

    def push(self, sample: Any) -> Any:
        """Insert the sample commanded now; return the one commanded ``depth`` samples ago."""
        out = ring_exchange(self._ring, self.k, sample, self.depth)
        self.k += 1
        return out

    def pending(self) -> list[tuple[float, ...]]:
        """The samples in flight, oldest first (``depth`` of them; scalar lines only)."""
        d = self.depth
        if d == 0:
            return []
        s = self.k % d
        return self._ring[s:] + self._ring[:s]
