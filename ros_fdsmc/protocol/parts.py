"""The part watch's rule of a split run, without rclpy: topics, timings, exit statuses and
:class:`PartWatch` (what one part knows of its peers and when it must stop).

The rclpy node that carries it is :mod:`ros_fdsmc.nodes.part_watch` (its docstring describes
the messages and exits); the launcher's side is :mod:`ros_fdsmc.launch.liveliness`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: Announcements, aborts and byes of the parts.
PARTS_TOPIC = "/fdsmc/parts"
#: Heartbeats of the parts.
HEARTBEAT_TOPIC = "/fdsmc/heartbeat"
#: Wall seconds between two heartbeats of a part.
HEARTBEAT_PERIOD_S = 0.25
#: Wall seconds without a heartbeat after which a peer counts as lost. Below Fast DDS's
#: participant lease (20 s), above the short link cuts that a run rides out (1.5 s tested)
#: and any scheduling pause of a loaded machine.
HEARTBEAT_LOSS_S = 10.0
#: Node name prefix of the part watches (hidden: a leading underscore).
WATCH_PREFIX = "_fdsmc_watch_"
#: Exit status when a peer's fingerprint differs.
EXIT_MISMATCH = 2
#: Wall seconds a refusing watch waits at most for its peers to have its announcement.
LINGER_S = 2.0
#: Exit status when a peer died or was lost.
EXIT_PEER_FAILED = 1


def first_difference(ours: list[list[str]], theirs: list[list[str]]) -> tuple[str, str, str]:
    """The first option (in ``ours``' order, then ``theirs``') whose values differ:
    ``(option, our value, their value)``; ``('', '', '')`` if none does."""
    mine, other = dict(map(tuple, ours)), dict(map(tuple, theirs))
    for key in list(mine) + [k for k in other if k not in mine]:
        a, b = mine.get(key, "(unset)"), other.get(key, "(unset)")
        if a != b:
            return key, a, b
    return "", "", ""


@dataclass
class Verdict:
    """Why the watch stops its part: exit ``status``, the ``message`` line, the ``node``."""

    status: int
    message: str
    node: str = ""


@dataclass
class PartWatch:
    """What one part knows of its peers (no rclpy; ``now`` is a monotonic wall time, s)."""

    label: str
    fingerprint: list[list[str]]
    loss_s: float = HEARTBEAT_LOSS_S
    #: Nodes that other parts must run (this part waits for them).
    remote: tuple[str, ...] = ()
    #: Nodes announced by peers whose fingerprint equals ours.
    agreed: set[str] = field(default_factory=set)
    #: Most other part watches discovered at once (by node name).
    peer_watches: int = 0
    #: Per peer label: monotonic time of its last heartbeat or announcement.
    last_seen: dict[str, float] = field(default_factory=dict)
    #: Peers that announced themselves, and those that said bye.
    announced: set[str] = field(default_factory=set)
    left: set[str] = field(default_factory=set)

    def on_part(self, msg: dict[str, Any], now: float) -> Verdict | None:
        """A message of :data:`PARTS_TOPIC`; the verdict if it stops this part."""
        peer = str(msg.get("part", ""))
        if not peer or peer == self.label:
            return None
        kind = msg.get("kind")
        if kind == "announce":
            self.announced.add(peer)
            self.last_seen[peer] = now
            key, ours, theirs = first_difference(self.fingerprint, msg.get("fingerprint", []))
            if key:
                return Verdict(EXIT_MISMATCH, (
                    f"part {peer} was started with {key} = {theirs}, this part "
                    f"({self.label}) with {ours}: every part of a split run needs the same "
                    "scenario options"))
            self.agreed.update(str(n) for n in msg.get("nodes", []))
        elif kind == "abort":
            node = str(msg.get("node", "?"))
            return Verdict(EXIT_PEER_FAILED, (
                f"node {node!r} of part {peer} died ({msg.get('why', '?')}); this part "
                "stops too"), node)
        elif kind == "bye":
            self.left.add(peer)
        elif kind == "vanished":
            return Verdict(EXIT_PEER_FAILED, (
                f"part {peer} vanished ({msg.get('why', '?')}); this part stops"), peer)
        return None

    @property
    def complete(self) -> bool:
        """Whether agreeing peers announced every node of :attr:`remote`."""
        return set(self.remote) <= self.agreed

    def state(self) -> dict[str, Any]:
        """What the ``--agreed`` file says: ``complete``, ``unannounced``, ``peers``."""
        return {"complete": self.complete,
                "unannounced": max(self.peer_watches - len(self.announced), 0),
                "peers": sorted(self.announced)}

    def on_heartbeat(self, msg: dict[str, Any], now: float) -> None:
        """A heartbeat of :data:`HEARTBEAT_TOPIC`."""
        peer = str(msg.get("part", ""))
        if peer and peer != self.label:
            self.last_seen[peer] = now

    def check(self, now: float) -> Verdict | None:
        """The verdict if an announced peer that has not left is silent for ``loss_s``."""
        for peer in sorted(self.announced - self.left):
            silent = now - self.last_seen.get(peer, now)
            if silent > self.loss_s:
                return Verdict(EXIT_PEER_FAILED, (
                    f"lost part {peer}: no heartbeat for {self.loss_s:g} s (its host or the "
                    "link to it is down, or it was killed); this part stops"), peer)
        return None
