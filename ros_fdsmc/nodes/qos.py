"""QoS of the graph's topics (see ``msgs_config/topics.yaml`` and ``docs/graph.md``).

Every data stream is RELIABLE, KEEP_LAST with a depth larger than anything the lockstep
protocol can have in flight, and TRANSIENT_LOCAL so that a subscriber matched late (start-up)
still receives every sample published before it appeared. The protocol bounds what is in
flight (:func:`ros_fdsmc.nodes.lockstep.history_depth`), so the depth never decides
whether a message survives. The QoS *kind* of each topic is in
:data:`ros_fdsmc.nodes.topology.TOPICS`.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ros_fdsmc.nodes.lockstep import history_depth

__all__ = ["history_depth", "latest_qos", "qos_for", "stream_qos"]



def stream_qos(depth: int) -> QoSProfile:
    """RELIABLE, KEEP_LAST(``depth``), TRANSIENT_LOCAL: joint states, torques, diagnostics."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def latest_qos() -> QoSProfile:
    """RELIABLE, KEEP_LAST(1), TRANSIENT_LOCAL: monotone values where only the newest matters
    (``/clock`` as the progress acknowledgement, rejection counters)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_for(kind: str, depth: int) -> QoSProfile:
    """The profile of a QoS kind of :data:`ros_fdsmc.nodes.topology.TOPICS`."""
    return stream_qos(depth) if kind == "stream" else latest_qos()
