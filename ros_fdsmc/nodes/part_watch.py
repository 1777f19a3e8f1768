"""The part watch of a split run: announcements, configuration check, heartbeats, aborts.

``python -m ros_fdsmc.nodes.part_watch --config FILE --abort FILE --error FILE`` runs one rclpy
node (hidden name ``_fdsmc_watch_<pid>``) per part of a split run (``docs/multihost.md``,
*Liveliness*). Its messages are ``std_msgs/String`` holding JSON:

:data:`PARTS_TOPIC` (RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 32)
    ``{"kind": "announce", "part": LABEL, "nodes": [...], "fingerprint": [[option, value],
    ...]}`` once at start (a part that starts later still gets it from the history);
    ``{"kind": "abort", "part", "node", "why"}`` when a node of the part died;
    ``{"kind": "bye", "part"}`` when the part's launcher stops it (the run is over for that
    part); ``{"kind": "vanished", "part", "why"}`` instead when the launcher itself died
    (SIGKILL: the watch, stopped by the kernel's parent-death signal or finding itself
    reparented, tells the peers at once rather than leaving them to the heartbeat loss).
:data:`HEARTBEAT_TOPIC` (BEST_EFFORT, VOLATILE, depth 1)
    ``{"part": LABEL}`` every :data:`HEARTBEAT_PERIOD_S` s.

The watch exits

* :data:`EXIT_MISMATCH` (2) as soon as a peer's fingerprint differs from its own, naming the
  first option that differs;
* 1 when a peer reports a dead node (naming it), or when an announced peer that has not said
  bye sends no heartbeat for :data:`HEARTBEAT_LOSS_S` s (its host is gone or the link is down
  for that long);
* 0 after it has told the peers (``abort``) that a node of its own part died: the launcher
  writes ``--abort`` (JSON ``node``, ``why``) and waits for that exit;
* 130 when stopped (SIGINT/SIGTERM), after a ``bye`` (but 0, after the ``abort``, if the
  launcher asked for one before the stop: a peer told ``bye`` would wait on).

Before a non-zero exit it writes ``--error`` (JSON ``message``, ``node``), which the launcher
reports (:func:`ros_fdsmc.launch.liveliness.watch_error`). Once peers whose fingerprints equal
its own announced every node this part waits for (the config's ``remote``), its ``--agreed``
file says ``complete``; it also counts the other part watches it discovers by node name
(``unannounced``: discovered minus announced). A part ends with success only once complete, or,
when no discovered watch is still unannounced, after a short grace (the remote nodes are then
the user's own, not a part's): a part that finishes before a differing peer's announcement
arrives still refuses.
:class:`~ros_fdsmc.protocol.parts.PartWatch` is the rule, without rclpy.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

from ros_fdsmc.protocol.parts import (
    EXIT_MISMATCH,
    HEARTBEAT_LOSS_S,
    HEARTBEAT_PERIOD_S,
    HEARTBEAT_TOPIC,
    LINGER_S,
    PARTS_TOPIC,
    WATCH_PREFIX,
    PartWatch,
    Verdict,
)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The watch's command line."""
    ap = argparse.ArgumentParser(prog="python -m ros_fdsmc.nodes.part_watch",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True, help="JSON: label and fingerprint")
    ap.add_argument("--abort", required=True, help="file the launcher writes when a node died")
    ap.add_argument("--error", required=True, help="JSON file written before a failing exit")
    ap.add_argument("--agreed", help="JSON file written once the peers' fingerprints agree")
    ap.add_argument("--loss", type=float, default=HEARTBEAT_LOSS_S,
                    help="seconds without a heartbeat before a peer is lost")
    ap.add_argument("--launcher-pid", type=int, default=None,
                    help="pid of the launcher (default: the parent); its death is this "
                         "part vanishing")
    return ap.parse_args(argv)


def _read_json(path: str) -> Any:
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


class _Wire:
    """The watch's rclpy node, publishers and subscriptions."""

    def __init__(self, watch: PartWatch, inbox: list) -> None:
        import rclpy
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        from ros_fdsmc.nodes.spin import make_executor

        self.String = String
        self.node = rclpy.create_node(f"{WATCH_PREFIX}{os.getpid()}")
        parts = QoSProfile(depth=32, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
        beat = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
        self.parts = self.node.create_publisher(String, PARTS_TOPIC, parts)
        self.beat = self.node.create_publisher(String, HEARTBEAT_TOPIC, beat)
        self.node.create_subscription(String, PARTS_TOPIC,
                                      lambda m: inbox.append(("part", m.data)), parts)
        self.node.create_subscription(String, HEARTBEAT_TOPIC,
                                      lambda m: inbox.append(("beat", m.data)), beat)
        self.executor = make_executor("single")
        self.executor.add_node(self.node)
        self.beat_msg = String(data=json.dumps({"part": watch.label}))

    def send(self, **msg: Any) -> None:
        self.parts.publish(self.String(data=json.dumps(msg)))

    def flush(self, timeout_s: float, readers: int = 0) -> None:
        """Wait until at least ``readers`` subscriptions (this one included) have matched the
        parts topic and acknowledged its messages (at most ``timeout_s`` in all).

        A peer's reader can match this writer a little after this reader matched the peer's
        writer; a watch that exits at once would take its announcement with it."""
        from rclpy.duration import Duration

        end = time.monotonic() + timeout_s
        while self.parts.get_subscription_count() < readers and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        left = max(end - time.monotonic(), 0.1)
        self.parts.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def orphaned(a: argparse.Namespace) -> bool:
    """Whether the launcher that started this watch is gone (the watch was reparented)."""
    return a.launcher is not None and os.getppid() != a.launcher


def _tell_abort(a: argparse.Namespace, watch: PartWatch, wire: _Wire) -> Verdict | None:
    """If the launcher asked (``--abort`` written), send the ``abort`` message to the peers
    and return ``Verdict(0, ...)``."""
    abort = _read_json(a.abort)
    if not isinstance(abort, dict):
        return None
    wire.send(kind="abort", part=watch.label, node=abort.get("node", "?"),
              why=abort.get("why", "?"))
    return Verdict(0, "told the peers", str(abort.get("node", "")))


def _loop(a: argparse.Namespace, watch: PartWatch, wire: _Wire, inbox: list, stop: Any
          ) -> Verdict | None:
    """Spin until a verdict, an abort request (returns ``Verdict(0, ...)``) or ``stop``
    (returns None, or ``Verdict(0, ...)`` if the abort request came before the stop was seen)."""
    from ros_fdsmc.protocol.status import write_status

    next_beat, told = 0.0, None
    own = wire.node.get_name()
    while not stop and not orphaned(a):
        wire.executor.spin_once(timeout_sec=0.05)
        now = time.monotonic()
        while inbox:
            kind, data = inbox.pop(0)
            try:
                msg = json.loads(data)
            except ValueError:
                continue
            verdict = (watch.on_part(msg, now) if kind == "part"
                       else watch.on_heartbeat(msg, now))
            if verdict is not None:
                return verdict
        if now >= next_beat and a.agreed:
            peers = sum(n.startswith(WATCH_PREFIX) and n != own
                        for n in wire.node.get_node_names())
            watch.peer_watches = max(watch.peer_watches, peers)
        state = watch.state()
        if a.agreed and state != told:
            write_status(a.agreed, state)
            told = state
        if now >= next_beat:
            wire.beat.publish(wire.beat_msg)
            next_beat = now + HEARTBEAT_PERIOD_S
        told_peers = _tell_abort(a, watch, wire)
        if told_peers is not None:
            return told_peers
        verdict = watch.check(now)
        if verdict is not None:
            return verdict
    # stopped by the launcher: it may have asked for an abort just before (a loaded machine,
    # the watch slower than the launcher's wait); a bye instead would leave the peers waiting
    # for heartbeats of a part that is gone (seen in CI)
    return _tell_abort(a, watch, wire)


def main(argv: list[str] | None = None) -> int:
    """Run the watch; the exit status as documented in the module docstring."""
    a = parse_args(argv)
    a.launcher = os.getppid() if a.launcher_pid is None else a.launcher_pid
    config = _read_json(a.config) or {}
    watch = PartWatch(str(config.get("label", os.getpid())), config.get("fingerprint", []),
                      loss_s=a.loss, remote=tuple(config.get("remote", ())))
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ros_fdsmc.nodes.spin import EXIT_INTERRUPTED, StopFlag
    from ros_fdsmc.protocol.dds_profile import dds_defaults
    from ros_fdsmc.protocol.status import write_status

    dds_defaults()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag().install()
    inbox: list = []
    wire = _Wire(watch, inbox)
    status = EXIT_INTERRUPTED
    try:
        wire.send(kind="announce", part=watch.label, nodes=list(config.get("nodes", [])),
                  fingerprint=watch.fingerprint)
        verdict = _loop(a, watch, wire, inbox, stop)
        if verdict is None and orphaned(a):  # the launcher died: the part is gone
            wire.send(kind="vanished", part=watch.label,
                      why="its launcher died, e.g. killed with SIGKILL")
            wire.flush(1.0, readers=1 + len(watch.announced))
        elif verdict is None:  # stopped by the launcher: this part is done
            wire.send(kind="bye", part=watch.label)
            wire.flush(0.5)
        elif verdict.status == 0:
            # every peer part's reader must have the abort: wait for those known (announced,
            # discovered by name, or at least one when this part waits for remote nodes)
            wire.flush(1.0, readers=1 + max(len(watch.announced), watch.peer_watches,
                                            int(bool(watch.remote))))
            status = 0
        else:
            write_status(a.error, {"message": verdict.message, "node": verdict.node})
            print(f"watch: {verdict.message}", file=sys.stderr, flush=True)
            status = verdict.status
            if status == EXIT_MISMATCH:  # let the peer see our announcement too
                wire.flush(LINGER_S, readers=1 + len(watch.announced))
    finally:
        wire.close()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":  # pragma: no cover - the watch process
    sys.exit(main())
