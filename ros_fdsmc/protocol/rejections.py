"""What a node rejected, per topic and reason, and which publishers the topic had then.

rclpy's events executor hands a subscription callback the message only (no publisher GID),
so a rejection cannot be pinned on one writer; what can be told is the set of publishers the
topic had when the node rejected something on it. :class:`RejectionLog` keeps, per resolved
topic, the count of each reason (``malformed``: bad CDR, shape, names, non-finite values, off
the time grid; ``out of sequence``: a well-formed sample other than the next expected one)
(``conflicting``: a repeat of an accepted index with other values) and, at the first
rejection and then at most once per :data:`SNAPSHOT_PERIOD_S`, the
topic's publishers (``/namespace/name`` of their nodes). Those that are not the graph's own
publisher of the topic (:data:`ros_fdsmc.protocol.topology.TOPICS`) are *foreign*.

:func:`summary_lines` turns the logs of a run's nodes into what ``ros-fdsmc run`` prints.
No rclpy import: the node passes a function that lists a topic's publishers.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping

from ros_fdsmc.protocol.topology import TOPICS

#: The reasons; ``conflicting``: a repeat of an accepted index with other values (two
#: publishers send the stream: the accepted sample may have been a forged one).
MALFORMED, OUT_OF_SEQUENCE, CONFLICTING = "malformed", "out of sequence", "conflicting"
#: Wall seconds between two snapshots of a topic's publishers.
SNAPSHOT_PERIOD_S = 1.0


class RejectionLog:
    """Rejections of one node.

    Parameters
    ----------
    publishers : callable
        ``publishers(topic) -> iterable of '/ns/name'``: the nodes publishing ``topic`` now
        (``Node.get_publishers_info_by_topic``).
    """

    def __init__(self, publishers: Callable[[str], Iterable[str]]) -> None:
        self._publishers = publishers
        #: ``{topic: {reason: count}}``
        self.counts: dict[str, dict[str, int]] = {}
        #: ``{topic: set of '/ns/name'}`` seen publishing the topic when something was rejected
        self.seen: dict[str, set[str]] = {}
        self._snapped: dict[str, float] = {}

    def add(self, topic: str, reason: str) -> None:
        """Count one rejection of ``reason`` on ``topic`` (resolved name)."""
        per = self.counts.setdefault(topic, {})
        per[reason] = per.get(reason, 0) + 1
        now = time.monotonic()
        if now - self._snapped.get(topic, -SNAPSHOT_PERIOD_S) >= SNAPSHOT_PERIOD_S:
            self._snapped[topic] = now
            try:
                self.seen.setdefault(topic, set()).update(self._publishers(topic))
            except Exception:  # noqa: BLE001 - the graph query is best effort (shut down)
                pass

    def as_dict(self) -> dict[str, dict]:
        """``{topic: {"counts": {reason: n}, "publishers": [...], "foreign": [...]}}`` (JSON)."""
        return {t: {"counts": dict(c), "publishers": sorted(self.seen.get(t, ())),
                    "foreign": foreign(t, self.seen.get(t, ()))}
                for t, c in self.counts.items()}


def foreign(topic: str, publishers: Iterable[str]) -> list[str]:
    """The publishers of ``topic`` other than the graph's own (all if it is not a graph
    topic)."""
    own = TOPICS.get(topic, (None, None, None))[2]
    return sorted(p for p in publishers if own is None or p.rsplit("/", 1)[-1] != own)


def summary_lines(logs: Mapping[str, Mapping[str, Mapping]]) -> list[str]:
    """One line per node and topic with rejections, from the nodes' :meth:`as_dict`.

    ``  relay_slave: 2500 on /slave/tau_cmd (2000 malformed, 500 out of sequence); foreign
    publishers: /flood``
    """
    lines = []
    for node, topics in sorted(logs.items()):
        for topic, entry in sorted(topics.items()):
            counts = entry.get("counts", {})
            total = sum(counts.values())
            if not total:
                continue
            why = ", ".join(f"{n} {r}" for r, n in sorted(counts.items()))
            alien = entry.get("foreign", [])
            who = (f"foreign publishers: {', '.join(alien)}" if alien else
                   "from " + (", ".join(entry.get("publishers", [])) or "an unknown publisher")
                   + " (no foreign publisher seen)")
            lines.append(f"  {node}: {total} on {topic} ({why}); {who}")
    return lines


def untrusted(logs: Mapping[str, Mapping[str, Mapping]]) -> str | None:
    """The one-line reason a run's result cannot be trusted, or None: a node received two
    different samples of one index on a stream (it computed with the first; whichever was
    forged, it cannot tell)."""
    for node, topics in sorted(logs.items()):
        for topic, entry in sorted(topics.items()):
            n = entry.get("counts", {}).get(CONFLICTING, 0)
            if n:
                who = ", ".join(entry.get("publishers", [])) or "unknown publishers"
                return (f"node {node!r} received {n} sample(s) on {topic} that repeat an index "
                        f"it had accepted with other values (publishers: {who}): a forged "
                        "sample may have been computed with; the result is not trusted")
    return None
