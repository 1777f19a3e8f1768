"""Ticks of the graph's wall-clock mode and the newest-input rule (no rclpy).

In the wall-clock mode (``ros-fdsmc run --clock wall``, docs/wallclock.md) every node of the
graph runs on its own period ``h`` of the wall clock, from a common epoch the clock node
announces: tick ``k`` of a node with phase ``p`` is due at ``epoch + (k + p) h``. Nothing waits
for anything: a simulator publishes sample ``k`` at its tick ``k`` and then applies the newest
command that has arrived; a controller computes, at its tick ``i``, on the newest samples it
has. A tick that starts after the next one was due is a **deadline miss**: it is still taken
(late, at once), so every index ``0 .. n`` of every stream exists and a robot's sample ``k``
stays the state at ``t = k h``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: Phase of each node kind (fraction of ``h`` after the epoch of its tick): the simulators
#: publish at the period's start, the controllers compute half a period later (on the
#: samples published then), the relays release a quarter period before the simulators tick.
PHASES = {"clock": 0.0, "master": 0.0, "slave": 0.0, "master_pd": 0.5, "controller": 0.5,
          "relay_master": 0.75, "relay_slave": 0.75}
#: The sample a controller uses before the first has arrived: the initial state (at rest, no
#: torque), ``(theta1, theta2, dtheta1, dtheta2, effort1, effort2)``.
ZERO_SAMPLE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
#: Columns of the schedule rows each wall-clock node publishes on ``~/schedule`` (after the
#: two every row has: ``k`` and ``late_ns``, the tick's start after its due time, ns).
#: ``*_recv_ns`` are wall times relative to the epoch (ns); ``-1``: no input yet.
SCHEDULE_COLUMNS = {
    "clock": (),
    "robot": ("j_cmd", "j_recv_ns"),
    "master_pd": ("k_master", "master_recv_ns"),
    "controller": ("k_master", "master_recv_ns", "k_slave", "slave_recv_ns"),
    # a relay's rows are per released command: k = the command's index, late_ns = the
    # release's start after its due time (arrival + the configured delay)
    "relay": ("recv_ns", "sent_ns"),
}


@dataclass
class TickClock:
    """Due ticks ``0 .. n`` of one node.

    Parameters
    ----------
    epoch_ns : int
        Wall time (ns, ``time.time_ns``) of tick 0 at phase 0.
    h_ns : int
        Period (ns).
    phase : float
        Fraction of the period after the epoch (:data:`PHASES`).
    n : int
        Last tick.
    """

    epoch_ns: int
    h_ns: int
    phase: float
    n: int
    next: int = 0
    misses: int = 0

    def __post_init__(self) -> None:
        #: The phase in ns, and the due time of tick 0 (ns).
        self.phase_ns = round(self.phase * self.h_ns)
        self._t0 = self.epoch_ns + self.phase_ns

    def due_at(self, k: int) -> int:
        """Wall time (ns) at which tick ``k`` is due."""
        return self._t0 + k * self.h_ns

    def take_one(self, now_ns: int) -> int | None:
        """The next tick if it is due by ``now_ns`` (it is taken: :attr:`next` moves), else
        ``None``; a late node catching up takes its ticks one at a time, interleaved with the
        other nodes' in due order."""
        k = self.next
        if k > self.n or self._t0 + k * self.h_ns > now_ns:
            return None
        self.next = k + 1
        return k

    def start(self, k: int, now_ns: int) -> int:
        """Tick ``k`` starts at ``now_ns``: return its lateness (ns) and count a miss (it
        started when tick ``k + 1`` was due or later)."""
        late = now_ns - self.due_at(k)
        if late >= self.h_ns:
            self.misses += 1
        return late

    @property
    def finished(self) -> bool:
        """Whether tick ``n`` was taken."""
        return self.next > self.n


class Newest:
    """The newest input (largest index) that has arrived, with its arrival time.

    :attr:`cur` is ``(index, value, recv_ns)``, ``index = -1`` until the first arrives; it is
    replaced as one tuple, so a reader on another thread always sees a consistent one. An
    older or repeated index is ignored and counted in :attr:`superseded` (reordering on the
    way is normal in the wall-clock mode).
    """

    def __init__(self) -> None:
        self.cur: tuple[int, Any, int] = (-1, None, -1)
        self.superseded = 0

    def offer(self, k: int, value: Any, recv_ns: int) -> bool:
        """Keep ``value`` of index ``k`` if it is newer than the one held; return whether."""
        if k <= self.cur[0]:
            self.superseded += 1
            return False
        self.cur = (k, value, recv_ns)
        return True
