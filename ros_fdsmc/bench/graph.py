"""Speed of the node graph (``ros-fdsmc run``): real-time factor, start-up, CPU per step.

Each measurement is a 10 s ``sync-nominal`` run through the launcher (the project's default
slave controller), timed by the clock node from ``/clock = t_0`` to ``/clock = t_n``
(``graph_rtf*``: process start-up and discovery excluded). ``graph_startup_s`` is the wall
time from calling the launcher to ``/clock = t_0`` (the first sample every robot has
published) in the default composition, no bag. ``graph_rtf_compose_<mode>`` runs each
composition with recording on, the modes interleaved in the same bench run so that they see
the same machine load. :func:`cpu_per_step_us` gives the table of docs/graph.md: CPU µs per
step per node (a container's CPU is shared evenly by its nodes' records).
"""

from __future__ import annotations

import tempfile
import time
from functools import lru_cache
from pathlib import Path
from statistics import median

from ros_fdsmc.launch.options import DEFAULT_COMPOSE
from ros_fdsmc.protocol.topology import DEFAULT_CLOCK_STRIDE

#: Simulated seconds per measurement.
DURATION_S = 10.0
#: ``--clock-stride`` of the measured runs (the clock node's default ``stride``).
CLOCK_STRIDE = DEFAULT_CLOCK_STRIDE
#: The compositions measured by ``graph_rtf_compose_<mode>``.
MODES = ("none", "sides", "all")


def _controller() -> str:
    from ros_fdsmc.sim.controllers import CONTROLLERS

    return "fdsmc" if "fdsmc" in CONTROLLERS else "pd"


def measure(compose: str = DEFAULT_COMPOSE, bag: bool = False, duration: float = DURATION_S,
            recorder_in_container: bool = False) -> dict[str, float | dict[str, float]]:
    """One run: ``rtf``, ``startup_s``, ``msgs_per_s`` and ``cpu_us`` (per node, CPU µs per
    step, a container's shared evenly; with ``recorder_in_container`` the recorder's too)."""
    from ros_fdsmc.launch import GraphOptions, run_graph

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run = run_graph(GraphOptions(scenario="sync-nominal", controller=_controller(),
                                     duration=duration, clock_stride=CLOCK_STRIDE,
                                     compose=compose,
                                     recorder_in_container=recorder_in_container,
                                     bag=str(Path(tmp) / "bag") if bag else None))
    n = run.result.t.size - 1
    cpu = {name: float(rec["cpu_spin_s"]) / n * 1e6 for name, rec in run.records.items()}
    return {"rtf": run.rtf, "startup_s": float(run.records["clock"]["wall_first"]) - t0,
            "msgs_per_s": run.messages / run.step_wall_s, "cpu_us": cpu}


@lru_cache(maxsize=4)
def _runs(repeats: int) -> tuple[dict, ...]:
    """``repeats`` default-mode runs without a bag (shared by the figures)."""
    return tuple(measure() for _ in range(max(1, repeats)))


@lru_cache(maxsize=4)
def _mode_runs(repeats: int) -> dict[str, tuple[dict, ...]]:
    """Per composition, ``repeats`` recorded runs, the modes interleaved."""
    out: dict[str, list[dict]] = {m: [] for m in MODES}
    for _ in range(max(1, repeats)):
        for mode in MODES:
            out[mode].append(measure(mode, bag=True))
    return {m: tuple(r) for m, r in out.items()}


def graph_rtf(repeats: int) -> float:
    """Median sim seconds per wall second of the stepping phase, default mode (target >= 4)."""
    return median(r["rtf"] for r in _runs(repeats))


def graph_msgs_per_s(repeats: int) -> float:
    """Median messages published per wall second by all nodes in those runs."""
    return median(r["msgs_per_s"] for r in _runs(repeats))


def graph_startup_s(repeats: int) -> float:
    """Median wall seconds from the launcher's call to the first sample (target <= 2.5)."""
    return median(r["startup_s"] for r in _runs(repeats))


def cpu_per_step_us(runs: tuple[dict, ...]) -> dict[str, float]:
    """Median CPU µs per step of each node over ``runs`` (and their ``total``)."""
    names = list(runs[0]["cpu_us"])
    out = {nm: median(r["cpu_us"][nm] for r in runs) for nm in names}
    out["total"] = median(sum(r["cpu_us"].values()) for r in runs)
    return out


def _mode_figure(mode: str):
    def figure(repeats: int) -> float:
        return median(r["rtf"] for r in _mode_runs(repeats)[mode])

    figure.__doc__ = f"Median real-time factor of ``--compose {mode}``, recording on."
    return figure


FIGURES = {"graph_rtf": graph_rtf, "graph_msgs_per_s": graph_msgs_per_s,
           "graph_startup_s": graph_startup_s,
           **{f"graph_rtf_compose_{m}": _mode_figure(m) for m in MODES}}


if __name__ == "__main__":  # pragma: no cover - the table of docs/graph.md
    import json
    import os
    import sys

    reps = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    table = {m: {"rtf": median(r["rtf"] for r in rs), "startup_s":
                 median(r["startup_s"] for r in rs), "cpu_us": cpu_per_step_us(rs)}
             for m, rs in _mode_runs(reps).items()}
    print(json.dumps({"load": os.getloadavg(), "modes": table}, indent=1))
