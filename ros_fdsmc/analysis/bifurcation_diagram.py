"""Bifurcation diagram of the delayed robot: local maxima of one coordinate against L (Fig. 2).

Each value of the dead time ``L`` is one robot of the digital loop (sampled, held PD, zero
history) or, with ``loop='continuous'``, of the paper's DDE, simulated by the compiled maps of
:mod:`ros_fdsmc.analysis.tangent_kernels` robot by robot (``simulate_pd_compiled``,
``simulate_continuous_compiled``: bit for bit :func:`ros_fdsmc.sim.batch.simulate_pd_batch` and
:func:`ros_fdsmc.sim.continuous.simulate_continuous_batch`); robots are simulated in chunks of
up to :data:`MAX_CHUNK` dead times, the chunks spread over processes. After the transient the
local maxima of the chosen coordinate (θ2 by default) are located on the recorded samples and
refined by the parabola through each maximum and its two neighbours. A period-1 orbit gives one
value per L; a chaotic one a spread of values (so does a long chaotic transient: the Lyapunov
exponent, :mod:`ros_fdsmc.analysis.delay_lyapunov`, tells them apart).

*Grid of L.* A dead time is a whole number of control periods ``h`` (docs/semantics.md). With the
default ``h`` = 1 ms the sweep steps by 1 ms; a finer ``control_period`` (e.g. 0.1 ms) gives a
finer L grid, but (1) it costs ``1 / h`` steps per simulated second (≈ 0.4 µs per robot-step);
(2) for the digital loop it changes the model slightly: the zero-order hold adds ≈ h/2 of lag
on top of L, so the whole diagram shifts by ≈ (1 ms − h)/2 between grids.

*Divergence.* For L ≳ 24 ms (h = 1 ms) the bursts reach |θ̇| ~ 10³ rad/s and RK4 at one step per
millisecond goes unstable (non-finite states). Such robots are flagged in
:attr:`BifurcationResult.diverged` and contribute no maxima.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

import numpy as np

from ros_fdsmc.core.robot import NOMINAL, RobotParams
from ros_fdsmc.core.validate import choice, non_negative, positive, positive_int, whole_periods
from ros_fdsmc.errors import DataError, ParameterError

#: Largest number of robots (dead times) simulated in one batch.
MAX_CHUNK = 256
#: Coordinates a diagram can use, and their column in (theta, dtheta).
COORDS = {"theta1": (0, 0), "theta2": (0, 1), "dtheta1": (1, 0), "dtheta2": (1, 1)}
#: Unit of each coordinate, for plots.
UNITS = {"theta1": "rad", "theta2": "rad", "dtheta1": "rad/s", "dtheta2": "rad/s"}

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class BifurcationResult:
    """Local maxima of one coordinate after the transient, for each dead time.

    Attributes
    ----------
    L : ndarray, shape (n,)
        Dead times (s), as simulated (whole control periods).
    index : ndarray of int, shape (p,)
        For each maximum, the index into :attr:`L` of its robot.
    maxima : ndarray, shape (p,)
        Parabola-refined maximum values (unit of the coordinate: rad or rad/s).
    times : ndarray, shape (p,)
        Refined times of the maxima (s).
    diverged : ndarray of bool, shape (n,)
        Robots whose state became non-finite (no maxima kept for them).
    coord : str
        ``'theta2'`` etc.
    duration, transient, control_period, sample_interval : float
        Settings (s).
    loop : str
        ``'digital'`` or ``'continuous'`` (docs/semantics.md).
    """

    L: np.ndarray
    index: np.ndarray
    maxima: np.ndarray
    times: np.ndarray
    diverged: np.ndarray
    coord: str
    duration: float
    transient: float
    control_period: float
    sample_interval: float
    loop: str = "digital"

    def __post_init__(self) -> None:
        p = self.index.shape
        if self.maxima.shape != p or self.times.shape != p or self.diverged.shape != self.L.shape:
            raise DataError(
                f"BifurcationResult arrays disagree: L {self.L.shape}, index {p}, maxima "
                f"{self.maxima.shape}, times {self.times.shape}, diverged {self.diverged.shape}"
            )

    @property
    def L_of_maxima(self) -> np.ndarray:
        """Dead time (s) of each maximum, shape (p,): with :attr:`maxima`, the scatter points."""
        return self.L[self.index]

    def maxima_at(self, i: int) -> np.ndarray:
        """Maxima (in time order) of robot ``i`` (index into :attr:`L`)."""
        return self.maxima[self.index == i]

    def n_distinct(self, i: int, tol: float = 1e-4) -> int:
        """Number of clusters of robot ``i``'s maxima, values closer than ``tol`` merged.

        1 for a period-1 orbit, k for period k, many for chaos.
        """
        v = np.sort(self.maxima_at(i))
        return 0 if v.size == 0 else 1 + int(np.count_nonzero(np.diff(v) > tol))

    def plot(self, ax: Any = None, **scatter_kw: Any) -> Any:
        """Scatter the maxima against L (ms); matplotlib is imported here only."""
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots()
        kw = {"s": 1.0, "c": "k", "marker": ".", "linewidths": 0}
        kw.update(scatter_kw)
        ax.scatter(1e3 * self.L_of_maxima, self.maxima, **kw)
        if np.any(self.diverged):
            y0 = ax.get_ylim()[0]
            ax.plot(1e3 * self.L[self.diverged], np.full(int(self.diverged.sum()), y0), "rx",
                    ms=3, label="diverged (non-finite)")
            ax.legend(loc="upper left")
        ax.set_xlabel("dead time L (ms)")
        ax.set_ylabel(f"local maxima of {_label(self.coord)} ({UNITS[self.coord]})")
        return ax

    def to_dict(self) -> dict[str, Any]:
        """Plain arrays and settings (for ``np.savez`` or JSON)."""
        return {
            "L": self.L, "index": self.index, "maxima": self.maxima, "times": self.times,
            "diverged": self.diverged, "coord": self.coord, "duration": self.duration,
            "transient": self.transient, "control_period": self.control_period,
            "sample_interval": self.sample_interval, "loop": self.loop,
        }


def diagram_figure(res: BifurcationResult, path: Any, *, title: str | None = None) -> Any:
    """Write the diagram as a PNG legible at print size; return its Path.

    Maxima are drawn as visible dots (2 px, black, slightly transparent so dense bands show
    their density), L in ms, the coordinate with its unit, diverged robots as red crosses on the
    bottom edge, and a title naming the loop, its step and the run length (the paper's Fig. 2).
    """
    from pathlib import Path

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    p = Path(path)
    if p.suffix.lower() != ".png":
        raise ParameterError(f"`path` = {str(path)!r} must end in .png")
    if title is None:
        what = "h" if res.loop == "digital" else "RK4 step"
        title = (f"Bifurcation diagram (paper Fig. 2), {res.loop} loop ({what} "
                 f"{1e3 * res.control_period:g} ms)\n{res.L.size} dead times, maxima after "
                 f"{res.transient:g} s of {res.duration:g} s")
    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    self_kw = {"s": 2.0, "c": "k", "marker": "o", "alpha": 0.5, "rasterized": True}
    res.plot(ax, **self_kw)
    ax.set_title(title, fontsize=9.5)
    ax.grid(True, alpha=0.3)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, format="png", dpi=110)
    return p


def _label(coord: str) -> str:
    return {"theta1": "θ1", "theta2": "θ2", "dtheta1": "θ̇1", "dtheta2": "θ̇2"}[coord]


def local_maxima(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parabola-refined interior local maxima of each column of a uniformly sampled series.

    Parameters
    ----------
    t : ndarray, shape (m,)
        Uniform sample times (s).
    y : ndarray, shape (m, B)
        Samples; NaN never counts as a maximum.

    Returns
    -------
    column, time, value : ndarray, shape (p,)
        Column index, refined time and value of each maximum, ordered by column then time.

    Notes
    -----
    A sample is a maximum when it exceeds its left neighbour and is not below its right one
    (a two-sample plateau counts once). The parabola through (−h, a), (0, b), (h, c) peaks at
    offset ``h (a − c) / (2 (a − 2b + c))`` with value ``b − (a − c)² / (8 (a − 2b + c))``: the
    value error is O(h⁴ y'''') for a smooth peak instead of O(h² y'') for the raw sample.
    """
    if y.ndim != 2 or y.shape[0] != t.shape[0]:
        raise DataError(f"`y` has shape {y.shape}; expected ({t.shape[0]}, B)")
    if t.size < 3:
        return np.empty(0, np.intp), np.empty(0), np.empty(0)
    a, b, c = y[:-2], y[1:-1], y[2:]
    with np.errstate(invalid="ignore"):
        mask = (b > a) & (b >= c)
    # column-major order: all maxima of robot 0 first, each robot in time order
    col, row = np.nonzero(mask.T)
    a, b, c = a[row, col], b[row, col], c[row, col]
    den = a - 2.0 * b + c
    with np.errstate(invalid="ignore", divide="ignore"):
        off = np.where(den < 0.0, 0.5 * (a - c) / den, 0.0)
    off = np.clip(off, -0.5, 0.5)
    value = b - 0.25 * (a - c) * off
    h = float(t[1] - t[0])
    return col, t[row + 1] + off * h, value


def _chunk_maxima(L: np.ndarray, args: tuple, progress: Progress | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Simulate one chunk of robots; return (column, time, value, diverged)."""
    duration, transient, coord, h, every, params, loop = args
    with np.errstate(all="ignore"):  # diverging robots overflow; they are flagged below
        if loop == "continuous":
            from ros_fdsmc.analysis.tangent_kernels import simulate_continuous_compiled

            res = simulate_continuous_compiled(L, duration, params=params, dt=h,
                                               record_every=every, record_from=transient,
                                               progress=progress)
        else:
            from ros_fdsmc.analysis.tangent_kernels import simulate_pd_compiled

            res = simulate_pd_compiled(L, duration, params=params, control_period=h,
                                       record_every=every, record_from=transient,
                                       progress=progress)
    which, j = COORDS[coord]
    y = (res.theta if which == 0 else res.dtheta)[:, :, j]
    diverged = ~(np.all(np.isfinite(res.theta), axis=(0, 2))
                 & np.all(np.isfinite(res.dtheta), axis=(0, 2)))
    col, tm, val = local_maxima(res.t, y)
    keep = ~diverged[col]
    return col[keep], tm[keep], val[keep], diverged


#: Per-process table of progress (control periods done) per chunk, shared with the parent.
_SHARED: Any = None


def _init_worker(shared: Any) -> None:
    global _SHARED
    _SHARED = shared


def _worker(L: np.ndarray, args: tuple, slot: int) -> tuple:
    """Pool task: one chunk, its progress written to the shared table's ``slot``."""
    shared = _SHARED

    def progress(k: int, n: int) -> None:
        shared[slot] = k

    return _chunk_maxima(L, args, progress if shared is not None else None)


def bifurcation_diagram(
    L_values: object,
    *,
    duration: float = 100.0,
    transient: float = 50.0,
    coord: str = "theta2",
    control_period: float = 1e-3,
    sample_interval: float = 1e-3,
    params: RobotParams = NOMINAL,
    workers: int | None = None,
    chunk: int = MAX_CHUNK,
    progress: Progress | None = None,
    loop: str = "digital",
) -> BifurcationResult:
    """Local maxima of ``coord`` after ``transient`` for each dead time in ``L_values``.

    Parameters
    ----------
    L_values : array_like, shape (n,)
        Dead times (s), each a whole number (>= 0) of ``control_period``.
    duration : float
        Simulated time per robot (s).
    transient : float
        Samples before this time (s) are discarded; ``0 <= transient < duration``.
    coord : {'theta2', 'theta1', 'dtheta1', 'dtheta2'}
        Coordinate whose local maxima are collected.
    control_period : float
        ``h`` (s): the L grid and the RK4 step (see the module notes for the trade-off).
    sample_interval : float
        Spacing of the samples searched for maxima (s), a whole number of ``h``; 1 ms resolves
        the bursts (|θ̇2| ≈ 200 rad/s) well enough for the parabolic refinement.
    params : RobotParams
        The robots' model (nominal by default).
    workers : int, optional
        Processes; default: as many as there are chunks, at most ``os.cpu_count()``. 1 runs in
        this process.
    chunk : int
        Largest batch (robots per simulation), 1 .. :data:`MAX_CHUNK`. The dead times are split
        into ``max(ceil(n / chunk), workers)`` near-equal chunks.
    progress : callable, optional
        ``progress(done, total)`` in control periods summed over chunks, about once a second.
    loop : {'digital', 'continuous'}
        The graph's sampled PD (:func:`~ros_fdsmc.sim.batch.simulate_pd_batch`) or the paper's
        DDE (:func:`~ros_fdsmc.sim.continuous.simulate_continuous_batch`, RK4 step
        ``control_period``, L >= one step).

    Returns
    -------
    BifurcationResult
    """
    loop = choice("loop", loop, ("digital", "continuous"))
    h = positive("control_period", control_period)
    L = np.atleast_1d(np.asarray(L_values, dtype=float))
    if L.ndim != 1 or L.size == 0:
        raise ParameterError("`L_values` must be a non-empty 1-D array of dead times (s)")
    L = h * np.array([whole_periods("L", v, h, minimum=1 if loop == "continuous" else 0)
                      for v in L], dtype=np.int64)
    duration = positive("duration", duration)
    n_steps = whole_periods("duration", duration, h, minimum=1)
    transient = non_negative("transient", transient)
    if transient >= duration:
        raise ParameterError(
            f"`transient` = {transient!r} s must be below `duration` = {duration!r} s"
        )
    coord = choice("coord", coord, tuple(COORDS))
    every = whole_periods("sample_interval", positive("sample_interval", sample_interval), h,
                          minimum=1)
    chunk = positive_int("chunk", chunk)
    if chunk > MAX_CHUNK:
        raise ParameterError(f"`chunk` = {chunk} must be in [1, {MAX_CHUNK}]")
    if workers is not None:
        workers = positive_int("workers", workers)
    parts, workers = _partition(L.size, chunk, workers)
    args = (duration, transient, coord, h, every, params, loop)
    if workers == 1:
        results = _run_inline(L, parts, args, n_steps, progress)
    else:
        results = _run_pool(L, parts, args, n_steps, workers, progress)
    cols, tms, vals, div = zip(*results, strict=True)
    return BifurcationResult(
        L=L, index=np.concatenate([c + a for (a, _), c in zip(parts, cols, strict=True)]
                                  ).astype(np.intp),
        maxima=np.concatenate(vals), times=np.concatenate(tms), diverged=np.concatenate(div),
        coord=coord, duration=float(n_steps * h), transient=transient, control_period=h,
        sample_interval=every * h, loop=loop,
    )


def _partition(n: int, chunk: int, workers: int | None) -> tuple[list[tuple[int, int]], int]:
    """Split ``n`` robots into chunks ``[(a, b), ...]``; return them and the worker count.

    Default workers: as many as robots, at most ``os.cpu_count()``; there are
    ``max(ceil(n / chunk), min(workers, n))`` near-equal chunks.
    """
    if workers is None:
        workers = min(os.cpu_count() or 1, n)
    n_chunks = max(int(np.ceil(n / chunk)), min(workers, n))
    bounds = np.linspace(0, n, n_chunks + 1).round().astype(int)
    parts = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]
    return parts, workers


def _run_inline(L: np.ndarray, parts: list[tuple[int, int]], args: tuple, n_steps: int,
                progress: Progress | None) -> list[tuple]:
    """Every chunk in this process, in order; progress summed over chunks."""
    total = n_steps * len(parts)
    results = []
    for i, (a, b) in enumerate(parts):
        cb = None
        if progress is not None:
            def cb(k: int, n: int, base: int = i * n_steps) -> None:
                progress(base + k, total)

        results.append(_chunk_maxima(L[a:b], args, cb))
        if progress is not None:
            progress((i + 1) * n_steps, total)
    return results


def _run_pool(L: np.ndarray, parts: list[tuple[int, int]], args: tuple, n_steps: int,
              workers: int, progress: Progress | None) -> list[tuple]:
    """The chunks in worker processes; progress read from a shared table once a second."""
    import multiprocessing as mp

    total = n_steps * len(parts)
    results: list[Any] = [None] * len(parts)
    shared = mp.Array("d", len(parts), lock=False)
    with ProcessPoolExecutor(max_workers=min(workers, len(parts)), initializer=_init_worker,
                             initargs=(shared,)) as pool:
        futs = {pool.submit(_worker, L[a:b], args, i): i for i, (a, b) in enumerate(parts)}
        pending = set(futs)
        while pending:
            finished, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
            for f in finished:
                results[futs[f]] = f.result()
            if progress is not None:
                done = sum(n_steps if results[i] is not None else int(shared[i])
                           for i in range(len(parts)))
                progress(done, total)
    return results
