"""What every node of the graph shares: the scenario parameters, rejection counting, finishing.

Each node declares the same scenario parameters (``scenario``, ``controller``,
``delay_placement``, ``duration``, ``L``, ``param_files``, ...) and builds the very same
validated :class:`~ros_fdsmc.sim.scenario.Scenario` with
:func:`~ros_fdsmc.sim.scenario.build_scenario`, then takes its own part of it. Its physical
parameters are declared too (so ``ros2 param`` shows them), initialised from the scenario, and an
override that disagrees with the parameter files (``-p name:=value``) is refused at start-up.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from std_msgs.msg import UInt64

from ros_fdsmc.errors import ParameterError
from ros_fdsmc.nodes import time_guard  # noqa: F401 - guards rclpy's /clock callback
from ros_fdsmc.nodes.messages import RejectedMessage, period_ns
from ros_fdsmc.nodes.topic_qos import input_qos, latest_qos, wall_input_qos
from ros_fdsmc.protocol.lockstep import ConflictingSample, OutOfSequence, history_depth
from ros_fdsmc.protocol.rejections import CONFLICTING, MALFORMED, OUT_OF_SEQUENCE, RejectionLog
from ros_fdsmc.protocol.topology import CLOCK_MODES, DEFAULT_WINDOW
from ros_fdsmc.sim.controllers import controller_config
from ros_fdsmc.sim.scenario import Scenario, build_scenario, slave_delay_steps

EXECUTORS = ("events", "single")
#: ``wall_inputs`` values: the wall-clock mode's input reliability.
WALL_INPUTS = ("reliable", "best-effort")
#: Publishers' history (samples) in the wall-clock mode: 10 s at h = 1 ms that a reliable
#: subscriber (the recorder) may fall behind before a sample is lost (the run then says so).
WALL_HISTORY = 10_000

#: (name, default, description) of the scenario parameters every node declares.
SCENARIO_PARAMETERS: tuple[tuple[str, Any, str], ...] = (
    ("scenario", "sync-nominal", "chaos | sync-nominal | sync-uncertain"),
    ("controller", "pd", "slave controller type (make_controller)"),
    ("controller_module", "", "PATH:CLASS of a user's controller class (replaces controller); "
                              "'' = none"),
    ("delay_placement", "through-relay", "through-relay | at-actuator"),
    ("duration", 20.0, "simulated time (s), a whole number of control periods"),
    ("L", -1.0, "dead time (s) of the chaos robot or of the master; < 0: from the files"),
    ("param_files", Parameter.Type.STRING_ARRAY,
     "user parameter files merged over msgs_config/params/default.yaml, in order"),
    ("window", DEFAULT_WINDOW, "back-pressure window: a simulator publishes sample k only once "
                   "/clock >= t_(k - window); whole number >= 1"),
    ("executor", "events", "events (rclpy.experimental.EventsExecutor) | single"),
    ("record_path", "", "write this node's trajectory (.npz) here when done; '' = off"),
    ("clock_mode", "lockstep", "lockstep (each node waits for its inputs; the default) | wall "
                               "(each node ticks on the wall clock, docs/wallclock.md)"),
    ("wall_inputs", "reliable", "wall clock only: reliable (every input sample, in order; the "
                                "default) | best-effort (what arrives, as it arrives: for lossy "
                                "links, where a reliable reader waits for each repair)"),
)


class GraphNode(Node):
    """Base of the graph's nodes (do not run it on its own).

    Contract of a subclass:

    1. ``__init__(self, name=<default node name>, **kwargs)`` calls ``super().__init__(name,
       **kwargs)`` first; the scenario (:attr:`scenario`), ``h``, ``h_ns``, ``n``,
       ``window`` and the stream ``depth`` are then set. It calls :meth:`mirror_parameters`
       with the values it derives from the scenario, and raises
       :class:`~ros_fdsmc.errors.ParameterError` for anything it cannot run.
    2. It creates its outputs with :meth:`publisher` (so :meth:`finalize` waits until they
       are acknowledged) and its inputs with :meth:`subscribe` (raw, KEEP_ALL); every
       lockstep rule (next expected index, advance gate, clock merging) is an object of
       :mod:`ros_fdsmc.protocol.lockstep`, the node only connects topics to it.
    3. It publishes only through :meth:`publish` (``self.publish(pub, data)``), which counts
       :attr:`n_published`; nothing counts by hand.
    4. A malformed or out-of-order input is passed to :meth:`reject` (counted, logged, the
       value is dropped).
    5. It calls :meth:`mark_done` once it has produced and consumed everything of samples
       ``0 .. n`` (and ignores input after that).
    6. It overrides :meth:`record` to return its part of the trajectory (``.npz`` arrays),
       and :meth:`report` if it has more to log at shutdown.

    Parameters
    ----------
    name : str
        Default node name (``-r __node:=...`` renames it).
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context=``, ``parameter_overrides=``, ...).
    """

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.rejected: dict[str, int] = {}
        #: Rejections per resolved topic and reason, with the topic's publishers then.
        self.rejections = RejectionLog(self._publisher_names)
        self._input_names: dict[str, str] = {}
        self.n_published = 0
        #: CPU seconds (all threads of the process) spent spinning; set by ``spin.run_node``.
        self.cpu_spin_s = float("nan")
        self.done_future = Future()
        self._own_pubs: list = []
        for pname, default, text in SCENARIO_PARAMETERS:
            self.declare_parameter(pname, default, ParameterDescriptor(description=text))
        self.scenario = self._build_scenario()
        sc = self.scenario
        self.h = sc.control_period
        self.h_ns = period_ns(self.h)
        self.n = sc.n_steps
        self.window = self._int_param("window", 1)
        # an uncertain slave delay: its d_max bounds the relay's look-ahead d_min (and the
        # nominal delay) from above, so the depth still bounds what is in flight (graph.md)
        d_max = max(sc.master.delay_steps, sc.slave.delay_steps if sc.slave else 0,
                    sc.slave_delay.d_max if sc.slave else 0)
        self.depth = history_depth(self.window, d_max)
        mode = self._param("clock_mode")
        if mode not in CLOCK_MODES:
            raise ParameterError(f"`clock_mode` = {mode!r} must be one of {', '.join(CLOCK_MODES)}")
        #: Whether the node ticks on the wall clock (:mod:`ros_fdsmc.nodes.wall_ticker`).
        self.wall = mode == "wall"
        if self.wall:  # no back-pressure: a slow recorder may lag by seconds, not lose data
            self.depth = max(self.depth, WALL_HISTORY)
        self.wall_inputs = self._param("wall_inputs")
        if self.wall_inputs not in WALL_INPUTS:
            raise ParameterError(f"`wall_inputs` = {self.wall_inputs!r} must be one of "
                                 f"{', '.join(WALL_INPUTS)}")
        self.executor_kind = self._param("executor")
        if self.executor_kind not in EXECUTORS:
            raise ParameterError(f"`executor` = {self.executor_kind!r} must be one of "
                                 f"{', '.join(EXECUTORS)}")
        self.mirror_parameters({"control_period": sc.control_period,
                                "reference_amplitude": sc.reference.amplitude,
                                "reference_omega": sc.reference.omega}, files=False)
        self._rejected_pub = self.create_publisher(UInt64, "~/rejected", latest_qos())

    # -- parameters -------------------------------------------------------------------------
    def _param(self, name: str) -> Any:
        try:
            return self.get_parameter(name).value
        except ParameterUninitializedException:
            return None

    def _int_param(self, name: str, minimum: int) -> int:
        v = self._param(name)
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise ParameterError(f"`{name}` = {v!r} must be a whole number >= {minimum}")
        return v

    def _build_scenario(self) -> Scenario:
        L = self._param("L")
        ctrl = controller_config(self._param("controller"), self._param("delay_placement"),
                                 self._param("controller_module") or "")
        return build_scenario(self._param("scenario"),
                              param_files=list(self._param("param_files") or []),
                              duration=self._param("duration"),
                              L=None if L is None or L < 0 else L, controller=ctrl)

    def mirror_parameters(self, derived: dict[str, Any], files: bool = True) -> None:
        """Declare this node's parameters from the scenario and refuse disagreeing overrides.

        ``derived`` maps names to the values the scenario computed; the node's block of the
        parameter files (``scenario.params[node_name]``) is declared as well.
        """
        own = dict(self.scenario.params.get(self.get_name(), {})) if files else {}
        own.update(derived)
        for pname, value in own.items():
            if self.has_parameter(pname):
                continue
            if isinstance(value, float) and not math.isfinite(value):
                continue
            self.declare_parameter(pname, value, ParameterDescriptor(
                description="from the scenario (parameter files); read-only in effect"))
            got = self._param(pname)
            if not _same(got, value):
                raise ParameterError(
                    f"`{self.get_name()}.{pname}` = {got!r} disagrees with the parameter files "
                    f"({value!r}); set it in a --params file so every node sees it")

    # -- helpers for subclasses ---------------------------------------------------------------
    def slave_depth(self) -> int:
        """Delay-line depth of the slave relay (0 for ``at-actuator``)."""
        return slave_delay_steps(self.scenario)

    def publisher(self, msg_type, topic: str, qos):
        """Create a publisher that :meth:`finalize` waits on (publish with :meth:`publish`)."""
        pub = self.create_publisher(msg_type, topic, qos)
        self._own_pubs.append(pub)
        return pub

    def input_qos(self):
        """QoS of this node's input subscriptions (:meth:`subscribe`)."""
        return (wall_input_qos() if self.wall and self.wall_inputs == "best-effort"
                else input_qos())

    def register_input(self, topic: str, resolved: str) -> None:
        """Name an input created elsewhere (the wall clock's takers) for :meth:`reject`."""
        self._input_names[topic] = resolved

    def subscribe(self, msg_type, topic: str, callback: Callable[[bytes], None]):
        """Subscribe to an input ``topic`` (raw bytes, :func:`~ros_fdsmc.nodes.topic_qos.input_qos`:
        KEEP_ALL, so that no burst evicts the expected samples; in the wall-clock mode with
        ``wall_inputs:=best-effort`` :func:`~ros_fdsmc.nodes.topic_qos.wall_input_qos`);
        :meth:`reject` names it by its resolved name."""
        sub = self.create_subscription(msg_type, topic, callback, self.input_qos(), raw=True)
        self._input_names[topic] = sub.topic_name
        return sub

    def _publisher_names(self, topic: str) -> list[str]:
        return [f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                for i in self.get_publishers_info_by_topic(topic)]

    def publish(self, pub, data) -> None:
        """Publish ``data`` (a message or its serialised bytes) on ``pub`` and count it."""
        pub.publish(data)
        self.n_published += 1

    def reject(self, topic: str, exc: RejectedMessage) -> None:
        """Count and log (rate-limited) a rejected message; publish the running total."""
        self.rejected[topic] = self.rejected.get(topic, 0) + 1
        why = (CONFLICTING if isinstance(exc, ConflictingSample) else
               OUT_OF_SEQUENCE if isinstance(exc, OutOfSequence) else MALFORMED)
        self.rejections.add(self._input_names.get(topic, topic), why)
        total = sum(self.rejected.values())
        self.get_logger().warning(f"rejected a message on {topic}: {exc} ({total} rejected so "
                                  "far; waiting for a valid one)", throttle_duration_sec=1.0)
        self._rejected_pub.publish(UInt64(data=total))

    def mark_done(self) -> None:
        """The node has produced and consumed everything its part of the run needs."""
        if not self.done_future.done():
            self.done_future.set_result(True)

    @property
    def done(self) -> bool:
        """Whether :meth:`mark_done` was called."""
        return self.done_future.done()

    def record(self) -> dict[str, np.ndarray]:
        """This node's part of the trajectory (overridden)."""
        return {}

    def finalize(self, timeout_s: float = 5.0) -> None:
        """Wait until every published message is acknowledged, then write ``record_path``."""
        for pub in self._own_pubs:
            pub.wait_for_all_acked(Duration(seconds=timeout_s))
        path = self._param("record_path")
        if path:
            rec = self.record()
            rec["n_published"] = np.asarray(self.n_published)
            rec["rejected"] = np.asarray(sum(self.rejected.values()))
            rec["rejections"] = np.asarray(json.dumps(self.rejections.as_dict()))
            rec["cpu_spin_s"] = np.asarray(self.cpu_spin_s)
            tmp = f"{path}.part"  # whole or absent: the launcher takes its presence as done
            with open(tmp, "wb") as fh:
                np.savez(fh, **rec)
            os.replace(tmp, path)

    def report(self) -> None:
        """Log the rejection counters (called at shutdown)."""
        if self.rejected:
            self.get_logger().warning(f"rejected messages: {self.rejected}")
        else:
            self.get_logger().info("no rejected messages")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float | int) and not isinstance(b, bool):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)
    return a == b


PARAMETER_EXCEPTIONS = (ParameterError, ParameterException)
