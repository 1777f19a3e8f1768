"""Launch the node graph: every node its own OS process, supervised until the run is complete.

No rclpy here: the launcher only starts ``python -m ros_fdsmc.nodes.<module> --ros-args ...``
processes, watches them and assembles their records. Every process gets
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the run's own ``ROS_DOMAIN_ID`` (a lock file per
id under the temp directory keeps two runs on one machine apart).

A run can be split over hosts (``docs/multihost.md``): ``GraphOptions.only`` names the nodes of
this *part*; the other nodes are its peers, found with ``SUBNET`` discovery or static peers.
A small probe process (``python -m ros_fdsmc.nodes.launch``, the one place of this module that
imports rclpy) waits for them by name and, in a part without the clock node, follows ``/clock``
so that the part knows the run's progress and its end.
"""

from __future__ import annotations

import ctypes
import dataclasses
import fcntl
import ipaddress
import json
import os
import re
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
#: Process name (log, ``pids.json``) of the peer probe of a split run.
PROBE = "peers"
#: ``/clock`` every 10 samples: every node receives /clock, and 10 cuts the graph's CPU per
#: step by about a third (docs/graph.md, Performance); the clock node's own default is the same.
DEFAULT_CLOCK_STRIDE = 10
#: Nodes ``GraphOptions.only`` accepts (``-`` may replace ``_``): the graph's and the recorder.
PART_NODES = ("clock", "master", "relay_master", "master_pd", "slave", "relay_slave",
              "controller", RECORDER)
#: ``GraphOptions.discovery`` -> ``ROS_AUTOMATIC_DISCOVERY_RANGE``.
DISCOVERY_RANGES = {"localhost": "LOCALHOST", "subnet": "SUBNET"}
#: Exit status of ``ros-fdsmc run`` when its peers never appeared.
EXIT_NO_PEERS = 3
_HOSTNAME = re.compile(r"^[A-Za-z0-9]([A-Za-z0-9.-]{0,252})$")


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
    only : tuple of str
        Nodes of this part of a split run (names of :data:`PART_NODES`; ``()``: the whole
        graph on this host). The scenario's other nodes are this part's peers.
    discovery : {'localhost', 'subnet'}
        ``ROS_AUTOMATIC_DISCOVERY_RANGE`` of every process (``LOCALHOST`` or ``SUBNET``).
    peers : tuple of str
        ``ROS_STATIC_PEERS`` (addresses or host names of the other parts' hosts).
    peer_timeout : float
        Wall seconds a split part waits for its peers before it gives up.
    remote_recorder : bool
        A split part without ``recorder``: another part records (``/clock`` waits for the
        recorder's acknowledgement, and the recorder is one of the peers).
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
    clock_stride: int = DEFAULT_CLOCK_STRIDE
    stall_timeout: float = 30.0
    log_dir: str | None = None
    bag: str | None = None
    force: bool = False
    compression: str = ""
    only: tuple[str, ...] = ()
    discovery: str = "localhost"
    peers: tuple[str, ...] = ()
    peer_timeout: float = 60.0
    remote_recorder: bool = False

    def __post_init__(self) -> None:
        choice("compression", self.compression, ("", "zstd"))
        choice("discovery", self.discovery, tuple(DISCOVERY_RANGES))
        only = tuple(dict.fromkeys(n.strip().replace("-", "_") for n in self.only))
        bad = [n for n in only if n not in PART_NODES]
        if bad:
            known = ", ".join(n.replace("_", "-") for n in PART_NODES)
            raise ParameterError(f"`--only` names unknown node(s) {', '.join(map(repr, bad))}; "
                                 f"choose from {known}")
        object.__setattr__(self, "only", only)
        for peer in self.peers:
            if not _valid_peer(peer):
                raise ParameterError(f"`--peers` entry {peer!r} is not an IP address or host "
                                     "name")
        if not self.peer_timeout > 0:
            raise ParameterError(f"`--peer-timeout` = {self.peer_timeout!r} must be > 0 (s)")
        if not self.stall_timeout > 0:
            raise ParameterError(f"`--stall-timeout` = {self.stall_timeout!r} must be > 0 (s)")
        if self.bag and only and RECORDER not in only:
            raise ParameterError("`--bag` records in this part only with `recorder` in `--only`")
        if self.remote_recorder and (not only or RECORDER in only):
            raise ParameterError("`remote_recorder` needs `--only` without `recorder`")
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

    @property
    def recorded(self) -> bool:
        """Whether a recorder runs in this part or in another one."""
        return bool(self.bag) or self.remote_recorder


def _valid_peer(peer: str) -> bool:
    try:
        ipaddress.ip_address(peer)
        return True
    except ValueError:
        return bool(_HOSTNAME.match(peer))


@dataclass(frozen=True)
class Part:
    """Which processes of a run this launcher starts, and which it waits for.

    Attributes
    ----------
    local : tuple of str
        Graph nodes started here (scenario order).
    remote : tuple of str
        Nodes (the recorder included) that must appear from other parts.
    recorder : bool
        Whether the recorder runs here.
    """

    local: tuple[str, ...]
    remote: tuple[str, ...]
    recorder: bool

    @property
    def split(self) -> bool:
        """Whether other parts exist (a probe waits for them)."""
        return bool(self.remote)

    @property
    def has_clock(self) -> bool:
        """Whether the clock node, which decides when the run ends, is here."""
        return "clock" in self.local


def plan_part(opts: GraphOptions, sc: Scenario) -> Part:
    """The part of ``sc``'s graph that ``opts`` runs here.

    Raises
    ------
    ParameterError
        ``opts.only`` names a node that ``sc`` does not run (e.g. ``slave`` in ``chaos``),
        or leaves nothing to run here.
    """
    graph = [spec.name for spec in nodes_for(sc)]
    if not opts.only:
        return Part(local=tuple(graph), remote=(), recorder=bool(opts.bag))
    extra = [n for n in opts.only if n not in graph and n != RECORDER]
    if extra:
        raise ParameterError(f"`--only`: scenario {sc.name!r} has no node(s) "
                             f"{', '.join(map(repr, extra))}; its nodes are "
                             f"{', '.join(n.replace('_', '-') for n in graph)}")
    local = tuple(n for n in graph if n in opts.only)
    remote = tuple(n for n in graph if n not in opts.only)
    if opts.remote_recorder:
        remote += (RECORDER,)
    if not remote:
        return Part(local=local, remote=(), recorder=RECORDER in opts.only)
    return Part(local=local, remote=remote, recorder=RECORDER in opts.only)


def dds_env(opts: GraphOptions, domain_id: int, base: dict[str, str] | None = None
            ) -> dict[str, str]:
    """Environment of every process of the run: domain, discovery range, static peers."""
    env = dict(os.environ if base is None else base)
    for key in ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY"):
        env.pop(key, None)  # only what the options say: LOCALHOST stays loopback-only
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE=DISCOVERY_RANGES[opts.discovery],
               ROS_DOMAIN_ID=str(domain_id), RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
               PYTHONUNBUFFERED="1")
    if opts.peers:
        env["ROS_STATIC_PEERS"] = ";".join(opts.peers)
    # Publish from the caller's thread (no hand-off to an asynchronous writer thread): ~25 %
    # faster here; the protocol bounds what is in flight, so nothing needs the async queue.
    env.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    return env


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
    records : dict
        The records (``.npz`` contents) of the nodes run here, by node name.
    part : tuple of str
        The graph nodes this launcher ran (all of them unless the run was split).
    """

    result: SimResult | None
    step_wall_s: float
    messages: int
    domain_id: int
    rejected: dict[str, int] = field(default_factory=dict)
    bag: Path | None = None
    bag_counts: dict[str, int] = field(default_factory=dict)
    records: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    part: tuple[str, ...] = ()
    duration: float = float("nan")

    @property
    def rtf(self) -> float:
        """Real-time factor: sim seconds per wall second over the stepping phase."""
        return self.duration / self.step_wall_s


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
        # Node-qualified: rclpy applies a file's node block over a plain (``/**``) ``-p``.
        p[f"{spec.name}:dead_time"] = repr(sc.master.dead_time)
    if spec.name == "clock":
        p["progress_path"] = str(workdir / "progress")
        p["stride"] = str(opts.clock_stride)
        if opts.recorded:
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
    KEEP_ALL; ``index:h_ns`` stamps for the arrays; strict stamps (only the next sample of
    each stream is written, see ``strict_stamps`` of the recorder); the acknowledgement on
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
        # the graph's streams are 0, h, 2h, ... (/clock: 0, then steps of at most the
        # stride): anything else on them (a foreign publisher's garbage, stale or future
        # samples) is dropped and counted
        "strict_stamps": [f"{n}=max:{opts.clock_stride * h_ns}" if n == "/clock" else
                          f"{n}={h_ns}" for n, _ in topics],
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


class PeersMissingError(GraphError):
    """The peers of a split part did not appear within ``peer_timeout``; ``missing`` names them."""

    def __init__(self, message: str, missing: list[str]) -> None:
        super().__init__(message)
        self.missing = missing


def probe_command(part: Part, sc: Scenario, workdir: Path) -> list[str]:
    """Command line of the peer probe of ``part`` (see :func:`probe_main`)."""
    from ros_fdsmc.nodes.messages import period_ns

    cmd = [sys.executable, "-m", "ros_fdsmc.nodes.launch", "--peers", ",".join(part.remote),
           "--status", str(workdir / "peers.json")]
    if not part.has_clock:
        h_ns = period_ns(sc.control_period)
        cmd += ["--progress", str(workdir / "progress"), "--h-ns", str(h_ns),
                "--last-ns", str(sc.n_steps * h_ns)]
    return cmd


def run_graph(opts: GraphOptions, progress: Callable[[int, int], None] | None = None
              ) -> GraphRun:
    """Start this part's nodes (all, unless ``opts.only``), wait until they finished, stop all
    on failure; return the run.

    Raises
    ------
    ParameterError
        ``opts.only`` does not fit the scenario (before anything starts).
    PeersMissingError
        A split part's peers did not appear within ``opts.peer_timeout`` s.
    NodeDiedError
        A node exited non-zero (the others are stopped first).
    GraphError
        The graph made no progress for ``opts.stall_timeout`` s.
    """
    sc = opts.build_scenario()
    part = plan_part(opts, sc)
    _check_bag_path(opts)
    lock = DomainLock(opts.domain_id)
    workdir = Path(opts.log_dir) if opts.log_dir else Path(tempfile.mkdtemp(prefix="ros_fdsmc_"))
    workdir.mkdir(parents=True, exist_ok=True)
    for stale in ("progress", "peers.json", "recorder_status.json"):
        (workdir / stale).unlink(missing_ok=True)
    env = dds_env(opts, lock.domain_id)
    procs: dict[str, subprocess.Popen] = {}
    commands = [(spec.name, node_command(spec, opts, sc, workdir)) for spec in nodes_for(sc)
                if spec.name in part.local]
    if part.recorder:  # first, so that it imports while the nodes do; the ack gates the graph
        params = recorder_parameters(sc, opts, Path(opts.bag).absolute(),
                                     status_path=str(workdir / "recorder_status.json"))
        commands.insert(0, (RECORDER, recorder_command(params, workdir)))
    if part.split:
        commands.insert(0, (PROBE, probe_command(part, sc, workdir)))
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
        _supervise(procs, sc.n_steps, workdir, opts, progress,
                   domain_id=lock.domain_id, remote=list(part.remote))
        run = _collect(sc, workdir, list(part.local), lock.domain_id)
        if part.recorder:
            run.bag = Path(opts.bag)
            run.bag_counts = _finish_recording(procs, sc, workdir, opts.stall_timeout, part)
        ok = True
        return run
    finally:
        _stop(procs)
        lock.release()
        if ok and not opts.log_dir:
            shutil.rmtree(workdir, ignore_errors=True)


def _peers_status(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _no_peers(opts: GraphOptions, workdir: Path, domain_id: int, remote: list[str]
              ) -> PeersMissingError:
    missing = _peers_status(workdir / "peers.json").get("missing", remote)
    how = (f"discovery {opts.discovery}"
           + (f", static peers {','.join(opts.peers)}" if opts.peers else ""))
    hint = (" (LOCALHOST discovery finds other hosts only through --peers)"
            if opts.discovery == "localhost" and not opts.peers else "")
    return PeersMissingError(
        f"peers never appeared within {opts.peer_timeout:g} s: no node "
        f"{', '.join(m.replace('_', '-') for m in missing)} on ROS domain {domain_id} "
        f"({how}){hint}; start the other part(s) with the same --domain-id, scenario and "
        "discovery options, or raise --peer-timeout", list(missing))


def _supervise(procs: dict[str, subprocess.Popen], n: int, workdir: Path, opts: GraphOptions,
               progress: Callable[[int, int], None] | None, *, domain_id: int = -1,
               remote: list[str] | None = None) -> None:
    """Poll the processes until every one but the recorder has exited 0.

    A split part first waits for its peers (the probe's ``peers.json``), for at most
    ``opts.peer_timeout`` s; the stall clock starts when they are there.
    """
    stall_timeout = opts.stall_timeout
    waiting = PROBE in procs
    last_k, last_change = -1, time.monotonic()
    while True:
        running = 0
        for name, p in procs.items():
            rc = p.poll()
            if rc is None:
                # the probe has done its job once t_n was seen (its DDS teardown may linger)
                running += name != RECORDER and not (name == PROBE and last_k >= n)
            elif rc != 0 or name == RECORDER:
                _stop(procs)
                why = f"signal {-rc}" if rc < 0 else f"status {rc}"
                tail = _tail(workdir / f"{name}.log")
                raise NodeDiedError(f"node {name!r} died ({why}); the other nodes were stopped",
                                    name, tail)
        if not running:
            return
        now = time.monotonic()
        if waiting:
            # Sim time running proves the peers are there, even before the probe has seen
            # every name (node-name discovery can lag behind the data's).
            if (_peers_status(workdir / "peers.json").get("found")
                    or _read_progress(workdir / "progress") >= 0):
                waiting, last_change = False, now
            elif now - last_change > opts.peer_timeout:
                err = _no_peers(opts, workdir, domain_id, remote or [])
                _stop(procs)
                raise err
            time.sleep(0.05)  # poll period of the supervisor, not a synchronisation
            continue
        k = _read_progress(workdir / "progress")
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


def _expected_counts(sc: Scenario, workdir: Path, local: tuple[str, ...]
                     ) -> dict[str, tuple[int, list[str]]]:
    """Messages per node that the bag must hold: a local node's own count (its record); a
    node of another part publishes ``n + 1`` samples on each of its streams (every stream
    carries each ``k = 0 .. n`` once, the relays' zeros included), and ``/clock``, whose
    count depends on wall timing, is complete when its newest stamp is ``t_n`` (``-1``)."""
    expected = {}
    for node, topics in published_topics(sc).items():
        names = [t for t, _ in topics]
        if node in local:
            with np.load(workdir / f"{node}.npz") as z:
                expected[node] = (int(z["n_published"]), names)
        else:
            expected[node] = (-1 if node == "clock" else (sc.n_steps + 1) * len(names), names)
    return expected


def _finish_recording(procs: dict[str, subprocess.Popen], sc: Scenario, workdir: Path,
                      stall_timeout: float, part: Part | None = None) -> dict[str, int]:
    """Every node has finished: wait until the recorder has written all they published,
    then SIGINT it (it closes the bag); returns the recorded counts per topic.

    Raises
    ------
    GraphError
        The recorder stopped making progress short of the published counts, or did not
        close the bag cleanly.
    """
    from ros_fdsmc.nodes.messages import period_ns

    local = part.local if part is not None else tuple(published_topics(sc))
    expected = _expected_counts(sc, workdir, local)
    t_n = sc.n_steps * period_ns(sc.control_period)
    rec, status_path = procs[RECORDER], workdir / "recorder_status.json"
    last, last_change, counts = -1, time.monotonic(), {}

    def complete(n: int, ts: list[str]) -> bool:
        if n < 0:
            return _read_newest(status_path).get("/clock", -1) >= t_n
        return sum(counts.get(t, 0) for t in ts) >= n

    while True:
        counts = _read_status(status_path)
        if all(complete(n, ts) for n, ts in expected.values()):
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
        if want >= 0 and got != want:
            raise GraphError(f"node {n!r} published {want} messages, the bag has {got}")
    return counts


def _read_status(path: Path) -> dict[str, int]:
    try:
        return {k: int(v) for k, v in json.loads(path.read_text())["counts"].items()}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def _read_newest(path: Path) -> dict[str, int]:
    try:
        return {k: int(v) for k, v in json.loads(path.read_text())["newest_ns"].items()}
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


def read_records(workdir: str | Path, names: list[str]) -> dict[str, dict[str, np.ndarray]]:
    """The records (``<workdir>/<node>.npz``) of ``names``, e.g. to :func:`assemble` the
    parts of a split run (each part's ``--log-dir``).

    Raises
    ------
    GraphError
        A node left no record.
    """
    records = {}
    for name in names:
        path = Path(workdir) / f"{name}.npz"
        if not path.is_file():
            raise GraphError(f"node {name!r} finished without writing its record {path}")
        with np.load(path) as z:
            records[name] = {k: z[k] for k in z.files}
    return records


def _collect(sc: Scenario, workdir: Path, names: list[str], domain_id: int) -> GraphRun:
    records = read_records(workdir, names)
    messages = sum(int(r["n_published"]) for r in records.values())
    rejected = {name: int(r["rejected"]) for name, r in records.items()}
    if "clock" in records:
        clock = records["clock"]
        wall = float(clock["wall_last"]) - float(clock["wall_first"])
    else:  # the probe followed /clock (wall times on this host)
        st = _peers_status(workdir / "peers.json")
        wall = float(st.get("wall_last", np.nan)) - float(st.get("wall_first", np.nan))
    whole = all(spec.name in records for spec in nodes_for(sc))
    return GraphRun(result=assemble(sc, records) if whole else None, step_wall_s=wall,
                    messages=messages, domain_id=domain_id, rejected=rejected,
                    records=records, part=tuple(names), duration=float(sc.duration))


def probe_main(argv: list[str] | None = None) -> int:
    """The peer probe of a split part (``python -m ros_fdsmc.nodes.launch --peers ...``).

    An rclpy node (hidden name ``_fdsmc_peers_<pid>``) that lists the graph's node names every
    0.1 s and rewrites ``--status`` (JSON: ``found``, ``missing``) until every name of
    ``--peers`` is there. Without ``--progress`` it then exits 0. With it (a part without the
    clock node) it follows ``/clock`` and writes the newest sample index to ``--progress``
    like the clock node does, plus the wall times of ``t_0`` and the last stamp to the status,
    and exits 0 once ``/clock`` reaches ``--last-ns``: the clock's part ends the run.
    """
    import argparse

    ap = argparse.ArgumentParser(prog="python -m ros_fdsmc.nodes.launch",
                                 description=probe_main.__doc__)
    ap.add_argument("--peers", required=True, help="comma-separated node names to wait for")
    ap.add_argument("--status", required=True, help="JSON status file")
    ap.add_argument("--progress", default="", help="progress file (follow /clock)")
    ap.add_argument("--h-ns", type=int, default=1, help="control period (ns)")
    ap.add_argument("--last-ns", type=int, default=-1, help="stamp of the last sample (ns)")
    a = ap.parse_args(argv)

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from ros_fdsmc.nodes.qos import latest_qos

    wanted = [w for w in a.peers.split(",") if w]
    state = {"found": False, "missing": wanted, "wall_first": None, "wall_last": None}
    newest = [-1, 0.0]  # stamp (ns), wall time of the last progress write

    def write(path: str, text: str) -> None:
        with open(f"{path}.tmp", "w") as fh:
            fh.write(text)
        os.replace(f"{path}.tmp", path)

    def on_clock(msg: Clock) -> None:
        ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        if ns <= newest[0]:
            return
        now = time.perf_counter()
        newest[0] = ns
        if state["wall_first"] is None:
            state["wall_first"] = now
        state["wall_last"] = now
        if now - newest[1] > 0.25 or ns >= a.last_ns:
            newest[1] = now
            write(a.progress, f"{ns // a.h_ns}\n")

    rclpy.init()
    node = rclpy.create_node(f"_fdsmc_peers_{os.getpid()}")
    if a.progress:
        node.create_subscription(Clock, "/clock", on_clock, latest_qos())
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    status = 130
    try:
        while rclpy.ok():
            if a.progress and newest[0] >= a.last_ns:  # t_n seen: the peers were there
                state["found"], state["missing"] = True, []
                write(a.status, json.dumps(state))
                status = 0
                break
            if not state["found"]:
                seen = {name for name, _ns in node.get_node_names_and_namespaces()}
                state["missing"] = [w for w in wanted if w not in seen]
                state["found"] = not state["missing"]
                write(a.status, json.dumps(state))
                if state["found"] and not a.progress:
                    status = 0
                    break
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":  # pragma: no cover - the probe process
    sys.exit(probe_main())
