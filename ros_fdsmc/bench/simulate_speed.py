"""Speed of the reference simulation (master + slave, and a batch of 256 robots) and the
memory ``ros-fdsmc simulate`` needs per simulated second.

``simulate_rss_mb_per_sim_s``: peak resident memory of ``ros-fdsmc simulate --duration`` 600 s
minus that of 60 s (default scenario: sync-nominal, FDSMC), divided by the 540 s between them
(MB = 10^6 B per simulated second). Each run is its own process, its peak its own ``VmHWM``
(what ``/usr/bin/time -f %M`` reports): the slope leaves out the fixed cost of the
imports (about 110 MB, mostly scipy) and counts what grows with the run, its stored samples or
the torque spectrum's work arrays, whichever is larger.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from statistics import median

import numpy as np


def reference_steps_per_s(repeats: int) -> float:
    """Master + slave control steps per second (sync-nominal, PD slave, 5 s runs)."""
    from ros_fdsmc.sim import build_scenario, simulate

    sc = build_scenario("sync-nominal", duration=5.0, controller={"type": "pd"})
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate(sc)
        rates.append(sc.n_steps / (time.perf_counter() - t0))
    return median(rates)


def batch_robot_steps_per_s(repeats: int) -> float:
    """Robot-steps per second of :func:`simulate_pd_batch` at batch 256 (2 s runs)."""
    from ros_fdsmc.sim.batch import simulate_pd_batch

    L = 0.001 * (1 + np.arange(256) % 30)
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate_pd_batch(L, 2.0, record_every=10)
        rates.append(256 * 2000 / (time.perf_counter() - t0))
    return median(rates)


#: Simulated durations (s) of the two runs whose peak RSS gives the slope.
RSS_DURATIONS = (60.0, 600.0)
#: Repetitions of the memory figure at most (a peak RSS varies little from run to run).
RSS_REPEATS = 3


#: Runs ``ros-fdsmc ARGS`` in this interpreter and prints its peak RSS (``VmHWM``, KiB) last on
#: stderr. Not the parent's ``ru_maxrss`` of the child: Linux carries the forking process's
#: peak into the child's across fork and exec, so a child of a large bench process would
#: report the bench's own size.
_PEAK_SCRIPT = """
import sys
from ros_fdsmc.cli import main
rc = main(sys.argv[1:])
with open("/proc/self/status") as fh:
    kib = next(int(line.split()[1]) for line in fh if line.startswith("VmHWM:"))
print(f"VmHWM {kib}", file=sys.stderr)
sys.exit(rc)
"""


def simulate_peak_rss_mb(duration: float) -> float:
    """Peak RSS (MB) of one ``ros-fdsmc simulate --duration DURATION --quiet`` process."""
    cmd = [sys.executable, "-c", _PEAK_SCRIPT, "simulate", "--duration", f"{duration:g}",
           "--quiet"]
    with tempfile.TemporaryFile() as err:  # a file, not a pipe: no child blocks on it
        rc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=err).returncode
        err.seek(0)
        lines = err.read().decode(errors="replace").strip().splitlines()
    if rc != 0 or not lines or not lines[-1].startswith("VmHWM "):
        raise RuntimeError(f"`ros-fdsmc {' '.join(cmd[3:])}` exited {rc}: "
                           f"{lines[-1] if lines else 'no message'}")
    return int(lines[-1].split()[1]) * 1024 / 1e6


def simulate_rss_mb_per_sim_s(repeats: int) -> float:
    """Peak-RSS slope of ``simulate`` (MB per simulated second) between
    :data:`RSS_DURATIONS`: median of ``min(repeats, RSS_REPEATS)`` pairs of runs."""
    short, long_ = RSS_DURATIONS
    slopes = []
    for _ in range(min(repeats, RSS_REPEATS)):
        slopes.append((simulate_peak_rss_mb(long_) - simulate_peak_rss_mb(short))
                      / (long_ - short))
    return median(slopes)


FIGURES = {
    "reference_steps_per_s": reference_steps_per_s,
    "batch_robot_steps_per_s": batch_robot_steps_per_s,
    "simulate_rss_mb_per_sim_s": simulate_rss_mb_per_sim_s,
}
