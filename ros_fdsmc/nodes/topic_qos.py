"""QoS of the graph's topics (see ``msgs_config/topics.yaml`` and ``docs/graph.md``).

Every data stream is RELIABLE, KEEP_LAST with a depth larger than anything the lockstep
protocol can have in flight, and TRANSIENT_LOCAL so that a subscriber matched late (start-up)
still receives every sample published before it appeared. The protocol bounds what is in
flight (:func:`ros_fdsmc.protocol.lockstep.history_depth`), so the depth never decides
whether a message survives. The QoS *kind* of each topic is in
:data:`ros_fdsmc.protocol.topology.TOPICS`.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ros_fdsmc.protocol.lockstep import history_depth

__all__ = ["history_depth", "input_qos", "latest_qos", "qos_to_dict", "stream_qos",
           "subscription_qos"]


def stream_qos(depth: int) -> QoSProfile:
    """RELIABLE, KEEP_LAST(``depth``), TRANSIENT_LOCAL: joint states, torques, diagnostics."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def input_qos() -> QoSProfile:
    """RELIABLE, KEEP_ALL, TRANSIENT_LOCAL: every input subscription of a graph node.

    A reader's KEEP_LAST history is shared by all the writers of a topic, so a burst from a
    foreign publisher would evict the expected samples before the node takes them (the run
    would wait for them forever). A KEEP_ALL reader evicts nothing: every sample is taken,
    the foreign ones are rejected and counted, and when the reader's resource limits are
    reached Fast DDS refuses further samples, which a reliable writer sends again. It matches
    every publisher :func:`stream_qos` and :func:`latest_qos` describe (history never decides
    matching).
    """
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def wall_input_qos() -> QoSProfile:
    """BEST_EFFORT, KEEP_LAST(:data:`WALL_INPUT_DEPTH`), VOLATILE: an input of a graph node in
    the wall-clock mode, which only ever uses the newest sample that has arrived.

    A reliable reader delivers in order: one sample lost on a lossy link would hold every
    later one back until it is repaired (a heartbeat period), so the node would act on
    stale data while newer samples wait in its queue. Best effort hands over what arrives,
    as it arrives (a newer index supersedes, :class:`~ros_fdsmc.core.wall_clock.Newest`); the
    recorder stays reliable, so the bag still holds every sample. It matches the reliable
    writers of :func:`stream_qos`.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=WALL_INPUT_DEPTH,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


#: Samples a wall-clock input may queue before the oldest is dropped (100 ms at 1 kHz).
WALL_INPUT_DEPTH = 100


def latest_qos(depth: int = 1) -> QoSProfile:
    """RELIABLE, KEEP_LAST(``depth``, default 1), TRANSIENT_LOCAL: monotone values where only
    the newest matters (``/clock`` as the progress acknowledgement, rejection counters).

    A subscriber that must see every message, a foreign one included (so that it can reject
    and count it rather than have it superseded unread), asks for a deeper history; the
    publisher's depth 1 still gives a late subscriber only the newest.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def subscription_qos(depth: int, reliability: ReliabilityPolicy,
                     durability: DurabilityPolicy) -> QoSProfile:
    """A recorder subscription: KEEP_ALL for ``depth`` 0, else KEEP_LAST(``depth``)."""
    if depth == 0:
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1)
    else:
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth)
    qos.reliability = reliability
    qos.durability = durability
    return qos


def _duration_dict(d) -> dict[str, int]:
    from rclpy.duration import Infinite

    ns = d.nanoseconds
    if ns >= Infinite.nanoseconds:  # what rosbag2 stores for an infinite duration
        return {"sec": 2147483647, "nsec": 4294967295}
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(q: QoSProfile) -> dict:
    """A discovered QoS profile as the mapping :func:`ros_fdsmc.bag.writer.normalize_qos` takes."""
    return {
        "history": q.history.name.lower(),
        "depth": int(q.depth),
        "reliability": q.reliability.name.lower(),
        "durability": q.durability.name.lower(),
        "deadline": _duration_dict(q.deadline),
        "lifespan": _duration_dict(q.lifespan),
        "liveliness": q.liveliness.name.lower(),
        "liveliness_lease_duration": _duration_dict(q.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions),
    }
