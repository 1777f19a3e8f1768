"""Topology of the node graph, without rclpy: its nodes, topics, QoS kinds and shared defaults.

The one place the graph's shape is written down: the nodes (:func:`nodes_for`), the topic
each node publishes (:data:`TOPICS`, :func:`published_topics`), the QoS kind of each topic
(``stream`` or ``latest``, ``nodes/topic_qos.py`` turns them into profiles) and the defaults of the
window and the clock stride that the nodes, the launcher and the CLI share.
``msgs_config/topics.yaml`` documents the same table; ``tests/nodes/test_topology.py`` checks
that both agree.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ros_fdsmc.sim.scenario import Scenario

#: Version of the graph's public node protocol (docs/protocol.md), stored in the bag's run
#: configuration as ``protocol_version``.
PROTOCOL_VERSION = 2
#: Back-pressure window (samples a simulator may run ahead of ``/clock``).
DEFAULT_WINDOW = 64
#: ``/clock`` every 10 samples: every node receives /clock, and 10 cuts the graph's CPU per
#: step by about a third (docs/measurements.md); it must stay <= the window.
DEFAULT_CLOCK_STRIDE = 10
#: Name of the recorder process (``ros_fdsmc.nodes.recorder``) when the run is recorded.
RECORDER = "recorder"
#: The recorder's acknowledgement topic, one of the clock node's ``ack_topics``.
RECORDER_ACK = "/recorder/ack"
#: The sim clock and progress acknowledgement.
CLOCK = "/clock"
#: The wall-clock mode's start: a ``rosgraph_msgs/Clock`` carrying the epoch (wall time, ns
#: since 1970, ``time.time_ns``) of tick 0, latched; published once by the clock node.
WALL_START = "/wall_start"
#: Lockstep (the default: every node waits for its inputs) or the wall clock.
CLOCK_MODES = ("lockstep", "wall")
#: The controller's diagnostics (only when the controller has diagnostic labels).
DIAGNOSTICS = "/controller/diagnostics"
#: The controller's live gain changes (``nodes/tuning_params.py``): not a lockstep stream.
PARAM_CHANGES = "/controller/param_changes"
#: Columns of the torque arrays (``tau_cmd``, the master's ``tau_applied``).
TORQUE_COLUMNS = ("k", "tau1", "tau2")
#: ``/slave/tau_applied`` (protocol 2): ``j_cmd`` = index of the command applied at sample ``k``
#: (``-1``: none yet). Readers also accept the protocol-1 layout ``TORQUE_COLUMNS``.
APPLIED_COLUMNS = ("k", "tau1", "tau2", "j_cmd")
#: Message types of the graph's topics.
JOINT_STATE = "sensor_msgs/msg/JointState"
ARRAY = "std_msgs/msg/Float64MultiArray"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
#: Nodes ``GraphOptions.only`` accepts (``-`` may replace ``_``): the graph's and the recorder.
PART_NODES = ("clock", "master", "relay_master", "master_pd", "slave", "relay_slave",
              "controller", RECORDER)


def joint_states(robot: str) -> str:
    """``/<robot>/joint_states``: the robot's samples (``stream``)."""
    return f"/{robot}/joint_states"


def tau_cmd(robot: str) -> str:
    """``/<robot>/tau_cmd``: the command of each sample (``stream``)."""
    return f"/{robot}/tau_cmd"


def tau_applied(robot: str) -> str:
    """``/<robot>/tau_applied``: the torque the delay relay applies (``stream``)."""
    return f"/{robot}/tau_applied"


#: Every data topic: name -> (type, QoS kind, publishing node). The slave's and the
#: diagnostics exist only in sync scenarios (and with a controller that has diagnostics).
TOPICS: dict[str, tuple[str, str, str]] = {
    CLOCK: (CLOCK_TYPE, "latest", "clock"),
    joint_states("master"): (JOINT_STATE, "stream", "master"),
    joint_states("slave"): (JOINT_STATE, "stream", "slave"),
    tau_cmd("master"): (ARRAY, "stream", "master_pd"),
    tau_applied("master"): (ARRAY, "stream", "relay_master"),
    tau_cmd("slave"): (ARRAY, "stream", "controller"),
    tau_applied("slave"): (ARRAY, "stream", "relay_slave"),
    DIAGNOSTICS: (ARRAY, "stream", "controller"),
}


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: its name and the module (``ros_fdsmc.nodes.<module>``)."""

    name: str
    module: str


def nodes_for(scenario: Scenario) -> list[NodeSpec]:
    """The nodes ``scenario`` needs (the slave's three only in sync scenarios)."""
    specs = [NodeSpec("clock", "clock"), NodeSpec("master", "robot_sim"),
             NodeSpec("relay_master", "relay"), NodeSpec("master_pd", "master_pd")]
    if scenario.slave is not None:
        specs += [NodeSpec("slave", "robot_sim"), NodeSpec("relay_slave", "relay"),
                  NodeSpec("controller", "controller")]
    return specs


def published_topics(sc: Scenario) -> dict[str, list[tuple[str, str]]]:
    """Per node of ``sc``'s graph, the data topics it publishes as ``(name, type)``.

    Every one of them carries a deterministic stamp (``docs/bags.md``): the JointState
    header, ``data[0] = k`` of the Float64MultiArrays, the Clock's own time.
    ``/<node>/rejected`` counters are not data and are not recorded.
    """
    from ros_fdsmc.sim.controllers import make_controller

    nodes = {spec.name for spec in nodes_for(sc)}
    with_diag = sc.slave is not None and bool(tuple(make_controller(sc).diagnostic_labels))
    out: dict[str, list[tuple[str, str]]] = {}
    for node in _RECORD_ORDER:  # the bag's topic order
        if node in nodes:
            out[node] = [(name, t) for name, (t, _q, pub) in TOPICS.items()
                         if pub == node and (name != DIAGNOSTICS or with_diag)]
    return out


def event_topics(sc: Scenario) -> list[tuple[str, str]]:
    """Recorded topics outside the lockstep streams, as ``(name, type)``: the controller's
    :data:`PARAM_CHANGES` when its controller has tunable gains (any number of messages,
    stamped ``k h``; not covered by the recorder's acknowledgement nor its strict stamps)."""
    from ros_fdsmc.control.tuning import tunable
    from ros_fdsmc.sim.controllers import make_controller

    if sc.slave is None or not tunable(make_controller(sc, keep_history=True)):
        return []
    return [(PARAM_CHANGES, ARRAY)]


def schedule_topics(sc: Scenario) -> list[tuple[str, str]]:
    """The wall-clock mode's ``/<node>/schedule`` topics, as ``(name, type)``: per tick of each
    graph node, when it ran and which inputs it took (:mod:`ros_fdsmc.core.wall_clock`);
    chunks of rows, stamped by their first row's index; what ``simulate --replay`` reads."""
    return [(f"/{spec.name}/schedule", ARRAY) for spec in nodes_for(sc)]


_RECORD_ORDER = ("clock", "master", "relay_master", "slave", "relay_slave", "master_pd",
                 "controller")


def recorded_per_node(expected: Mapping[str, tuple[int, Sequence[str]]],
                      counts: Mapping[str, int]) -> dict[str, tuple[int, int]]:
    """``{node: (recorded, published)}`` for each entry of ``expected`` (node -> the number of
    messages it published and its topics), from ``counts`` (messages recorded per topic)."""
    return {node: (sum(counts.get(t, 0) for t in topics), want)
            for node, (want, topics) in expected.items()}


def shortfall(expected: Mapping[str, tuple[int, Sequence[str]]], counts: Mapping[str, int]
              ) -> dict[str, tuple[int, int]]:
    """The entries of :func:`recorded_per_node` not covered yet; empty when all are there."""
    return {node: (got, want) for node, (got, want) in recorded_per_node(expected, counts).items()
            if got < want}
