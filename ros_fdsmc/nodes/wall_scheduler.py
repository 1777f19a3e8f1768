"""The process's tick thread of the wall-clock mode: sleeps to the next due tick, runs it.

One thread per process for every :class:`~ros_fdsmc.nodes.wall_ticker.WallTicker` in it (a
container holds several nodes). When the first ticker starts, every thread of the process
(the executor's, the middleware's, this one) asks for real-time scheduling (``SCHED_FIFO``,
priority :data:`RT_PRIORITY`), as a real-time ROS 2 deployment would (measured on this
2-core machine under load, 3 s runs: deadline misses 99 % at normal priority, 3.5 % with it;
a shorter interpreter switch interval made it worse, so it is left alone). Where the OS refuses
(not root, no ``CAP_SYS_NICE``) or :data:`NO_REALTIME_ENV` is ``1``, the threads run at normal
priority and the process says so once. A tick that starts when the next was already due is
counted as a deadline miss by its ticker.
"""

from __future__ import annotations

import gc
import os
import sys
import threading
import time
from typing import Any

#: ``SCHED_FIFO`` priority of the tick thread (1 .. 99; the kernel's RT throttling still
#: leaves 5 % of each second to the other tasks).
RT_PRIORITY = 20
#: Set to ``1`` to keep every thread at normal priority.
NO_REALTIME_ENV = "ROS_FDSMC_NO_REALTIME"
#: Longest single sleep (s): the thread notices new tickers and the end within this.
MAX_SLEEP_S = 0.05


class WallScheduler:
    """Runs every registered ticker's due ticks, earliest first."""

    def __init__(self) -> None:
        self._tickers: list[Any] = []
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        #: Whether the tick thread got real-time scheduling (``None``: not started yet).
        self.realtime: bool | None = None

    def add(self, ticker: Any) -> None:
        """Register ``ticker`` (its clock is set); starts the thread on the first one."""
        with self._lock:
            self._tickers.append(ticker)
            if self._thread is None:
                self.realtime = try_realtime(RT_PRIORITY)
                # everything built so far (modules, nodes, message types) is long-lived: out of
                # the collector's sight, so that a full collection mid-run is short
                gc.freeze()
                self._thread = threading.Thread(target=self._loop, name="wall-ticks",
                                                daemon=True)
                self._thread.start()

    def _loop(self) -> None:
        t0, cpu0 = time.perf_counter(), time.thread_time()
        while True:
            with self._lock:
                live = [t for t in self._tickers if not t.clock.finished]
                if not live:
                    self._thread = None
                    break
            first = min(live, key=lambda t: t.clock.due_at(t.clock.next))
            wait = (first.clock.due_at(first.clock.next) - time.time_ns()) / 1e9
            if wait > 0:
                time.sleep(min(wait, MAX_SLEEP_S))
                if wait > MAX_SLEEP_S:
                    continue
            if first.clock.due_at(first.clock.next) <= time.time_ns():
                _run_guarded(first)  # one tick, then the earliest due again: interleaved
        print(f"wall clock: tick thread {time.thread_time() - cpu0:.2f} s CPU in "
              f"{time.perf_counter() - t0:.2f} s", file=sys.stderr, flush=True)


def _run_guarded(ticker: Any) -> None:
    """Run ``ticker``'s next tick; an exception stops that node's ticks and is handed to its
    executor's thread (``node.wall_error``, raised by the spin loop, which names the node)."""
    try:
        ticker.run_one()
    except Exception as exc:  # noqa: BLE001 - any failure of a node's tick stops that node
        import traceback

        print(f"wall clock: node {ticker.node.get_name()!r} failed in tick "
              f"{ticker.current}:\n{traceback.format_exc()}", file=sys.stderr,
              flush=True)
        ticker.clock.next = ticker.clock.n + 1
        ticker.node.wall_error = exc


def try_realtime(priority: int) -> bool:
    """``SCHED_FIFO`` at ``priority`` for every thread of the process now (threads started
    later inherit it from their creator), unless :data:`NO_REALTIME_ENV` is ``1``; whether it
    is on."""
    if os.environ.get(NO_REALTIME_ENV, "") == "1":
        return False
    try:
        for tid in os.listdir("/proc/self/task"):
            os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
        return True
    except (PermissionError, OSError, AttributeError, ValueError):
        print("wall clock: no real-time scheduling for the tick thread (needs root or "
              "CAP_SYS_NICE); ticks run at normal priority", file=sys.stderr, flush=True)
        return False


_SCHEDULER = WallScheduler()


def scheduler() -> WallScheduler:
    """The process's scheduler."""
    return _SCHEDULER
