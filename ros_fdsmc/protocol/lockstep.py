"""The lockstep protocol of the node graph, without rclpy (``docs/graph.md``, *Lockstep*).

Every rule the nodes follow to stay in step lives here; the nodes only connect topics to these
objects:

* :func:`period_ns` — the control period in integer nanoseconds (stamps are ``k * h_ns``).
* :class:`NextIndex` — "the next expected sample index ``k``, anything else is rejected" (every
  node checks each of its input streams with one).
* :func:`relay_lookahead` / :func:`relay_target` — a delay relay's pre-published zero history
  and where it re-stamps a command.
* :class:`AdvanceGate` — when a robot simulator may advance ``k -> k + 1``: the applied
  torque of ``k`` is there and the progress acknowledgement ``/clock`` has reached
  ``t_(k + 1 - window)``.
* :class:`ClockMerger` — which stamps ``/clock`` publishes: every multiple of the stride (and
  the last sample) up to the newest sample every source acknowledged.
* :class:`AckTracker` — the recorder's acknowledgement, with its start-up handshake.
* :func:`history_depth` — the stream depth that bounds what the protocol has in flight.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Iterator, Mapping

from ros_fdsmc.errors import ParameterError

#: Head-room added to ``window + max dead time`` for the stream depth.
DEPTH_MARGIN = 8


class RejectedMessage(Exception):  # noqa: N818 - a verdict, not an error
    """An incoming message is malformed (wrong length, non-finite, off-grid, out of order)."""


class OutOfSequence(RejectedMessage):
    """A well-formed message that is not the next one its stream expects (a repeat, a gap, a
    sample from the future, an acknowledgement older than the newest)."""


class ConflictingSample(OutOfSequence):
    """A repeat of a recent index with other values than the accepted one: two publishers
    send the stream, and the one accepted may have been the forged one."""


def period_ns(h: float) -> int:
    """The control period ``h`` (s) as integer nanoseconds; ``h`` must be a whole number of ns."""
    h_ns = round(h * 1e9)
    if h_ns < 1 or abs(h_ns - h * 1e9) > 1e-6:
        raise ParameterError(f"`control_period` = {h!r} s must be a whole number of nanoseconds")
    return h_ns


class NextIndex:
    """The index a stream must deliver next; duplicates, gaps and reordering are rejected.

    Parameters
    ----------
    what : str
        What one element is, for the rejection reason (``"sample"``, ``"command of sample"``).
    start : int
        The first expected index.
    """

    __slots__ = ("_recent", "next", "what")

    def __init__(self, what: str = "sample", start: int = 0, keep: int = 0) -> None:
        self.what = what
        self.next = start
        #: the values of the last ``keep`` accepted indices (to tell a replay from a conflict)
        self._recent: deque | None = deque(maxlen=keep) if keep > 0 else None

    def take(self, k: int, values: tuple | None = None) -> None:
        """Accept ``k`` if it is the next index (then expect ``k + 1``); ``values`` (what the
        message carries) are kept for the last ``keep`` indices.

        Raises
        ------
        ConflictingSample
            ``k`` is one of the last ``keep`` accepted indices and ``values`` differ from the
            accepted ones.
        OutOfSequence
            Any other ``k`` than the expected index; the expectation is unchanged.
        """
        recent = self._recent
        if k != self.next:
            if recent is not None and values is not None and (
                    self.next - len(recent) <= k < self.next
                    and recent[k - self.next + len(recent)] != values):
                raise ConflictingSample(f"{self.what} {k} again, with other values than the "
                                        "accepted one: two publishers send this stream")
            raise OutOfSequence(f"{self.what} {k}, expected {self.next}")
        self.next = k + 1
        if recent is not None:
            recent.append(values)


def relay_lookahead(d: int, n: int) -> range:
    """Samples a relay of depth ``d`` pre-publishes as zero torque (the history ``t < 0``).

    They are the simulator's lookahead: ``0 .. d - 1``, at most up to the last sample ``n``.
    """
    return range(min(d, n + 1))


def relay_target(k: int, d: int, n: int) -> int | None:
    """Sample whose applied torque the command of sample ``k`` becomes (``k + d``), or None
    past the last sample ``n``."""
    return k + d if k + d <= n else None


class AdvanceGate:
    """When a simulator of ``n`` periods with back-pressure ``window`` may advance.

    Sample ``k`` advances to ``k + 1`` with the applied torque of sample ``k`` once that torque
    is there (:meth:`push`) and the acknowledgement (:meth:`acknowledge`) has reached
    ``k + 1 - window``. The applied torque of the last sample ``n`` ends the run (it is
    recorded, nothing advances).
    """

    def __init__(self, n: int, window: int) -> None:
        self.n, self.window = n, window
        self.k = 0
        self.ack_k = -1
        self.finished = False
        self._applied: deque[tuple[float, ...]] = deque()

    def push(self, tau: tuple[float, ...]) -> None:
        """The applied torque of the next sample (checked in order by a :class:`NextIndex`)."""
        self._applied.append(tau)

    def acknowledge(self, k: int) -> bool:
        """The graph's progress reached sample ``k`` (monotone); True if that is news."""
        if k > self.ack_k:
            self.ack_k = k
            return True
        return False

    def pop(self) -> tuple[int, tuple[float, ...]] | None:
        """``(k, tau)`` of the next step to take (``tau`` held over ``[t_k, t_(k+1))``), or
        None if it must wait. ``k == n`` is the last one: :attr:`finished` is then True."""
        if self.finished or not self._applied:
            return None
        k = self.k
        if k < self.n:
            if self.ack_k < k + 1 - self.window:
                return None  # back-pressure: a consumer is behind
            self.k = k + 1
        else:
            self.finished = True
        return k, self._applied.popleft()


def validate_stride(stride: int, window: int, name: str = "stride") -> None:
    """Refuse a clock stride outside ``1 .. window`` (the simulators would wait forever).

    Raises
    ------
    ParameterError
        Naming ``name`` and the allowed range.
    """
    if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
        raise ParameterError(f"`{name}` = {stride!r} must be a whole number >= 1")
    if stride > window:
        raise ParameterError(f"`{name}` = {stride!r} must be <= the window ({window}), or the "
                             "simulators would wait forever")


class ClockMerger:
    """The stamps (sample indices) ``/clock`` publishes, from its sources' progress.

    ``/clock`` goes to every multiple of ``stride`` (and to the last sample ``n``) up to the
    smallest progress of all sources: which stamps appear does not depend on timing, so a
    repeated run records the same ``/clock`` stream.

    Parameters
    ----------
    n : int
        Last sample index.
    stride : int
        Publish every ``stride`` samples (``1 .. window``, see :func:`validate_stride`).
    sources : iterable of str
        Robots (whose every sample arrives, checked by a :class:`NextIndex`) and
        acknowledgement topics (monotone: only the newest matters).
    """

    def __init__(self, n: int, stride: int, sources: Iterable[str]) -> None:
        self.n, self.stride = n, stride
        self.last = dict.fromkeys(sources, -1)
        self.published = -1

    @property
    def finished(self) -> bool:
        """Whether the last sample was published."""
        return self.published >= self.n

    def update(self, source: str, k: int) -> bool:
        """``source`` reached ``k``; True if that is news (a lower or equal value is ignored).

        Then :meth:`due` yields what to publish.
        """
        if k > self.last[source]:
            self.last[source] = k
            return True
        return False

    def due(self) -> Iterator[int]:
        """Stamps to publish now, in order (each counted as published when yielded)."""
        top = min(self.last.values())
        while self.published < top and not self.finished:
            p = self.published
            nxt = 0 if p < 0 else min(p - p % self.stride + self.stride, self.n)
            if nxt > top:
                return
            self.published = nxt
            yield nxt


class AckTracker:
    """The recorder's acknowledgement: the smallest newest stamp written over ``covered``.

    Start-up handshake: nothing is acknowledged before every covered topic has a message and
    ``matched()`` is true (every subscription met its publisher, the acknowledgement its
    subscriber): a late-matched TRANSIENT_LOCAL subscription then still gets every sample from
    the history. The first acknowledgement is where every stream began (``t_0``), so that
    ``/clock`` starts at its first sample; it leaves one owed (:attr:`behind`).

    Parameters
    ----------
    covered : iterable of str
        Topics the acknowledgement covers (empty: every recorded topic).
    """

    def __init__(self, covered: Iterable[str] = ()) -> None:
        self.covered = [t for t in covered if t]
        self.acked = -1
        self.matched = False
        self.behind = False

    def next_ack(self, newest: Mapping[str, int], first: Mapping[str, int],
                 matched: Callable[[], bool]) -> int | None:
        """The stamp (ns) to acknowledge now, or None (nothing new, or not yet).

        ``newest`` / ``first``: newest and first stamp written per topic (``-1`` / absent
        before the first).
        """
        covered = self.covered or list(newest)
        if not covered or any(newest.get(t, -1) < 0 for t in covered):
            return None
        if not self.matched:
            if not matched():
                return None
            self.matched = self.behind = True
            ack = min(first.get(t, newest[t]) for t in covered)
        else:
            self.behind = False
            ack = min(newest[t] for t in covered)
        if ack > self.acked:
            self.acked = ack
            return ack
        return None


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
