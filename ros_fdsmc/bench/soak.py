"""Soak: a long recorded graph run, with every node's resident memory sampled.

:func:`soak` runs the graph (``sync-nominal``, FDSMC, recorded into a bag) for ``duration``
simulated seconds through :func:`ros_fdsmc.launch.run_graph`. From the supervisor's progress
callback (a few times a second) it reads ``VmRSS`` of ``/proc/<pid>/status`` for every process
in the launcher's ``pids.json`` (:mod:`ros_fdsmc.protocol.status`), at most every
``sample_period`` wall seconds, with the sim time it was taken at. A node's *growth* is its
largest RSS after ``settle`` simulated seconds minus its first RSS after ``settle`` (start-up,
imports and the first history fills excluded); the figure is the worst node's.

``soak_rss_growth_mb`` (``ros-fdsmc bench --json --only soak_rss_growth_mb``): that figure
for :data:`SOAK_DURATION` = 600 s of sim time (about 35 min of wall time on this loaded
machine at a real-time factor of ≈ 0.3; ``make soak`` runs the same run as a test).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from ros_fdsmc.launch import GraphOptions, GraphRun, run_graph
from ros_fdsmc.protocol.status import read_status
from ros_fdsmc.sim.scenario import Scenario

#: Simulated seconds of the soak (600 s, the soak's length).
SOAK_DURATION = 600.0
#: Simulated seconds excluded from the growth (start-up).
SETTLE_S = 30.0
#: Controller of the soak: the fractional one, whose memory is the likeliest to grow.
CONTROLLER = "fdsmc"


def rss_kb(pid: int) -> int | None:
    """``VmRSS`` of process ``pid`` in KiB (``None`` once it has exited)."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except (OSError, ValueError):
        return None
    return None


@dataclass
class SoakResult:
    """Outcome of :func:`soak`.

    Attributes
    ----------
    run : GraphRun
        The run (trajectories, bag, counts).
    scenario : Scenario
        Its scenario.
    samples : dict of str to list of (float, int)
        Per node: ``(sim time s, VmRSS KiB)``.
    settle : float
        Simulated seconds excluded from :meth:`growth_mb`.
    wall_s : float
        Wall seconds of the whole run.
    """

    run: GraphRun
    scenario: Scenario
    samples: dict[str, list[tuple[float, int]]] = field(default_factory=dict)
    settle: float = SETTLE_S
    wall_s: float = 0.0

    def growth_mb(self) -> dict[str, float]:
        """Per node: max RSS after ``settle`` minus the first RSS after it, MB (10^6 B)."""
        out = {}
        for name, rows in self.samples.items():
            late = [kb for t, kb in rows if t >= self.settle]
            if late:
                out[name] = (max(late) - late[0]) * 1024 / 1e6
        return out

    def worst(self) -> tuple[str, float]:
        """The node with the largest growth and its growth, MB."""
        growth = self.growth_mb()
        name = max(growth, key=growth.get)
        return name, growth[name]


class _Sampler:
    """The progress callback that samples RSS."""

    def __init__(self, workdir: Path, h: float, period: float) -> None:
        self.workdir, self.h, self.period = workdir, h, period
        self.samples: dict[str, list[tuple[float, int]]] = {}
        self.pids: dict[str, int] = {}
        self._next = 0.0

    def __call__(self, k: int, _n: int) -> None:
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + self.period
        if not self.pids:
            self.pids = {n: int(p) for n, p in (read_status(self.workdir / "pids.json", {})
                                                or {}).items()}
        for name, pid in self.pids.items():
            kb = rss_kb(pid)
            if kb is not None:
                self.samples.setdefault(name, []).append((k * self.h, kb))


def soak(duration: float = SOAK_DURATION, *, workdir: str | Path | None = None,
         settle: float = SETTLE_S, sample_period: float = 1.0,
         domain_id: int | None = None) -> SoakResult:
    """Run the recorded graph for ``duration`` sim seconds, sampling every node's RSS.

    ``workdir`` gets the bag (``bag/``) and the logs (``logs/``); a temp dir by default.
    Raises what :func:`run_graph` raises (a stall, a dead node, an incomplete bag).
    """
    base = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="fdsmc_soak_"))
    opts = GraphOptions(scenario="sync-nominal", controller=CONTROLLER, duration=duration,
                        bag=str(base / "bag"), log_dir=str(base / "logs"), force=True,
                        domain_id=domain_id, stall_timeout=120.0,
                        compose="none")  # one process per node: RSS per node
    sc = opts.build_scenario()
    sampler = _Sampler(base / "logs", sc.control_period, sample_period)
    t0 = time.monotonic()
    run = run_graph(opts, progress=sampler)
    return SoakResult(run, sc, sampler.samples, settle, time.monotonic() - t0)


def soak_rss_growth_mb(repeats: int) -> float:
    """Worst node's RSS growth (MB) over a :data:`SOAK_DURATION` s recorded run (one run:
    ``repeats`` is ignored, the run takes tens of minutes)."""
    del repeats
    return soak(SOAK_DURATION).worst()[1]


FIGURES = {"soak_rss_growth_mb": soak_rss_growth_mb}
