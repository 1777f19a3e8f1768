"""Speed of the multi-process node graph (``ros-fdsmc run``): real-time factor and message rate.

Each measurement is a 10 s ``sync-nominal`` run through the launcher (seven processes, the
project's default slave controller), timed by the clock node from ``/clock = t_0`` to
``/clock = t_n``: process start-up and discovery are excluded. ``/clock`` is published every
:data:`CLOCK_STRIDE` samples, the clock node's default (``docs/graph.md``).
"""

from __future__ import annotations

from functools import lru_cache
from statistics import median

from ros_fdsmc.nodes.topology import DEFAULT_CLOCK_STRIDE

#: Simulated seconds per measurement.
DURATION_S = 10.0
#: ``--clock-stride`` of the measured runs (the clock node's default ``stride``).
CLOCK_STRIDE = DEFAULT_CLOCK_STRIDE


@lru_cache(maxsize=4)
def _runs(repeats: int) -> tuple[tuple[float, float], ...]:
    """``(rtf, messages per wall second)`` of ``repeats`` runs (shared by both figures)."""
    from ros_fdsmc.launch import GraphOptions, run_graph
    from ros_fdsmc.sim.controllers import CONTROLLERS

    controller = "fdsmc" if "fdsmc" in CONTROLLERS else "pd"
    out = []
    for _ in range(max(1, repeats)):
        run = run_graph(GraphOptions(scenario="sync-nominal", controller=controller,
                                     duration=DURATION_S, clock_stride=CLOCK_STRIDE))
        out.append((run.rtf, run.messages / run.step_wall_s))
    return tuple(out)


def graph_rtf(repeats: int) -> float:
    """Median sim seconds per wall second of the stepping phase (target >= 2)."""
    return median(r for r, _ in _runs(repeats))


def graph_msgs_per_s(repeats: int) -> float:
    """Median messages published per wall second by all nodes in those runs."""
    return median(m for _, m in _runs(repeats))


FIGURES = {"graph_rtf": graph_rtf, "graph_msgs_per_s": graph_msgs_per_s}
