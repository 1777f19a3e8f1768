"""Speed figures of the analysis library.

``rosenstein_1e5_s``: wall seconds of :func:`~ros_fdsmc.analysis.rosenstein.rosenstein` with
its defaults on 10⁵ samples of the Lorenz x coordinate (dt = 0.01); target <= 10 s. The
series is integrated once per process (not timed).
"""

from __future__ import annotations

import functools
import statistics
import time
from collections.abc import Callable

import numpy as np

from ros_fdsmc.analysis.reference_systems import lorenz_series
from ros_fdsmc.analysis.rosenstein import rosenstein

N_SAMPLES = 100_000
DT = 0.01


@functools.cache
def _lorenz_x() -> np.ndarray:
    """10⁵ samples of Lorenz x at dt = 0.01 (rtol 1e-9: the timing does not depend on it)."""
    return lorenz_series(N_SAMPLES, DT, rtol=1e-9)[:, 0]


def rosenstein_1e5_s(repeats: int) -> float:
    """Median wall time (s) of ``rosenstein(x, 0.01)`` on 10⁵ Lorenz samples."""
    x = _lorenz_x()
    times = []
    for _ in range(max(1, int(repeats))):
        t0 = time.perf_counter()
        rosenstein(x, DT)
        times.append(time.perf_counter() - t0)
    return float(statistics.median(times))


FIGURES: dict[str, Callable[[int], float]] = {"rosenstein_1e5_s": rosenstein_1e5_s}
