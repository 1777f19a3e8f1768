"""The peer probe of a split part (``python -m ros_fdsmc.nodes.probe --peers ...``).

An rclpy node (hidden name ``_fdsmc_peers_<pid>``) that lists the graph's node names every
0.1 s and rewrites ``--status`` (JSON: ``found``, ``missing``) until every name of ``--peers``
is there. Without ``--progress`` it then exits 0. With it (a part without the clock node) it
follows ``/clock`` and writes the newest sample index to ``--progress`` like the clock node
does, plus the wall times and stamps (``wall_first``/``ns_first``, ``wall_last``/``ns_last``)
of the first ``/clock`` it saw and of the newest to the status, and exits 0 once
``/clock`` reaches ``--last-ns``: the clock's part ends the run.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

#: Wall seconds between two writes of the progress file (as the clock node).
PROGRESS_EVERY = 0.25


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The probe's command line."""
    ap = argparse.ArgumentParser(prog="python -m ros_fdsmc.nodes.probe",
                                 description=__doc__)
    ap.add_argument("--peers", required=True, help="comma-separated node names to wait for")
    ap.add_argument("--status", required=True, help="JSON status file")
    ap.add_argument("--progress", default="", help="progress file (follow /clock)")
    ap.add_argument("--h-ns", type=int, default=1, help="control period (ns)")
    ap.add_argument("--last-ns", type=int, default=-1, help="stamp of the last sample (ns)")
    ap.add_argument("--query-param", default="",
                    help="once the peers are found, read this parameter of each through its "
                         "parameter service into the status (`params`; None if undeclared)")
    return ap.parse_args(argv)


class PeerWatch:
    """What the probe knows: peers found or missing, the newest ``/clock`` and its wall times."""

    def __init__(self, a: argparse.Namespace) -> None:
        self.a = a
        self.wanted = [w for w in a.peers.split(",") if w]
        self.state = {"found": False, "missing": self.wanted, "wall_first": None,
                      "wall_last": None}
        self.newest_ns = -1
        self._written = 0.0

    def on_clock(self, ns: int) -> None:
        """A ``/clock`` stamp (ns): follow it and write the progress a few times a second."""
        from ros_fdsmc.protocol.status import write_status

        if ns <= self.newest_ns:
            return
        now = time.perf_counter()
        self.newest_ns = ns
        if self.state["wall_first"] is None:
            self.state["wall_first"], self.state["ns_first"] = now, ns
        self.state["wall_last"], self.state["ns_last"] = now, ns
        if now - self._written > PROGRESS_EVERY or ns >= self.a.last_ns:
            self._written = now
            write_status(self.a.progress, ns // self.a.h_ns)

    def check(self, seen: set[str]) -> bool:
        """Update and write the status from the node names ``seen``; True when done."""
        from ros_fdsmc.protocol.status import write_status

        if self.a.progress and self.newest_ns >= self.a.last_ns:  # t_n seen: peers were there
            self.state["found"], self.state["missing"] = True, []
            write_status(self.a.status, self.state)
            return True
        if not self.state["found"]:
            self.state["missing"] = [w for w in self.wanted if w not in seen]
            self.state["found"] = not self.state["missing"]
            write_status(self.a.status, self.state)
            return self.state["found"] and not self.a.progress
        return False


def main(argv: list[str] | None = None) -> int:
    """Run the probe; 0 once done (peers found, or ``/clock`` at ``--last-ns``), 130 if stopped."""
    a = parse_args(argv)
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from ros_fdsmc.nodes.messages import clock_ns
    from ros_fdsmc.nodes.topic_qos import latest_qos
    from ros_fdsmc.protocol.status import write_status
    from ros_fdsmc.protocol.topology import CLOCK

    watch = PeerWatch(a)
    from ros_fdsmc.protocol.dds_profile import dds_defaults

    dds_defaults()
    rclpy.init()
    node = rclpy.create_node(f"_fdsmc_peers_{os.getpid()}")
    if a.progress:
        node.create_subscription(Clock, CLOCK, lambda m: watch.on_clock(clock_ns(m)),
                                 latest_qos())
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    status = 130
    try:
        while rclpy.ok():
            seen = ({name for name, _ns in node.get_node_names_and_namespaces()}
                    if not watch.state["found"] else set())
            if watch.check(seen):
                if a.query_param:
                    from ros_fdsmc.nodes.peer_params import query_peers

                    watch.state["params"] = query_peers(node, executor, watch.wanted,
                                                        a.query_param)
                    write_status(a.status, watch.state)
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
    sys.exit(main())
