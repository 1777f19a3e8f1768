"""Options of a graph run and the planning of its part (no rclpy).

:class:`GraphOptions` validates everything a run needs before anything starts; a run can be
split over hosts (``docs/multihost.md``): ``GraphOptions.only`` names the nodes of this
*part* and :func:`plan_part` says which processes this launcher starts and which are its peers.
"""

from __future__ import annotations

import ipaddress
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ros_fdsmc.core.validate import choice
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.protocol.lockstep import validate_stride
from ros_fdsmc.protocol.topology import (
    CLOCK_MODES,
    DEFAULT_CLOCK_STRIDE,
    DEFAULT_WINDOW,
    PART_NODES,
    RECORDER,
    nodes_for,
)
from ros_fdsmc.sim.scenario import Scenario, build_scenario

#: Nodes ``--external`` accepts: the graph's (the recorder is not a graph node).
EXTERNAL_NODES = tuple(n for n in PART_NODES if n != RECORDER)
#: Largest ROS_DOMAIN_ID Fast DDS supports on Linux with the default port mapping.
MAX_DOMAIN_ID = 101


#: Default ``GraphOptions.compose`` (the fastest here, docs/measurements.md).
DEFAULT_COMPOSE = "all"

#: ``GraphOptions.discovery`` -> ``ROS_AUTOMATIC_DISCOVERY_RANGE``.
DISCOVERY_RANGES = {"localhost": "LOCALHOST", "subnet": "SUBNET"}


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
    compose : {'none', 'sides', 'all'}
        Which graph nodes share a container process (:mod:`ros_fdsmc.launch.compose`).
    recorder_in_container : bool
        Run the recorder inside the ``all`` container, on the graph's executor (one process
        fewer, but slower than its own process on a second core, docs/graph.md; and a
        container killed by a signal leaves the bag unclosed, for the reader to recover).
        Needs ``compose='all'``, a bag, no ``--only`` and no ``external``.
    controller_module : str
        ``PATH:CLASS`` of a user's controller class (replaces ``controller``; ``''``: none).
    external : tuple of str
        Graph nodes the user starts (``--external``, :mod:`ros_fdsmc.launch.external`): the
        launcher starts the others and waits for these by name.
    clock : {'lockstep', 'wall'}
        ``lockstep`` (default): every node waits for its inputs, the run is a function of its
        parameters. ``wall``: every node ticks on the wall clock at the control period, nothing
        waits (docs/wallclock.md); the bag records the schedule that ``simulate --replay``
        re-runs exactly.
    wall_inputs : {'reliable', 'best-effort'}
        Reliability of the graph nodes' inputs in the wall-clock mode: ``reliable`` (every
        sample, in order; on a lossy link a reader waits for each repair) or ``best-effort``
        (what arrives, as it arrives; the recorder stays reliable).
    delay : tuple of (str, value)
        Overrides of the slave relay's delay model (the ``--delay-*`` flags: ``delay_model``,
        ``delay_min``, ``delay_max`` (s), ``delay_loss``, ``delay_trace``, ``delay_seed``);
        ``()``: the parameter files' model.
    """

    scenario: str = "sync-nominal"
    controller: str = "pd"
    delay_placement: str = "through-relay"
    duration: float = 20.0
    L: float | None = None
    params: tuple[str, ...] = ()
    domain_id: int | None = None
    executor: str = "events"
    window: int = DEFAULT_WINDOW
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
    compose: str = DEFAULT_COMPOSE
    recorder_in_container: bool = False
    external: tuple[str, ...] = ()
    controller_module: str = ""
    delay: tuple[tuple[str, Any], ...] = ()
    clock: str = "lockstep"
    wall_inputs: str = "reliable"

    def __post_init__(self) -> None:
        object.__setattr__(self, "external", check_external(self.external, self.only))
        delay = tuple((k, v) for k, v in self.delay if v is not None)
        delay = tuple((k, str(Path(v).resolve())) if k == "delay_trace" and v else (k, v)
                      for k, v in delay)
        object.__setattr__(self, "delay", delay)
        choice("compression", self.compression, ("", "zstd"))
        choice("clock", self.clock, CLOCK_MODES)
        choice("wall_inputs", self.wall_inputs, ("reliable", "best-effort"))
        if self.wall_inputs != "reliable" and self.clock != "wall":
            raise ParameterError("`--wall-inputs` applies to `--clock wall` only")
        if self.clock == "wall" and self.recorder_in_container:
            raise ParameterError("`--clock wall` runs the recorder in its own process (no "
                                 "`--recorder-in-container`: it would share the graph's ticks)")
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
        choice("compose", self.compose, ("none", "sides", "all"))
        if self.recorder_in_container and (self.compose != "all" or not self.bag or only
                                           or self.external):
            raise ParameterError("`--recorder-in-container` needs `--compose all`, a bag and "
                                 f"no `--only` or `--external` (got compose {self.compose!r}, "
                                 f"{'a bag' if self.bag else 'no bag'}"
                                 f"{', --only' if only else ''}"
                                 f"{', --external' if self.external else ''})")
        if self.clock_stride >= 1 and self.window < 1:
            raise ParameterError(f"`window` = {self.window!r} must be a whole number >= 1")
        validate_stride(self.clock_stride, self.window, "--clock-stride")
        object.__setattr__(self, "params", tuple(str(Path(p).resolve()) for p in self.params))

    def build_scenario(self) -> Scenario:
        """The scenario every node will build (validated here first)."""
        from ros_fdsmc.sim.controllers import controller_config

        return build_scenario(self.scenario, param_files=list(self.params),
                              duration=self.duration, L=self.L,
                              controller=controller_config(self.controller,
                                                           self.delay_placement,
                                                           self.controller_module),
                              delay=dict(self.delay))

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
    if opts.external:
        return external_part(opts, sc, graph)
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
    return Part(local=local, remote=remote, recorder=RECORDER in opts.only)


def check_external(names: tuple[str, ...], only: tuple[str, ...]) -> tuple[str, ...]:
    """``names`` normalised (``-`` -> ``_``, duplicates dropped).

    Raises
    ------
    ParameterError
        An unknown node name, or ``--external`` together with ``--only``.
    """
    out = tuple(dict.fromkeys(n.strip().replace("-", "_") for n in names))
    bad = [n for n in out if n not in EXTERNAL_NODES]
    if bad:
        known = ", ".join(n.replace("_", "-") for n in EXTERNAL_NODES)
        raise ParameterError(f"`--external` names unknown node(s) {', '.join(map(repr, bad))}; "
                             f"choose from {known}")
    if out and only:
        raise ParameterError("`--external` and `--only` cannot be combined: `--only` already "
                             "names what runs here (the rest are peers)")
    return out


def external_part(opts: GraphOptions, sc: Scenario, graph: list[str]) -> Part:
    """This launcher's part of a run with external nodes: every graph node but them."""
    missing = [n for n in opts.external if n not in graph]
    if missing:
        raise ParameterError(f"`--external`: scenario {sc.name!r} has no node(s) "
                             f"{', '.join(map(repr, missing))}; its nodes are "
                             f"{', '.join(n.replace('_', '-') for n in graph)}")
    return Part(local=tuple(n for n in graph if n not in opts.external),
                remote=tuple(n for n in graph if n in opts.external), recorder=bool(opts.bag))
