"""One results file for every number the README and docs/controller.md quote.

Each entry of the file is one reference-simulation run, named by a key, with the exact
``ros-fdsmc simulate ... --json`` command that reproduces it and the metrics that command
prints (``rmse``, ``chattering``, ``diverged``). ``ros-fdsmc reproduce`` writes the file
(``results.json`` in its output directory; the committed copy is ``docs/results.json``) and
``tests/cli/test_results_file.py`` runs each command and compares.

A :class:`RunSpec` is the run's command line as data: :meth:`RunSpec.argv` is what the test
passes to the CLI, :meth:`RunSpec.scenario` builds the same scenario in-process (the same
:func:`~ros_fdsmc.sim.scenario.build_scenario` call the CLI makes), so the file's numbers and
the command's are the same doubles.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ros_fdsmc.core.params_file import config_dir

#: Format version of the results file.
VERSION = 1
#: The delay flags a spec can carry, as ``simulate`` spells them.
DELAY_KEYS = ("delay_model", "delay_min", "delay_max", "delay_loss", "delay_seed")


@dataclass(frozen=True)
class RunSpec:
    """One ``ros-fdsmc simulate`` run of a master-slave scenario.

    Parameters
    ----------
    scenario : {'sync-nominal', 'sync-uncertain'}
    controller : str
        ``--controller`` (one of :data:`ros_fdsmc.sim.controllers.CONTROLLERS`).
    placement : {'through-relay', 'at-actuator'}
        ``--delay-placement``.
    params : tuple of str
        ``--params`` files, relative to the repository (``msgs_config/params/...``).
    delay : dict
        ``--delay-*`` flags (keys of :data:`DELAY_KEYS`; seconds, probability, seed).
    duration : float
        ``--duration`` (s).
    """

    scenario: str
    controller: str
    placement: str = "through-relay"
    params: tuple[str, ...] = ()
    delay: dict[str, Any] = field(default_factory=dict)
    duration: float = 20.0

    def argv(self) -> list[str]:
        """The arguments after ``ros-fdsmc`` (``simulate ... --json``)."""
        a = ["simulate", "--scenario", self.scenario, "--controller", self.controller]
        if self.placement != "through-relay":
            a += ["--delay-placement", self.placement]
        if self.duration != 20.0:
            a += ["--duration", f"{self.duration:g}"]
        for k in DELAY_KEYS:
            if k in self.delay:
                a += ["--" + k.replace("_", "-"), f"{self.delay[k]:g}"
                      if isinstance(self.delay[k], float) else str(self.delay[k])]
        for p in self.params:
            a += ["--params", p]
        return a + ["--json"]

    def command(self) -> str:
        """The shell command, as README shows it."""
        return "ros-fdsmc " + " ".join(self.argv())

    def param_paths(self) -> list[Path]:
        """``params`` resolved against the repository (``msgs_config/`` = ``config_dir()``)."""
        root = config_dir().parent
        return [p if p.is_absolute() else root / p for p in map(Path, self.params)]

    def build(self):
        """The :class:`~ros_fdsmc.sim.scenario.Scenario` the command builds."""
        from ros_fdsmc.sim import build_scenario
        from ros_fdsmc.sim.controllers import controller_config

        return build_scenario(self.scenario, param_files=self.param_paths(),
                              duration=self.duration,
                              controller=controller_config(self.controller, self.placement),
                              delay=dict(self.delay) or None)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the file's ``spec``)."""
        d = asdict(self)
        d["params"] = list(self.params)
        return d


def run_spec(spec: RunSpec) -> dict[str, Any]:
    """Run ``spec`` in-process; the metrics ``simulate --json`` prints (rmse, chattering,
    diverged, diverged_at_s, max_abs_error)."""
    import numpy as np

    from ros_fdsmc.analysis.sync_metrics import sync_metrics
    from ros_fdsmc.sim import simulate

    with np.errstate(all="ignore"):  # a diverging run overflows by design; it is reported
        res = simulate(spec.build())
        return sync_metrics(res)


def run_specs(specs: list[RunSpec], workers: int | None = None,
              progress: Callable[[int, int, RunSpec], None] | None = None
              ) -> list[dict[str, Any]]:
    """:func:`run_spec` over a process pool, in the order of ``specs``."""
    out: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1) as ex:
        for i, m in enumerate(ex.map(run_spec, specs)):
            out.append(m)
            if progress is not None:
                progress(i + 1, len(specs), specs[i])
    return out


def run_entries(labelled: list[tuple[str, RunSpec, str]], workers: int | None = None,
                progress: Callable[[int, int, RunSpec], None] | None = None
                ) -> dict[str, dict[str, Any]]:
    """Run ``(key, spec, what)`` triples over one pool; the results-file entries by key.

    A spec that appears under several keys (e.g. the comparison's ``fdsmc`` row and the
    headline's) runs once: the simulation is deterministic, so its metrics are the same."""
    unique = list(dict.fromkeys(s.command() for _, s, _ in labelled))
    by_cmd = {s.command(): s for _, s, _ in labelled}
    ms = run_specs([by_cmd[c] for c in unique], workers=workers, progress=progress)
    got = dict(zip(unique, ms, strict=True))
    return {k: entry(s, got[s.command()], what) for k, s, what in labelled}


class BackgroundRuns:
    """:func:`run_entries` started now on ``workers`` processes and collected later.

    ``reproduce`` starts the results runs before the node-graph runs, which leave a core
    mostly idle, and collects them after: :meth:`collect` moves the runs not yet started to a
    fresh pool of ``workers`` processes (the first pool finishes the few it had queued).

    Parameters
    ----------
    labelled : list of (key, RunSpec, what)
        As :func:`run_entries`.
    workers : int
        Processes while the caller does other work.
    """

    def __init__(self, labelled: list[tuple[str, RunSpec, str]], workers: int = 1) -> None:
        self.labelled = labelled
        self.unique = list(dict.fromkeys(s.command() for _, s, _ in labelled))
        by_cmd = {s.command(): s for _, s, _ in labelled}
        self.specs = [by_cmd[c] for c in self.unique]
        # niced: the foreground work (the node graph) keeps its core
        self._pool = ProcessPoolExecutor(max_workers=workers, initializer=os.nice,
                                         initargs=(10,))
        self._futures = [self._pool.submit(run_spec, s) for s in self.specs]

    def collect(self, workers: int = 2,
                progress: Callable[[int, int, RunSpec], None] | None = None
                ) -> dict[str, dict[str, Any]]:
        """Finish every run (the pending ones on ``workers`` new processes); the entries."""
        todo = [i for i, f in enumerate(self._futures) if f.cancel()]
        n, done = len(self.specs), 0
        metrics: dict[int, dict[str, Any]] = {}
        with ProcessPoolExecutor(max_workers=workers) as ex:
            moved = {i: ex.submit(run_spec, self.specs[i]) for i in todo}
            for i, f in enumerate(self._futures):
                metrics[i] = (moved[i] if i in moved else f).result()
                done += 1
                if progress is not None:
                    progress(done, n, self.specs[i])
        self._pool.shutdown()
        got = {self.unique[i]: m for i, m in metrics.items()}
        return {k: entry(s, got[s.command()], what) for k, s, what in self.labelled}


def entry(spec: RunSpec, metrics: dict[str, Any], what: str) -> dict[str, Any]:
    """One entry of the file: what it is, the command, the spec and the metrics."""
    keep = ("rmse", "chattering", "diverged", "diverged_at_s")
    return {"what": what, "command": spec.command(), "spec": spec.to_dict(),
            "metrics": {k: metrics.get(k) for k in keep}}


def write_results(path: str | os.PathLike, entries: dict[str, dict[str, Any]],
                  generated_by: str) -> Path:
    """Write the results file (JSON, keys sorted, full double precision)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    doc = {"version": VERSION, "generated_by": generated_by,
           "note": "each entry: the command that reproduces it and the metrics it prints "
                   "(link-2 RMSE in rad, TV in N*m/s); RMSE null = diverged",
           "entries": entries}
    p.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    return p


def load_results(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """The entries of a results file (key -> entry)."""
    return json.loads(Path(path).read_text())["entries"]


def spec_of(e: dict[str, Any]) -> RunSpec:
    """The :class:`RunSpec` of an entry."""
    s = dict(e["spec"])
    s["params"] = tuple(s.get("params", ()))
    return RunSpec(**s)


def rmse2(m: dict[str, Any], window: str = "5-20") -> float | None:
    """Link-2 RMSE (rad) over ``window`` of a metrics dict (None when diverged)."""
    return (m.get("rmse", {}).get(window) or {}).get("link2")


def tv(m: dict[str, Any]) -> float | None:
    """Torque total variation per second (N*m/s) of a metrics dict."""
    return (m.get("chattering") or {}).get("tv_per_s")


def fmt3(v: float | None, diverged: bool = False) -> str:
    """Three significant digits, as the tables print them; ``diverged`` for None or a
    diverged run."""
    if v is None or diverged:
        return "diverged"
    return f"{v:.3g}"
