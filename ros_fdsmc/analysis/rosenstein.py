"""Largest Lyapunov exponent of a scalar series by Rosenstein's method.

Rosenstein, Collins & De Luca (1993), "A practical method for calculating largest Lyapunov
exponents from small data sets", Physica D 65:117–134.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ros_fdsmc.analysis._series import as_series
from ros_fdsmc.analysis.embedding import (
    delay_embed,
    dimension_from_fnn,
    false_nearest_neighbours,
    lag_from_autocorrelation,
)
from ros_fdsmc.analysis.neighbours import nearest_outside_window
from ros_fdsmc.analysis.rosenstein_fit import (  # the verdict thresholds stay importable here
    MIN_GROWTH_PER_PERIOD,  # noqa: F401
    MIN_R2,  # noqa: F401
    MIN_RISE,  # noqa: F401
    check_band,
    fit_indices,
    linear_fit,
    verdict,
)
from ros_fdsmc.analysis.spectrum import mean_period
from ros_fdsmc.core.validate import as_float, positive, positive_int
from ros_fdsmc.errors import DataError, ParameterError

#: Default fraction band of the curve's rise (from its first value to its maximum) fitted.
FIT_BAND = (0.2, 0.7)
#: Default trajectory length, in Theiler windows (mean periods), and its floor (samples).
TRAJ_PERIODS = 8
TRAJ_MIN = 40
#: Random pairs used to estimate the saturation level (fixed seed: results are reproducible).
_N_RANDOM_PAIRS = 4000
#: Elements of a (pairs, steps) block held at once (~32 MB of float64).
_CHUNK_ELEMENTS = 4_000_000


@dataclass(frozen=True)
class RosensteinResult:
    """Outcome of :func:`rosenstein`.

    Attributes
    ----------
    exponent : float
        Largest Lyapunov exponent estimate, per unit of time of ``dt`` (1/s if dt is in s; per
        iteration for a map with dt = 1): the slope of :attr:`divergence` over
        :attr:`fit_range`.
    time : ndarray, shape (T,)
        ``i * dt`` for i = 0 .. trajectory_len - 1.
    divergence : ndarray, shape (T,)
        Mean over reference points of ln(distance to the nearest neighbour after i steps).
    fit_range : (float, float)
        Times (unit of dt) of the first and last points of the fit.
    fit_indices : (int, int)
        The same as indices into :attr:`divergence`, stop exclusive.
    fit : (float, float)
        Slope (1/unit of time, = exponent) and intercept (ln of the distance unit).
    r2 : float
        Coefficient of determination of the fit.
    emb_dim, lag, min_tsep, trajectory_len : int
        Embedding dimension, delay (samples), Theiler window (samples), curve length (steps).
    mean_period : float
        Mean period of the series (unit of dt), from its power spectrum.
    saturation : float
        Mean ln distance of random pairs of embedded points: the level the curve of a chaotic
        series climbs to.
    rise : float
        ``(max(divergence) - divergence[0]) / (saturation - divergence[0])``: ≈ 1 when
        neighbours separate to the attractor's size, ≈ 0 when they stay close.
    is_chaotic : bool
        The verdict (see :func:`rosenstein`, Notes).
    reason : str
        Why the verdict is what it is, in one sentence.
    n_pairs : int
        Number of (point, neighbour) pairs averaged.
    extra : dict
        Intermediate data for inspection: ``'fnn'``, the false-neighbour fractions for
        m = 1 .. max_dim when the dimension was chosen automatically (else None).
    """

    exponent: float
    time: np.ndarray
    divergence: np.ndarray
    fit_range: tuple[float, float]
    fit_indices: tuple[int, int]
    fit: tuple[float, float]
    r2: float
    emb_dim: int
    lag: int
    min_tsep: int
    trajectory_len: int
    mean_period: float
    saturation: float
    rise: float
    is_chaotic: bool
    reason: str
    n_pairs: int
    extra: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.time.shape != self.divergence.shape:
            raise DataError(
                f"`time` {self.time.shape} and `divergence` {self.divergence.shape} differ"
            )

    def plot(self, ax: Any = None) -> Any:
        """Draw the divergence curve, the fitted line and the saturation level.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; a new figure's axes if omitted. Matplotlib is imported here only.

        Returns
        -------
        matplotlib Axes
        """
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots()
        ax.plot(self.time, self.divergence, label="⟨ln d(t)⟩")
        i0, i1 = self.fit_indices
        tf = self.time[i0:i1]
        slope, icpt = self.fit
        ax.plot(tf, slope * tf + icpt, "--", label=f"fit: λ = {self.exponent:.4g}")
        ax.axhline(self.saturation, color="0.6", lw=0.8, label="random pairs")
        ax.set_xlabel("time")
        ax.set_ylabel("mean ln divergence")
        ax.set_title("chaotic" if self.is_chaotic else "not chaotic")
        ax.legend()
        return ax


def _default_min_tsep(x: np.ndarray) -> int:
    """Theiler window: the mean period (samples), rounded up."""
    mp = mean_period(x, 1.0)
    if not np.isfinite(mp):
        raise DataError("`x` is constant: no Lyapunov exponent can be estimated")
    return max(1, int(np.ceil(mp)))


def divergence_curve(
    x: np.ndarray,
    emb_dim: int,
    lag: int,
    min_tsep: int,
    trajectory_len: int,
    *,
    workers: int = -1,
) -> tuple[np.ndarray, int]:
    """Mean ln distance between each embedded point and its nearest neighbour, after i steps.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Scalar series.
    emb_dim, lag : int
        Embedding (see :func:`~ros_fdsmc.analysis.embedding.delay_embed`).
    min_tsep : int
        Theiler window (samples).
    trajectory_len : int
        Number of steps T (the curve has T values, i = 0 .. T-1).
    workers : int
        Threads for the k-d tree.

    Returns
    -------
    curve : ndarray, shape (T,)
        Zero distances (exactly repeating data) are left out of the mean; a step where all
        are zero is NaN.
    n_pairs : int

    Notes
    -----
    Every reference point whose trajectory can be followed T steps is used. The distances
    are computed from the scalar differences e(u) = x[i+u] − x[j+u] of each pair, since the
    squared distance after s steps is sum_k e(s + k lag)²: one gather per pair and step
    instead of one per coordinate.
    """
    Y = delay_embed(x, emb_dim, lag)
    M = Y.shape[0]
    Mr = M - trajectory_len + 1
    if Mr < 2 * min_tsep + 3:
        raise DataError(
            f"{M} embedded points are too few for `trajectory_len` = {trajectory_len} and "
            f"`min_tsep` = {min_tsep}; use a longer series or shorter settings"
        )
    j, _ = nearest_outside_window(Y[:Mr], min_tsep, workers=workers)
    i = np.flatnonzero(j >= 0)
    j = j[i]
    span = trajectory_len + (emb_dim - 1) * lag
    u = np.arange(span)
    total = np.zeros(trajectory_len)
    count = np.zeros(trajectory_len)
    chunk = max(1, _CHUNK_ELEMENTS // span)
    for c0 in range(0, i.size, chunk):
        ii, jj = i[c0 : c0 + chunk], j[c0 : c0 + chunk]
        e2 = (x[ii[:, None] + u] - x[jj[:, None] + u]) ** 2
        d2 = e2[:, :trajectory_len].copy()
        for k in range(1, emb_dim):
            d2 += e2[:, k * lag : k * lag + trajectory_len]
        pos = d2 > 0.0
        logs = np.log(d2, out=np.zeros_like(d2), where=pos)
        total += logs.sum(axis=0)
        count += pos.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        curve = np.where(count > 0, 0.5 * total / count, np.nan)
    return curve, int(i.size)


def _saturation_level(Y: np.ndarray) -> float:
    """Mean ln distance of random pairs of embedded points (fixed seed)."""
    rng = np.random.default_rng(0)
    a = rng.integers(0, Y.shape[0], _N_RANDOM_PAIRS)
    b = rng.integers(0, Y.shape[0], _N_RANDOM_PAIRS)
    d = np.linalg.norm(Y[a] - Y[b], axis=1)
    d = d[d > 0.0]
    return float(np.mean(np.log(d))) if d.size else float("nan")


def rosenstein(
    x: object,
    dt: float = 1.0,
    *,
    emb_dim: int | None = None,
    lag: int | None = None,
    min_tsep: int | None = None,
    trajectory_len: int | None = None,
    fit_range: tuple[float, float] | None = None,
    fit_band: tuple[float, float] = FIT_BAND,
    max_dim: int = 10,
    workers: int = -1,
) -> RosensteinResult:
    """Largest Lyapunov exponent of a scalar series (Rosenstein et al. 1993), with a verdict.

    The series is delay-embedded; every point gets its nearest neighbour farther than
    ``min_tsep`` samples in time (k-d tree); the mean ln distance of the pairs after i steps
    forms the divergence curve, whose slope over its linear part is the exponent.

    Parameters
    ----------
    x : array_like, shape (n,)
        Uniformly sampled scalar series (e.g. θ2 in rad).
    dt : float
        Sampling step (s; 1 for a map): the exponent is per unit of dt.
    emb_dim : int, optional
        Embedding dimension. Default: the smallest dimension with <= 1 % false nearest
        neighbours (Kennel et al. 1992, :func:`false_nearest_neighbours` with the Theiler
        window below, up to ``max_dim``).
    lag : int, optional
        Delay (samples). Default: the first lag where the autocorrelation falls below
        1 − 1/e, Rosenstein et al.'s rule.
    min_tsep : int, optional
        Theiler window (samples): neighbours must be more than this far apart in time.
        Default: the mean period, 1 / (power-weighted mean frequency), Rosenstein et al.'s rule.
    trajectory_len : int, optional
        Length of the divergence curve (steps). Default: ``max(8 min_tsep, 40)``, capped at
        a third of the embedded points; long enough for the curves of the reference systems
        to reach saturation.
    fit_range : (t0, t1), optional
        Times (unit of dt) between which the curve is fitted. Default: automatic, see Notes.
    fit_band : (lo, hi)
        Fractions of the curve's rise delimiting the automatic fit range (default 0.2, 0.7).
    max_dim : int
        Largest dimension tried by the false-neighbour rule.
    workers : int
        Threads for the k-d tree (-1: all cores).

    Returns
    -------
    RosensteinResult

    Notes
    -----
    *Automatic fit range.* With y0 the curve's first value and y_top its maximum, the fit
    covers the samples from the first that reaches y0 + 0.2 (y_top − y0) to the first that
    reaches y0 + 0.7 (y_top − y0): past the initial transient (neighbour separations turning
    into the unstable direction) and before the bend into saturation. If the curve rises
    less than half way to the saturation level (``rise < 0.5``) there is no exponential
    divergence to fit; the whole curve is fitted, which gives ≈ 0 for a bounded curve.

    *Verdict.* ``is_chaotic`` requires all of: (1) ``rise >= 0.5``: neighbours separate to a
    large part of the attractor's size (random-pair level), as they must if nearby states
    diverge; a periodic or quasi-periodic series keeps its neighbours close and its curve
    flat or oscillating (measured rise ≈ 0.00 for sines, 0.14 for a two-frequency torus);
    (2) ``exponent * mean_period >= 0.1``: a separation grows by at least 10 % per mean
    period, so the slope is not an artefact of a slowly drifting curve; (3) the fit's
    R² >= 0.95: the fitted part is a straight line. Phase-randomised surrogates were not
    used: they test linearity, not chaos, and a periodic signal's surrogate is periodic too.

    Accuracy on the reference systems (10–20k samples, defaults): see docs/analysis.md.

    References
    ----------
    M. T. Rosenstein, J. J. Collins, C. J. De Luca, Physica D 65 (1993) 117–134.
    M. B. Kennel, R. Brown, H. D. I. Abarbanel, Phys. Rev. A 45 (1992) 3403.
    """
    arr = as_series("x", x, ndim=(1,), min_len=10)
    dt = positive("dt", dt)
    if float(np.std(arr)) == 0.0:
        raise DataError("`x` is constant: no Lyapunov exponent can be estimated")
    band = check_band(fit_band)
    # 1. embedding parameters: lag, Theiler window, dimension
    lag, min_tsep, emb_dim, fnn = _embedding_parameters(
        arr, lag, min_tsep, emb_dim, max_dim, workers
    )
    Y = delay_embed(arr, emb_dim, lag)
    trajectory_len = _trajectory_len(trajectory_len, min_tsep, Y.shape[0])
    # 2. divergence curve and how far it rises towards the random-pair level
    curve, n_pairs = divergence_curve(arr, emb_dim, lag, min_tsep, trajectory_len, workers=workers)
    if not np.any(np.isfinite(curve)):
        raise DataError("every neighbour pair coincides: the series repeats exactly")
    time = np.arange(trajectory_len) * dt
    saturation = _saturation_level(Y)
    y0 = float(curve[0])
    top = float(np.nanmax(curve))
    rise = (top - y0) / (saturation - y0) if saturation > y0 else 0.0
    # 3. fit of the linear part
    i0, i1 = fit_indices(curve, time, fit_range, rise, band)
    slope, icpt, r2 = linear_fit(time[i0:i1], curve[i0:i1])
    # 4. verdict
    mp = mean_period(arr, dt)
    chaotic, reason = verdict(rise, slope * mp, r2)
    return RosensteinResult(
        exponent=slope,
        time=time,
        divergence=curve,
        fit_range=(float(time[i0]), float(time[i1 - 1])),
        fit_indices=(i0, i1),
        fit=(slope, icpt),
        r2=r2,
        emb_dim=emb_dim,
        lag=lag,
        min_tsep=min_tsep,
        trajectory_len=trajectory_len,
        mean_period=mp,
        saturation=saturation,
        rise=rise,
        is_chaotic=chaotic,
        reason=reason,
        n_pairs=n_pairs,
        extra={"fnn": fnn},
    )


def _embedding_parameters(
    arr: np.ndarray,
    lag: int | None,
    min_tsep: int | None,
    emb_dim: int | None,
    max_dim: int,
    workers: int,
) -> tuple[int, int, int, Any]:
    """``(lag, min_tsep, emb_dim, fnn)``: given values validated, missing ones by the rules
    of :func:`rosenstein` (``fnn`` is the false-neighbour table, ``None`` if not computed)."""
    lag = lag_from_autocorrelation(arr) if lag is None else positive_int("lag", lag)
    if min_tsep is None:
        min_tsep = _default_min_tsep(arr)
    else:
        min_tsep = int(as_float("min_tsep", min_tsep))
        if min_tsep < 0:
            raise ParameterError(f"`min_tsep` = {min_tsep!r} must be a whole number >= 0")
    if emb_dim is not None:
        return lag, min_tsep, positive_int("emb_dim", emb_dim), None
    fnn = false_nearest_neighbours(
        arr,
        lag,
        max_dim=positive_int("max_dim", max_dim),
        min_tsep=min_tsep,
        workers=workers,
    )
    return lag, min_tsep, dimension_from_fnn(fnn), fnn


def _trajectory_len(trajectory_len: int | None, min_tsep: int, n_points: int) -> int:
    """Length of the divergence curve (steps): given, or ``max(8 min_tsep, 40)`` capped at a
    third of the ``n_points`` embedded points; DataError below 3."""
    if trajectory_len is None:
        trajectory_len = min(max(TRAJ_PERIODS * min_tsep, TRAJ_MIN), n_points // 3)
    else:
        trajectory_len = positive_int("trajectory_len", trajectory_len)
    if trajectory_len < 3:
        raise DataError(f"`x` is too short: a divergence curve of {trajectory_len} steps")
    return trajectory_len
