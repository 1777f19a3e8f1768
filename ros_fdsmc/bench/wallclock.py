"""Wall-clock mode: period jitter and deadline misses of a run on one host.

:func:`wall_runs` runs the graph ``sync-nominal`` with the FDSMC, ``--clock wall``, no bag,
for :data:`WALL_DURATION` s (the target's 60 s), three times, and reads every node's schedule
from its record (:mod:`ros_fdsmc.core.wall_clock`); the figures are medians over the runs of
:func:`ros_fdsmc.analysis.wall_timing.timing_metrics`:

``wallclock_jitter_p99_us``
    the worst node's 99th percentile of the period jitter ``|(start_k - start_(k-1)) - h|``;
``wallclock_miss_fraction``
    deadline misses (ticks started when the next was due) over all ticks of all nodes.

Both keys share the same runs (measured once per bench invocation).
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

import numpy as np

from ros_fdsmc.analysis.wall_timing import timing_metrics
from ros_fdsmc.launch import GraphOptions, run_graph
from ros_fdsmc.protocol.topology import nodes_for

#: Simulated (= wall) seconds of each run.
WALL_DURATION = 60.0
#: Runs whose medians are reported.
RUNS = 3
_CACHE: dict[int, list[dict]] = {}


def wall_runs(runs: int = RUNS, duration: float = WALL_DURATION) -> list[dict]:
    """``runs`` wall-clock runs; their timing metrics (cached per ``runs``)."""
    if runs in _CACHE:
        return _CACHE[runs]
    out = []
    for _ in range(runs):
        with tempfile.TemporaryDirectory(prefix="fdsmc_wall_") as tmp:
            opts = GraphOptions(scenario="sync-nominal", controller="fdsmc", duration=duration,
                                clock="wall", log_dir=tmp)
            run_graph(opts)
            sc = opts.build_scenario()
            schedules = {}
            for spec in nodes_for(sc):
                with np.load(Path(tmp) / f"{spec.name}.npz") as z:
                    schedules[spec.name] = z["schedule"]
            out.append(timing_metrics(schedules, round(sc.control_period * 1e9)))
    _CACHE[runs] = out
    return out


def wallclock_jitter_p99_us(repeats: int) -> float:
    """Median over :data:`RUNS` runs of the worst node's period-jitter p99 (µs)."""
    return statistics.median(m["period_jitter_p99_us"] for m in wall_runs(min(RUNS, repeats)))


def wallclock_miss_fraction(repeats: int) -> float:
    """Median over :data:`RUNS` runs of the fraction of ticks that missed their deadline."""
    return statistics.median(m["miss_fraction"] for m in wall_runs(min(RUNS, repeats)))


FIGURES = {"wallclock_jitter_p99_us": wallclock_jitter_p99_us,
           "wallclock_miss_fraction": wallclock_miss_fraction}
