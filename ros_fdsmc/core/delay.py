"""Dead time as a delay line of whole control periods.

A torque commanded at sample ``k`` (time ``k h``) reaches the joints at sample ``k + d``, where
``L = d h``. Before ``t = 0`` the history is zero (``tau = 0``), so the joints see no torque on
``[0, L)`` and the first commanded torque from ``t = L`` on (the paper's history: theta =
dtheta = 0 and tau = 0 for t < 0).
"""

from __future__ import annotations

from collections import deque


class DelayLine:
    """FIFO of ``depth`` samples, initially zero.

    Parameters
    ----------
    depth : int
        Dead time in control periods, ``d = L / h >= 0``.
    width : int
        Values per sample (2 joints).
    """

    def __init__(self, depth: int, width: int = 2) -> None:
        if depth < 0:
            raise ValueError("`depth` must be >= 0")
        self.depth = depth
        self.width = width
        self._buf: deque[tuple[float, ...]] = deque([(0.0,) * width] * depth)

    def push(self, sample: tuple[float, ...]) -> tuple[float, ...]:
        """Insert the sample commanded now; return the one commanded ``depth`` samples ago."""
        if self.depth == 0:
            return sample
        self._buf.append(sample)
        return self._buf.popleft()

    def pending(self) -> list[tuple[float, ...]]:
        """The samples in flight, oldest first (``depth`` of them)."""
        return list(self._buf)
