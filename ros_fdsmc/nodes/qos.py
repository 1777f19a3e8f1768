"""QoS of the graph's topics (see ``msgs_config/topics.yaml`` and ``docs/graph.md``).

Every data stream is RELIABLE, KEEP_LAST with a depth larger than anything the lockstep
protocol can have in flight, and TRANSIENT_LOCAL so that a subscriber matched late (start-up)
still receives every sample published before it appeared. The protocol bounds what is in
flight, so the depth never decides whether a message survives.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Head-room added to ``window + max dead time`` for the stream depth.
DEPTH_MARGIN = 8


def history_depth(window: int, max_delay_steps: int) -> int:
    """Depth of every data stream: the most samples the protocol can have in flight + margin.

    A simulator publishes sample ``k`` only once ``/clock >= t_(k - window)``, and ``/clock``
    needs every robot's sample ``k - window``: one robot leads the other by at most ``window``
    samples. It also needs the applied torque of sample ``k - 1``, i.e. the command of
    ``k - 1 - d``: a controller lags the robot it drives by at most ``d + 1``. So the slowest
    consumer of any stream (the slave controller reading the master) is at most
    ``window + d + 1`` samples behind its producer; the depth adds ``d`` and a margin on top.
    """
    return window + 2 * max_delay_steps + 1 + DEPTH_MARGIN


def stream_qos(depth: int) -> QoSProfile:
    """RELIABLE, KEEP_LAST(``depth``), TRANSIENT_LOCAL: joint states, torques, diagnostics."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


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
