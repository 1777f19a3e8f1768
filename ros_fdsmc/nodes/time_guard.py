"""Keep a malformed ``/clock`` message from killing a node on sim time.

rclpy's ``TimeSource`` (rclpy 7.1, Jazzy) subscribes to ``/clock`` when ``use_sim_time`` is
true and converts every message with ``Time.from_msg``, which raises ``ValueError`` for a
negative ``sec``: the exception leaves the executor and the node dies. Any publisher on the
domain can send such a message (a foreign node, a fuzzer). :func:`install` makes the callback
ignore a clock it cannot represent; the graph's own ``/clock`` handlers (the simulators')
reject and count it. Importing this module installs the guard once per process.
"""

from __future__ import annotations

from typing import Any

from rclpy.time_source import TimeSource

_original = TimeSource.clock_callback


def _guarded_clock_callback(self: TimeSource, msg: Any) -> None:
    if msg.clock.sec < 0:  # Time() refuses negative seconds; not a time: ignore it
        return
    _original(self, msg)


def install() -> None:
    """Replace ``TimeSource.clock_callback`` by the guarded one (idempotent)."""
    TimeSource.clock_callback = _guarded_clock_callback


install()
