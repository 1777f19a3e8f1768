"""Run an atlas's chunks: local processes, a Dask LocalCluster, or an existing Dask cluster.

The unit of work is one chunk (``spec.chunk`` consecutive rows of one controller), computed by
:func:`run_chunk` — a pure function of the spec's JSON and the chunk's index, so any engine,
any worker, and any re-run after a worker died give the same rows. Each finished chunk is
written at once to ``DIR/chunks/`` (atomically), which is what ``--resume`` builds on: only the
missing chunks are computed, and the table is assembled from the chunk files in row order.

Engines:

``local``        a ``ProcessPoolExecutor`` (spawn) over the cores; a broken pool (a worker
                 killed) is rebuilt and its unfinished chunks submitted again.
``local-dask``   a ``dask.distributed.LocalCluster`` on 127.0.0.1, one single-threaded worker
                 process per core, dashboard off.
``tcp://H:P``    an existing scheduler (``dask scheduler`` + ``dask worker``); the workers need
                 ros_fdsmc importable. Dask re-runs the tasks of a worker that dies.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from ros_fdsmc.atlas.spec import AtlasSpec, row_member
from ros_fdsmc.atlas.table import chunk_path, missing_chunks, write_chunk
from ros_fdsmc.errors import FdsmcError, ParameterError
from ros_fdsmc.lifeline import PARENT_ENV, parent_env

#: Seconds to wait for a scheduler before giving up (the error comes within 15 s).
CONNECT_TIMEOUT = 8.0
#: Environment that keeps numerical libraries to one thread per worker process.
SINGLE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class SchedulerError(FdsmcError):
    """The Dask scheduler cannot be reached."""


def run_chunk(spec_json: str, index: int) -> list[dict]:
    """Compute chunk ``index`` of the spec; return its rows (dicts with the table's columns)."""
    from ros_fdsmc.atlas.classes import classify, window_columns
    from ros_fdsmc.sim.batch_loop import simulate_batch

    spec = AtlasSpec.from_json(spec_json)
    lo, hi = spec.chunks[index]
    rows = [spec.row(r) for r in range(lo, hi)]
    out = simulate_batch(spec.base, [row_member(spec, r) for r in rows])
    result = []
    names = window_columns(spec.duration)
    for b, row in enumerate(rows):
        rm = out.rmse[b]  # (window, link) in RMSE_WINDOWS order
        vals = dict(zip(names, map(float, (rm[1, 0], rm[1, 1], rm[0, 0], rm[0, 1])),
                        strict=True))
        late = vals[names[1]] if spec.duration >= 6.0 else vals[names[3]]
        result.append({**row, **vals, "tv_per_s": float(out.tv_per_s[b]),
                       "max_error": float(out.max_error[b]),
                       "class": classify(late, float(out.max_error[b]), bool(out.diverged[b])),
                       "diverged": bool(out.diverged[b]),
                       "diverged_at_s": float(out.diverged_at_s[b])})
        if "afdsmc" in spec.controllers:
            result[-1].update(_estimate_errors(out, b, spec, row))
    return result


def _estimate_errors(out, b: int, spec: AtlasSpec, row: dict) -> dict:
    """The :data:`~ros_fdsmc.atlas.spec.ESTIMATE_COLUMNS` of batch member ``b``."""
    from ros_fdsmc.atlas.spec import ESTIMATE_COLUMNS, row_scenario

    if out.estimate is None or out.diverged[b]:
        return dict.fromkeys(ESTIMATE_COLUMNS, float("nan"))
    sc, _ = row_scenario(spec, row)
    true = np.array(sc.slave.params.coeffs)
    hat = float(out.dead_time_hat[b])
    return {"param_error": float(np.max(np.abs(out.estimate[b] / true - 1.0))),
            "dead_time_hat": hat, "dead_time_error": hat - sc.slave.dead_time}


class Progress:
    """``runs done / total, runs/s, ETA`` on stderr, at most once per ``every`` seconds."""

    def __init__(self, total: int, done: int = 0, enabled: bool = True,
                 every: float = 1.0) -> None:
        self.total, self.start_done, self.done = total, done, done
        self.enabled, self.every = enabled, every
        self.t0 = self.last = time.perf_counter()

    @property
    def rate(self) -> float:
        """Runs per second since the start (runs computed in this session)."""
        return (self.done - self.start_done) / max(time.perf_counter() - self.t0, 1e-9)

    def add(self, n: int, force: bool = False) -> None:
        """Count ``n`` more finished runs."""
        self.done += n
        now = time.perf_counter()
        if not self.enabled or (now - self.last < self.every and not force):
            return
        self.last = now
        rate = self.rate
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        eta = f"{left // 60:.0f}m{left % 60:02.0f}s" if np.isfinite(left) else "?"
        print(f"atlas: {self.done}/{self.total} runs ({100 * self.done / self.total:.0f} %), "
              f"{rate:.1f} runs/s, ETA {eta}", file=sys.stderr, flush=True)


def run_atlas(spec: AtlasSpec, out: Path, *, scheduler: str = "local",
              workers: int | None = None, progress: bool = True) -> Progress:
    """Compute every chunk missing from ``out/chunks`` with the chosen engine."""
    todo = missing_chunks(spec, out)
    sizes = {i: spec.chunks[i][1] - spec.chunks[i][0] for i in todo}
    prog = Progress(spec.n_rows, spec.n_rows - sum(sizes.values()), enabled=progress)
    if not todo:
        return prog
    text = spec.to_json()

    def done(i: int, rows: list[dict]) -> None:
        write_chunk(chunk_path(out, i), rows)
        prog.add(sizes[i])

    nw = workers or os.cpu_count() or 1
    if scheduler == "local":
        _local(text, todo, nw, done)
    elif scheduler == "local-dask" or scheduler.startswith("tcp://"):
        _dask(text, todo, scheduler, nw, done)
    else:
        raise ParameterError(f"--scheduler {scheduler!r} must be local, local-dask or "
                             "tcp://HOST:PORT")
    prog.add(0, force=True)
    return prog


def _local(text: str, todo: list[int], nw: int, done: Callable[[int, list], None]) -> None:

    os.environ.update(SINGLE_THREAD)  # inherited by the spawned workers
    before = os.environ.get(PARENT_ENV)
    os.environ.update(parent_env())  # and they die with this process (lifeline.py)
    try:
        _pool_run(text, todo, nw, done)
    finally:
        if before is None:
            os.environ.pop(PARENT_ENV, None)
        else:
            os.environ[PARENT_ENV] = before


def _pool_run(text: str, todo: list[int], nw: int, done: Callable[[int, list], None]) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    left = list(todo)
    for _attempt in range(3):
        pool = ProcessPoolExecutor(min(nw, len(left)), mp_context=mp.get_context("spawn"))
        try:
            futs = {pool.submit(run_chunk, text, i): i for i in left}
            for f in as_completed(futs):
                done(futs[f], f.result())
                left.remove(futs[f])
            return
        except BrokenProcessPool:
            continue  # a worker died: rebuild the pool, re-run what is missing
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    raise FdsmcError(f"atlas: worker processes kept dying; {len(left)} chunk(s) not computed "
                     "(rerun with --resume)")


def connect(address: str, nw: int):
    """A ``distributed.Client`` on ``address`` (or a new LocalCluster), within the timeout."""
    import dask
    from distributed import Client, LocalCluster

    dask.config.set({"distributed.worker.daemon": False, "logging.distributed": "error"})
    if address == "local-dask":
        cluster = LocalCluster(n_workers=nw, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, silence_logs=50)
        return Client(cluster), cluster
    return _bounded_client(Client, address), None


def _bounded_client(client_cls: type, address: str):
    """``client_cls(address)`` within :data:`CONNECT_TIMEOUT` (+2 s), whatever answers there.

    The attempt runs in a daemon thread with distributed's logging muted: a port that is not a
    Dask scheduler's (a silent server, another protocol whose first bytes decode as a huge
    frame length, ...) ends in one :class:`SchedulerError`, never a hang or a traceback.
    """
    import logging
    import threading

    box: dict = {}

    def attempt() -> None:
        try:
            box["client"] = client_cls(address, timeout=CONNECT_TIMEOUT)
        except BaseException as exc:  # noqa: BLE001 - anything that port answered
            box["error"] = exc

    loggers = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    thread = threading.Thread(target=attempt, name="dask-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT + 2.0)
    if not thread.is_alive():  # a thread still trying keeps them muted until exit
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)
    if "client" in box:
        return box["client"]
    exc = box.get("error")
    if exc is None:
        raise SchedulerError(f"--scheduler {address}: no Dask scheduler answered within "
                             f"{CONNECT_TIMEOUT + 2:g} s (is HOST:PORT a Dask scheduler's "
                             "address?)")
    if isinstance(exc, OSError | TimeoutError):
        raise SchedulerError(f"--scheduler {address}: unreachable within "
                             f"{CONNECT_TIMEOUT:g} s ({type(exc).__name__})") from None
    raise SchedulerError(f"--scheduler {address}: not a Dask scheduler (its answer failed the "
                         f"Dask handshake: {type(exc).__name__})") from None


def _dask(text: str, todo: Iterable[int], address: str, nw: int,
          done: Callable[[int, list], None]) -> None:
    from distributed import as_completed

    client, cluster = connect(address, nw)
    futs = []
    try:
        key = "atlas-" + hashlib.sha1(text.encode()).hexdigest()[:12]
        futs = {client.submit(run_chunk, text, i, key=f"{key}-{i}", retries=3): i for i in todo}
        for f in as_completed(list(futs)):
            done(futs[f], f.result())
    finally:
        for f in futs:
            f.cancel()
        client.close()
        if cluster is not None:
            cluster.close()
