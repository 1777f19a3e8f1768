"""Speed of the streaming differintegral (fast method) after short and long histories.

``fractional_update_us_1e3`` and ``fractional_update_us_1e6``: mean wall time (µs) of one
:meth:`~ros_fdsmc.fractional.StreamingDifferintegral.update` with 2 channels, q = 0.7, kind 'gl',
method 'fast', dt = 1 ms, timed over a block of 2000 updates after 10**3 or 10**6 samples of
history; the figure is the median over ``repeats`` blocks. A full-memory method with cost
independent of the history gives a ratio near 1 (target ≤ 3). Feeding the 10**6 samples of
history takes about 10 s.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable

import numpy as np

from ros_fdsmc.fractional import StreamingDifferintegral

BLOCK = 2000
DT = 1e-3


def _sample(i: int) -> np.ndarray:
    t = i * DT
    return np.array([math.sin(3.0 * t), math.cos(2.0 * t)])


def update_us(history: int, repeats: int) -> float:
    """Median over ``repeats`` blocks of the mean µs per update after ``history`` samples."""
    op = StreamingDifferintegral(0.7, DT, channels=2, kind="gl", method="fast")
    samples = [_sample(i) for i in range(BLOCK)]
    for i in range(history):
        op.update(samples[i % BLOCK])
    results = []
    for _ in range(max(1, int(repeats))):
        start = time.perf_counter()
        for x in samples:
            op.update(x)
        results.append((time.perf_counter() - start) / BLOCK * 1e6)
    return statistics.median(results)


FIGURES: dict[str, Callable[[int], float]] = {
    "fractional_update_us_1e3": lambda repeats: update_us(10**3, repeats),
    "fractional_update_us_1e6": lambda repeats: update_us(10**6, repeats),
}
