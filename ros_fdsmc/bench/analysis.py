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




#: Where the 100 s graph bag of ``analyze_100s_bag_s`` is kept between bench runs (it is the
#: setup, not the measurement: a run is deterministic, so the cached bag is the same bag).
BENCH_BAG = "bags/bench/sync-nominal-fdsmc-100s"


def _graph_bag_100s() -> str:
    """Record (once) a 100 s sync-nominal FDSMC graph run with ``ros-fdsmc run --bag``."""
    import subprocess
    import sys
    from pathlib import Path

    bag = Path(BENCH_BAG)
    if not (bag / "metadata.yaml").exists():
        print(f"bench: recording a 100 s graph run into {bag} (once)", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "ros_fdsmc", "run", "--scenario", "sync-nominal",
                        "--controller", "fdsmc", "--duration", "100", "--bag", str(bag),
                        "--force", "--quiet"], check=True, stdout=sys.stderr)
    return str(bag)


def analyze_100s_bag_s(repeats: int) -> float:
    """Median wall seconds of the full ``analyze`` (load, metrics, Lyapunov, figures, report)
    of a 100 s graph bag; target <= 15 s."""
    import tempfile

    from ros_fdsmc.analysis.run_analysis import analyze_result
    from ros_fdsmc.analysis.run_data import load_run

    bag = _graph_bag_100s()
    times = []
    for _ in range(max(1, min(int(repeats), 3))):
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            analyze_result(load_run(bag), out, source=bag)
            times.append(time.perf_counter() - t0)
    return float(statistics.median(times))


FIGURES: dict[str, Callable[[int], float]] = {
    "rosenstein_1e5_s": rosenstein_1e5_s,
    "analyze_100s_bag_s": analyze_100s_bag_s,
}
