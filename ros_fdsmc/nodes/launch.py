"""Launch the node graph: every node its own OS process, supervised until the run is complete.

No rclpy here: the launcher only starts ``python -m ros_fdsmc.nodes.<module> --ros-args ...``
processes, watches them and assembles their records. Every process gets
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the run's own ``ROS_DOMAIN_ID`` (a lock file per
id under the temp directory keeps two runs on one machine apart).
"""

from __future__ import annotations

import ctypes
import dataclasses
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
from ros_fdsmc.errors import BagError, GraphError, ParameterError
from ros_fdsmc.nodes.assemble import NodeSpec, assemble, nodes_for
from ros_fdsmc.sim.result import SimResult
from ros_fdsmc.sim.scenario import Scenario, build_scenario

#: Largest ROS_DOMAIN_ID Fast DDS supports on Linux with the default port mapping.
MAX_DOMAIN_ID = 101
#: Seconds a node gets to stop after SIGINT before it is killed.
STOP_GRACE_S = 3.0
#: Log lines shown of a node that died.
TAIL_LINES = 15
#: Name of the recorder process (``ros_fdsmc.nodes.recorder``) when the run is recorded.
RECORDER = "recorder"
#: The recorder's acknowledgement topic, one of the clock node's ``ack_topics``.
RECORDER_ACK = "/recorder/ack"
#: Wall seconds the recorder gets to close the bag after SIGINT at the end of a run.
RECORDER_CLOSE_S = 30.0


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
    bag : str, optional
        Record every data topic into this bag directory (``None``: no recording).
    force : bool
        Overwrite an existing bag.
    compression : {'', 'zstd'}
        MCAP chunk compression of the bag.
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
    bag: str | None = None
    force: bool = False
    compression: str = ""

    def __post_init__(self) -> None:
        choice("compression", self.compression, ("", "zstd"))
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
    bag : Path or None
        The bag the run was recorded into.
    bag_counts : dict
        Messages recorded per topic (each equals what its node published).
    """

    result: SimResult
    step_wall_s: float
    messages: int
    domain_id: int
    rejected: dict[str, int] = field(default_factory=dict)
    bag: Path | None = None
    bag_counts: dict[str, int] = field(default_factory=dict)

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
        if opts.bag:
            p["ack_topics"] = f"['{RECORDER_ACK}']"
    for k, v in p.items():
        cmd += ["-p", f"{k}:={v}"]
    return cmd


def published_topics(sc: Scenario) -> dict[str, list[tuple[str, str]]]:
    """Per node of ``sc``'s graph, the data topics it publishes as ``(name, type)``.

    Every one of them carries a deterministic stamp (``docs/bags.md``): the JointState
    header, ``data[0] = k`` of the Float64MultiArrays, the Clock's own time.
    ``/<node>/rejected`` counters are not data and are not recorded.
    """
    from ros_fdsmc.control.factory import make_controller

    js, arr = "sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray"
    out = {"clock": [("/clock", "rosgraph_msgs/msg/Clock")]}
    robots = ["master"] + (["slave"] if sc.slave is not None else [])
    for r in robots:
        out[r] = [(f"/{r}/joint_states", js)]
        out[f"relay_{r}"] = [(f"/{r}/tau_applied", arr)]
    out["master_pd"] = [("/master/tau_cmd", arr)]
    if sc.slave is not None:
        out["controller"] = [("/slave/tau_cmd", arr)]
        if tuple(make_controller(sc).diagnostic_labels):
            out["controller"].append(("/controller/diagnostics", arr))
    return out


def run_config(opts: GraphOptions, sc: Scenario) -> dict:
    """The run's full parameter set, as stored in the bag.

    :meth:`Scenario.to_dict` (what ``simulate --out`` and the analysis read) plus the key
    ``graph``: the :class:`GraphOptions`.
    """
    return {**sc.to_dict(), "graph": dataclasses.asdict(opts)}


def recorder_parameters(sc: Scenario, opts: GraphOptions, bag: str | Path, *,
                        status_path: str = "") -> dict:
    """ROS parameters of the recorder of ``sc``'s graph (bag ``bag``).

    Every data topic, TRANSIENT_LOCAL (a late-matched recorder still gets the history) and
    KEEP_ALL; ``index:h_ns`` stamps for the arrays; the acknowledgement on
    :data:`RECORDER_ACK` covers every topic but ``/clock`` (``/clock`` waits for it) every
    ``window // 8`` samples' worth of messages (so ≥ 8 acknowledgements per window).
    """
    from ros_fdsmc.nodes.messages import period_ns

    topics = [t for ts in published_topics(sc).values() for t in ts]
    h_ns = period_ns(sc.control_period)
    arrays = [n for n, t in topics if t.endswith("Float64MultiArray")]
    return {
        "bag": str(bag), "force": bool(opts.force), "compression": opts.compression,
        "topics": [f"{n}:{t}" for n, t in topics],
        "stamp_policy": [f"{n}=index:{h_ns}" for n in arrays],
        "durability": "transient_local", "queue_depth": 0,
        "ack_topic": RECORDER_ACK,
        "ack_topics": [n for n, _ in topics if n != "/clock"],
        "progress_every": max(1, opts.window // 8) * len(topics),
        "run_config": json.dumps(run_config(opts, sc), sort_keys=True, default=str),
        "status_path": status_path,
    }


def recorder_command(params: dict, workdir: Path) -> list[str]:
    """Command line of the recorder; ``params`` go through a parameter file (JSON is YAML)."""
    path = workdir / "recorder_params.yaml"
    path.write_text(json.dumps({RECORDER: {"ros__parameters": params}}, indent=1))
    return [sys.executable, "-m", "ros_fdsmc.nodes.recorder", "--ros-args",
            "-r", f"__node:={RECORDER}", "--params-file", str(path)]


def _check_bag_path(opts: GraphOptions) -> None:
    if opts.bag and not opts.force and Path(opts.bag).exists():
        raise BagError(f"bag {opts.bag} exists already; choose another --bag or pass --force "
                       "to overwrite it")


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
    _check_bag_path(opts)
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
    commands = [(spec.name, node_command(spec, opts, sc, workdir)) for spec in nodes_for(sc)]
    if opts.bag:  # first, so that it imports while the nodes do; the ack gates the graph
        params = recorder_parameters(sc, opts, Path(opts.bag).absolute(),
                                     status_path=str(workdir / "recorder_status.json"))
        commands.insert(0, (RECORDER, recorder_command(params, workdir)))
    ok = False
    try:
        for name, cmd in commands:
            log = open(workdir / f"{name}.log", "wb")
            procs[name] = subprocess.Popen(
                cmd, env=env, stdin=subprocess.DEVNULL,
                stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                preexec_fn=_die_with_parent)
            log.close()
        (workdir / "pids.json").write_text(json.dumps({n: p.pid for n, p in procs.items()}))
        _supervise(procs, sc.n_steps, workdir, opts.stall_timeout, progress)
        names = [n for n in procs if n != RECORDER]
        run = _collect(sc, workdir, names, lock.domain_id)
        if opts.bag:
            run.bag = Path(opts.bag)
            run.bag_counts = _finish_recording(procs, sc, workdir, opts.stall_timeout)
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
                running += name != RECORDER
            elif rc != 0 or name == RECORDER:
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


def _finish_recording(procs: dict[str, subprocess.Popen], sc: Scenario, workdir: Path,
                      stall_timeout: float) -> dict[str, int]:
    """Every node has finished: wait until the recorder has written all they published,
    then SIGINT it (it closes the bag); returns the recorded counts per topic.

    Raises
    ------
    GraphError
        The recorder stopped making progress short of the published counts, or did not
        close the bag cleanly.
    """
    expected = {}
    for node, topics in published_topics(sc).items():
        with np.load(workdir / f"{node}.npz") as z:
            expected[node] = (int(z["n_published"]), [t for t, _ in topics])
    rec, status_path = procs[RECORDER], workdir / "recorder_status.json"
    last, last_change, counts = -1, time.monotonic(), {}
    while True:
        counts = _read_status(status_path)
        if all(sum(counts.get(t, 0) for t in ts) >= n for n, ts in expected.values()):
            break
        total, now = sum(counts.values()), time.monotonic()
        if rec.poll() is not None:
            raise NodeDiedError(f"node {RECORDER!r} died (status {rec.returncode}) before "
                                "recording the end of the run", RECORDER,
                                _tail(workdir / f"{RECORDER}.log"))
        if total > last:
            last, last_change = total, now
        elif now - last_change > stall_timeout:
            short = {n: (sum(counts.get(t, 0) for t in ts), want)
                     for n, (want, ts) in expected.items()
                     if sum(counts.get(t, 0) for t in ts) < want}
            raise GraphError(f"the recorder lost messages: recorded/published per node {short}")
        time.sleep(0.02)  # poll period of the supervisor, not a synchronisation
    rec.send_signal(signal.SIGINT)
    try:
        rc = rec.wait(timeout=RECORDER_CLOSE_S)
    except subprocess.TimeoutExpired:
        rec.kill()
        rec.wait()
        raise GraphError(f"the recorder did not close the bag within {RECORDER_CLOSE_S:g} s; "
                         "it was killed (the bag is recoverable: ros-fdsmc bag info)") from None
    if rc != 0:
        raise NodeDiedError(f"node {RECORDER!r} exited with status {rc} closing the bag",
                            RECORDER, _tail(workdir / f"{RECORDER}.log"))
    for n, (want, ts) in expected.items():
        got = sum(counts.get(t, 0) for t in ts)
        if got != want:
            raise GraphError(f"node {n!r} published {want} messages, the bag has {got}")
    return counts


def _read_status(path: Path) -> dict[str, int]:
    try:
        return {k: int(v) for k, v in json.loads(path.read_text())["counts"].items()}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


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
