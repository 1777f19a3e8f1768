"""Launch the node graph: every node its own OS process, supervised until the run is complete.

No rclpy here: the launcher only starts ``python -m ros_fdsmc.nodes.<module> --ros-args ...``
processes, watches them and assembles their records. Every process gets
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the run's own ``ROS_DOMAIN_ID`` (a lock file per
id under the temp directory keeps two runs on one machine apart).
"""

from __future__ import annotations

import ctypes
import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from ros_fdsmc.core.params_file import config_dir
from ros_fdsmc.core.validate import choice
from ros_fdsmc.errors import GraphError, ParameterError
from ros_fdsmc.nodes.assemble import NodeSpec, assemble, nodes_for
from ros_fdsmc.sim.result import SimResult
from ros_fdsmc.sim.scenario import Scenario, build_scenario

#: Largest ROS_DOMAIN_ID Fast DDS supports on Linux with the default port mapping.
MAX_DOMAIN_ID = 101
#: Seconds a node gets to stop after SIGINT before it is killed.
STOP_GRACE_S = 3.0
#: Log lines shown of a node that died.
TAIL_LINES = 15


@dataclass(frozen=True)
class GraphOptions:
    """How to run the graph.

    Parameters
    ----------
    scenario, controller, delay_placement : str
        As for ``ros-fdsmc simulate``.
    duration : float
        Simulated time (s).
    L : float, optional
        Dead time (s) of the chaos robot or of the master.
    params : tuple of str
        User parameter files (later win).
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` in ``0 .. 101``; by default the first free one (lock files).
    executor : {'events', 'single'}
        Executor of every node.
    window : int
        Back-pressure window (samples a simulator may run ahead of ``/clock``).
    clock_stride : int
        ``/clock`` is published every ``clock_stride`` samples (and at the last one).
    stall_timeout : float
        Wall seconds without progress (start-up included) before the run is declared stuck.
    log_dir : str, optional
        Keep node logs, records and ``pids.json`` here (default: a temp dir, removed after a
        successful run).
    """

    scenario: str = "sync-nominal"
    controller: str = "pd"
    delay_placement: str = "through-relay"
    duration: float = 20.0
    L: float | None = None
    params: tuple[str, ...] = ()
    domain_id: int | None = None
    executor: str = "events"
    window: int = 64
    clock_stride: int = 1
    stall_timeout: float = 30.0
    log_dir: str | None = None

    def __post_init__(self) -> None:
        if self.domain_id is not None and not (0 <= self.domain_id <= MAX_DOMAIN_ID):
            raise ParameterError(f"`--domain-id` = {self.domain_id!r} must lie in "
                                 f"[0, {MAX_DOMAIN_ID}] (Fast DDS on Linux)")
        choice("executor", self.executor, ("events", "single"))
        if self.clock_stride < 1:
            raise ParameterError(f"`--clock-stride` = {self.clock_stride!r} must be a whole "
                                 "number >= 1")
        if self.window < 1:
            raise ParameterError(f"`window` = {self.window!r} must be a whole number >= 1")
        if self.clock_stride > self.window:
            raise ParameterError(f"`--clock-stride` = {self.clock_stride!r} must be <= the "
                                 f"window ({self.window}), or the simulators would wait forever")
        object.__setattr__(self, "params", tuple(str(Path(p).resolve()) for p in self.params))

    def build_scenario(self) -> Scenario:
        """The scenario every node will build (validated here first)."""
        from ros_fdsmc.control.factory import controller_config

        return build_scenario(self.scenario, param_files=list(self.params),
                              duration=self.duration, L=self.L,
                              controller=controller_config(self.controller,
                                                           self.delay_placement))


@dataclass
class GraphRun:
    """Outcome of :func:`run_graph`.

    Attributes
    ----------
    result : SimResult
        The trajectories, in the reference simulation's format.
    step_wall_s : float
        Wall seconds from ``/clock = t_0`` to ``/clock = t_n`` (start-up excluded).
    messages : int
        Messages published by all nodes.
    domain_id : int
        The domain the run used.
    rejected : dict
        Rejected messages per node.
    """

    result: SimResult
    step_wall_s: float
    messages: int
    domain_id: int
    rejected: dict[str, int] = field(default_factory=dict)

    @property
    def rtf(self) -> float:
        """Real-time factor: sim seconds per wall second over the stepping phase."""
        return self.result.t[-1] / self.step_wall_s


class DomainLock:
    """Holds ``<tmp>/ros_fdsmc-domain-<id>.lock`` for the run's ``ROS_DOMAIN_ID``."""

    def __init__(self, requested: int | None) -> None:
        self._fh: IO | None = None
        base = os.getpid() % MAX_DOMAIN_ID
        candidates = ([requested] if requested is not None else
                      [1 + (base + i) % MAX_DOMAIN_ID for i in range(MAX_DOMAIN_ID)])
        for dom in candidates:
            fh = open(Path(tempfile.gettempdir()) / f"ros_fdsmc-domain-{dom}.lock", "a+")
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                if requested is not None:  # explicit: the user knows best, run unlocked
                    self.domain_id = dom
                    return
                continue
            self._fh, self.domain_id = fh, dom
            return
        raise GraphError("no free ROS domain id in 1..101 (all locked by other runs)")

    def release(self) -> None:
        """Release the lock."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    try:
        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def node_command(spec: NodeSpec, opts: GraphOptions, sc: Scenario, workdir: Path) -> list[str]:
    """The command line of one node: its module, its name, parameter files and options."""
    files = [config_dir() / "params" / "default.yaml"]
    if sc.name == "sync-uncertain":
        files.append(config_dir() / "params" / "uncertain.yaml")
    files += [Path(p) for p in opts.params]
    cmd = [sys.executable, "-m", f"ros_fdsmc.nodes.{spec.module}", "--ros-args",
           "-r", f"__node:={spec.name}"]
    for f in files:
        cmd += ["--params-file", str(f)]
    p = {"scenario": opts.scenario, "controller": opts.controller,
         "delay_placement": opts.delay_placement, "duration": repr(float(sc.duration)),
         "L": repr(-1.0 if opts.L is None else float(opts.L)), "window": str(opts.window),
         "executor": opts.executor, "record_path": str(workdir / f"{spec.name}.npz")}
    if opts.params:
        p["param_files"] = json.dumps(list(opts.params))
    if spec.name == "relay_master":
        p["dead_time"] = repr(sc.master.dead_time)
    if spec.name == "clock":
        p["progress_path"] = str(workdir / "progress")
        p["stride"] = str(opts.clock_stride)
    for k, v in p.items():
        cmd += ["-p", f"{k}:={v}"]
    return cmd


def _tail(path: Path, n: int = TAIL_LINES) -> str:
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return "(no log)"
    return "\n".join(lines[-n:]) or "(empty log)"


class NodeDiedError(GraphError):
    """A node exited with a non-zero status; ``node`` names it, ``log_tail`` shows its end."""

    def __init__(self, message: str, node: str, log_tail: str) -> None:
        super().__init__(message)
        self.node, self.log_tail = node, log_tail


def run_graph(opts: GraphOptions, progress: Callable[[int, int], None] | None = None
              ) -> GraphRun:
    """Start every node, wait until all finished, stop all on failure; return the run.

    Raises
    ------
    NodeDiedError
        A node exited non-zero (the others are stopped first).
    GraphError
        The graph made no progress for ``opts.stall_timeout`` s.
    """
    sc = opts.build_scenario()
    lock = DomainLock(opts.domain_id)
    workdir = Path(opts.log_dir) if opts.log_dir else Path(tempfile.mkdtemp(prefix="ros_fdsmc_"))
    workdir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(lock.domain_id), RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
               PYTHONUNBUFFERED="1")
    # Publish from the caller's thread (no hand-off to an asynchronous writer thread): ~25 %
    # faster here; the protocol bounds what is in flight, so nothing needs the async queue.
    env.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    procs: dict[str, subprocess.Popen] = {}
    ok = False
    try:
        for spec in nodes_for(sc):
            log = open(workdir / f"{spec.name}.log", "wb")
            procs[spec.name] = subprocess.Popen(
                node_command(spec, opts, sc, workdir), env=env, stdin=subprocess.DEVNULL,
                stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                preexec_fn=_die_with_parent)
            log.close()
        (workdir / "pids.json").write_text(json.dumps({n: p.pid for n, p in procs.items()}))
        _supervise(procs, sc.n_steps, workdir, opts.stall_timeout, progress)
        run = _collect(sc, workdir, list(procs), lock.domain_id)
        ok = True
        return run
    finally:
        _stop(procs)
        lock.release()
        if ok and not opts.log_dir:
            shutil.rmtree(workdir, ignore_errors=True)


def _supervise(procs: dict[str, subprocess.Popen], n: int, workdir: Path, stall_timeout: float,
               progress: Callable[[int, int], None] | None) -> None:
    last_k, last_change = -1, time.monotonic()
    while True:
        running = 0
        for name, p in procs.items():
            rc = p.poll()
            if rc is None:
                running += 1
            elif rc != 0:
                _stop(procs)
                why = f"signal {-rc}" if rc < 0 else f"status {rc}"
                tail = _tail(workdir / f"{name}.log")
                raise NodeDiedError(f"node {name!r} died ({why}); the other nodes were stopped",
                               name, tail)
        if not running:
            return
        k = _read_progress(workdir / "progress")
        now = time.monotonic()
        if k > last_k:
            last_k, last_change = k, now
            if progress is not None:
                progress(k, n)
        elif now - last_change > stall_timeout:
            late = [nm for nm, p in procs.items() if p.poll() is None]
            _stop(procs)
            raise GraphError(f"the graph made no progress for {stall_timeout:g} s (at sample "
                             f"{max(last_k, 0)} of {n}); still running: {', '.join(late)}")
        time.sleep(0.05)  # poll period of the supervisor, not a synchronisation


def _read_progress(path: Path) -> int:
    try:
        return int(path.read_text().strip() or -1)
    except (OSError, ValueError):
        return -1


def _stop(procs: dict[str, subprocess.Popen]) -> None:
    """SIGINT every running node, wait up to :data:`STOP_GRACE_S`, then SIGKILL."""
    alive = [p for p in procs.values() if p.poll() is None]
    for p in alive:
        try:
            p.send_signal(signal.SIGINT)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + STOP_GRACE_S
    for p in alive:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _collect(sc: Scenario, workdir: Path, names: list[str], domain_id: int) -> GraphRun:
    records, messages, rejected = {}, 0, {}
    for name in names:
        path = workdir / f"{name}.npz"
        if not path.is_file():
            raise GraphError(f"node {name!r} finished without writing its record {path}")
        with np.load(path) as z:
            records[name] = {k: z[k] for k in z.files}
        messages += int(records[name]["n_published"])
        rejected[name] = int(records[name]["rejected"])
    clock = records["clock"]
    wall = float(clock["wall_last"]) - float(clock["wall_first"])
    return GraphRun(result=assemble(sc, records), step_wall_s=wall, messages=messages,
                    domain_id=domain_id, rejected=rejected)
