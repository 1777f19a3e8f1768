"""Delay embedding (Takens) and the usual rules for its lag and dimension.

Convention: row i of :func:`delay_embed` is ``[x[i], x[i + lag], ..., x[i + (dim-1) lag]]``
(forward delays, as in Rosenstein et al. 1993). The paper's reconstructed attractor
(θ2(t), θ2(t − 5 s)) is ``delay_embed(theta2, 2, round(5 / dt))[:, ::-1]``.
"""

from __future__ import annotations

import numpy as np

from ros_fdsmc.analysis._series import as_series
from ros_fdsmc.analysis.neighbours import nearest_outside_window
from ros_fdsmc.core.validate import choice, positive, positive_int
from ros_fdsmc.errors import DataError

#: Autocorrelation level whose first crossing gives the lag (Rosenstein et al. 1993).
ACF_LEVEL = 1.0 - 1.0 / np.e


def delay_embed(x: object, dim: int, lag: int) -> np.ndarray:
    """Delay vectors of a scalar series.

    Parameters
    ----------
    x : array_like, shape (n,)
        Scalar series.
    dim : int
        Embedding dimension m >= 1.
    lag : int
        Delay J >= 1 (samples).

    Returns
    -------
    ndarray, shape (n - (dim - 1) lag, dim)
        A view-free copy; row i is ``x[i + j lag]`` for j = 0 .. dim-1.
    """
    arr = as_series("x", x, ndim=(1,), min_len=1)
    dim = positive_int("dim", dim)
    lag = positive_int("lag", lag)
    M = arr.shape[0] - (dim - 1) * lag
    if M < 1:
        raise DataError(
            f"`x` has {arr.shape[0]} samples: too short to embed with `dim` = {dim}, "
            f"`lag` = {lag} (needs more than {(dim - 1) * lag})"
        )
    out = np.empty((M, dim))
    for j in range(dim):
        out[:, j] = arr[j * lag : j * lag + M]
    return out


def autocorrelation(x: object, max_lag: int | None = None) -> np.ndarray:
    """Normalised autocorrelation ``r[k]`` for k = 0 .. max_lag (r[0] = 1), via FFT.

    Biased estimator (divides by n), the mean removed; default ``max_lag`` = n // 2.
    """
    arr = as_series("x", x, ndim=(1,), min_len=3)
    n = arr.shape[0]
    max_lag = n // 2 if max_lag is None else min(positive_int("max_lag", max_lag), n - 1)
    y = arr - arr.mean()
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    F = np.fft.rfft(y, nfft)
    acov = np.fft.irfft(F * np.conj(F), nfft)[: max_lag + 1]
    if acov[0] <= 0.0:
        raise DataError("`x` is constant: its autocorrelation is undefined")
    return acov / acov[0]


def lag_from_autocorrelation(x: object, *, criterion: str = "1-1/e") -> int:
    """First lag (samples, >= 1) at which the autocorrelation falls below a level.

    criterion '1-1/e' (Rosenstein et al. 1993, the default of :func:`rosenstein`) or 'zero'
    (first zero crossing). Raises if the series never decorrelates that far within n // 2.
    """
    crit = choice("criterion", criterion, ("1-1/e", "zero"))
    r = autocorrelation(x)
    level = ACF_LEVEL if crit == "1-1/e" else 0.0
    below = np.flatnonzero(r[1:] <= level)
    if below.size == 0:
        raise DataError(
            f"the autocorrelation of `x` never falls to {level:.3f} within {r.size - 1} lags; "
            "the series is too short or dominated by a trend"
        )
    return int(below[0]) + 1


def mutual_information(x: object, max_lag: int, *, bins: int = 16) -> np.ndarray:
    """Auto mutual information I(k) (nats) of ``x`` for k = 0 .. max_lag.

    Histogram estimate on ``bins`` equal-width bins over the data's range (Fraser & Swinney
    1986 use the same quantity; its first minimum is a common lag choice).
    """
    arr = as_series("x", x, ndim=(1,), min_len=3)
    max_lag = positive_int("max_lag", max_lag)
    bins = positive_int("bins", bins)
    n = arr.shape[0]
    if max_lag >= n - 1:
        raise DataError(f"`max_lag` = {max_lag} must be below n - 1 = {n - 1}")
    lo, hi = float(arr.min()), float(arr.max())
    if hi <= lo:
        raise DataError("`x` is constant: its mutual information is undefined")
    code = np.minimum(((arr - lo) / (hi - lo) * bins).astype(np.intp), bins - 1)
    out = np.empty(max_lag + 1)
    for k in range(max_lag + 1):
        a, b = code[: n - k], code[k:]
        pxy = np.bincount(a * bins + b, minlength=bins * bins).reshape(bins, bins) / a.size
        px, py = pxy.sum(axis=1), pxy.sum(axis=0)
        nz = pxy > 0
        out[k] = float(np.sum(pxy[nz] * np.log(pxy[nz] / np.outer(px, py)[nz])))
    return out


def lag_from_mutual_information(x: object, max_lag: int, *, bins: int = 16) -> int:
    """First local minimum (samples, >= 1) of :func:`mutual_information`.

    Falls back to the global minimum over 1 .. max_lag if I(k) decreases throughout.
    """
    mi = mutual_information(x, max_lag, bins=bins)
    interior = np.flatnonzero((mi[1:-1] < mi[:-2]) & (mi[1:-1] <= mi[2:])) + 1
    return int(interior[0]) if interior.size else int(np.argmin(mi[1:]) + 1)


def false_nearest_neighbours(
    x: object,
    lag: int,
    *,
    max_dim: int = 10,
    min_tsep: int = 0,
    r_tol: float = 15.0,
    a_tol: float = 2.0,
    n_query: int | None = 4000,
    workers: int = -1,
) -> np.ndarray:
    """Fraction of false nearest neighbours for dimensions 1 .. max_dim (Kennel et al. 1992).

    A neighbour of point i in dimension m is false if adding coordinate m+1 separates them:
    ``|x[i + m lag] - x[j + m lag]| / R_m > r_tol`` (criterion 1) or the distance in m+1
    dimensions exceeds ``a_tol`` times the series' standard deviation (criterion 2).
    Neighbours closer in time than ``min_tsep`` samples are excluded (Theiler window), or
    the trivially close next sample would never be false.

    Parameters
    ----------
    x : array_like, shape (n,)
    lag : int
        Delay (samples).
    max_dim : int
        Largest dimension tested.
    min_tsep : int
        Theiler window (samples).
    r_tol, a_tol : float
        Kennel's thresholds (defaults 15 and 2, as in the paper).
    n_query : int or None
        Evaluate at most this many points, evenly spread (the tree holds all points); None:
        all. 4000 points give the fraction to about ±1 %.
    workers : int
        Threads for the tree queries.

    Returns
    -------
    ndarray, shape (max_dim,)
        Fraction in [0, 1] for m = 1 .. max_dim.
    """
    arr = as_series("x", x, ndim=(1,), min_len=3)
    lag = positive_int("lag", lag)
    max_dim = positive_int("max_dim", max_dim)
    r_tol = positive("r_tol", r_tol)
    a_tol = positive("a_tol", a_tol)
    sd = float(np.std(arr))
    if sd == 0.0:
        raise DataError("`x` is constant: no embedding dimension can be chosen")
    out = np.empty(max_dim)
    for m in range(1, max_dim + 1):
        Y1 = delay_embed(arr, m + 1, lag)
        M = Y1.shape[0]
        q = np.arange(M)
        if n_query is not None and M > n_query:
            q = np.linspace(0, M - 1, positive_int("n_query", n_query)).astype(np.intp)
        j, R = nearest_outside_window(Y1[:, :m], min_tsep, query=q, workers=workers)
        ok = j >= 0
        q, j, R = q[ok], j[ok], R[ok]
        extra = np.abs(Y1[q, m] - Y1[j, m])
        with np.errstate(divide="ignore", invalid="ignore"):
            false1 = np.where(R > 0.0, extra / R > r_tol, extra > 0.0)
        false2 = np.sqrt(R**2 + extra**2) / sd > a_tol
        out[m - 1] = float(np.mean(false1 | false2)) if q.size else 1.0
    return out


def dimension_from_fnn(fractions: np.ndarray, *, threshold: float = 0.01) -> int:
    """Smallest dimension whose false-neighbour fraction is <= ``threshold``.

    If none is, the dimension with the smallest fraction.
    """
    fr = np.asarray(fractions, dtype=float)
    ok = np.flatnonzero(fr <= threshold)
    return int(ok[0]) + 1 if ok.size else int(np.argmin(fr)) + 1
