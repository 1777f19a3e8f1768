"""One-sided power spectrum of uniformly sampled series, and the mean period it implies."""

from __future__ import annotations

import numpy as np
from scipy.signal import detrend as _detrend

from ros_fdsmc.analysis._series import as_series
from ros_fdsmc.core.validate import choice, positive


def power_spectrum(
    x: object, dt: float, *, detrend: str = "linear", window: str = "hann",
    overwrite_x: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided power spectrum (periodogram) of a uniformly sampled series.

    Parameters
    ----------
    x : array_like, shape (n,) or (n, k)
        Samples; columns are transformed separately.
    dt : float
        Sampling step (s, or any time unit).
    detrend : {'linear', 'constant'}
        Removed before the transform: the least-squares line (default; an offset or a drift
        adds no energy) or the mean.
    window : {'hann', 'boxcar'}
        Taper applied after detrending. 'hann' (default) makes the record's ends meet, so a
        signal that is not periodic over the record leaks little energy to far frequencies
        (sidelobes fall as 1/f³) at the price of spreading a line over ±2 bins. 'boxcar':
        no taper.
    overwrite_x : bool
        Detrend and taper a float64 ``x`` in place (its values are then lost): the same doubles
        without a copy of the series, for a caller that no longer needs it.

    Returns
    -------
    f : ndarray, shape (n // 2 + 1,)
        Frequencies (1 / unit of ``dt``), from 0 to the Nyquist frequency.
    P : ndarray, shape (n // 2 + 1,) or (n // 2 + 1, k)
        Energy per frequency bin; the bins between 0 and Nyquist are doubled (one-sided) and
        the taper's mean square is divided out, so for 'boxcar' ``P.sum(axis=0)`` equals the
        discrete energy ``sum(y**2) * dt`` of the detrended series (Parseval).
    """
    arr = as_series("x", x)
    dt = positive("dt", dt)
    kind = choice("detrend", detrend, ("linear", "constant"))
    win = choice("window", window, ("hann", "boxcar"))
    n = arr.shape[0]
    # A new array, or ``arr`` itself (a view of the caller's) with overwrite_x: tapered in place.
    y = _detrend(arr, axis=0, type=kind, overwrite_data=bool(overwrite_x))
    if win == "hann":
        w = np.hanning(n).reshape((n,) + (1,) * (arr.ndim - 1))
        y *= w  # the doubles of ``y * w / c``, without the temporaries
        y /= np.sqrt(np.mean(w**2))
        del w
    # One column at a time: the same doubles as one call along axis 0 (each column is its own
    # transform), but a record of awkward length (e.g. 600001 = 19·23·1373 samples) needs
    # Bluestein work arrays of several times its size, and per column they are held once.
    cols = y.reshape(n, -1)
    P = np.empty((n // 2 + 1, cols.shape[1]))
    for j in range(cols.shape[1]):
        P[:, j] = np.abs(np.fft.rfft(cols[:, j])) ** 2
    P = P.reshape((n // 2 + 1,) + arr.shape[1:])
    P *= dt / n
    # Double every bin except DC and (for even n) Nyquist: one-sided energy.
    last = -1 if n % 2 == 0 else None
    P[1:last] *= 2.0
    f = np.fft.rfftfreq(n, dt)
    return f, P


def mean_frequency(x: object, dt: float) -> float:
    """Power-weighted mean frequency of ``x`` (1 / unit of ``dt``), DC excluded.

    Rosenstein et al. (1993) take the reciprocal of this as the series' mean period, the
    Theiler window of the nearest-neighbour search.
    """
    arr = as_series("x", x, ndim=(1,))
    f, P = power_spectrum(arr, dt, detrend="constant", window="boxcar")
    total = float(P[1:].sum())
    if total <= 0.0:
        return 0.0
    return float(np.sum(f[1:] * P[1:]) / total)


def mean_period(x: object, dt: float) -> float:
    """Reciprocal of :func:`mean_frequency` (unit of ``dt``); ``inf`` for a constant series."""
    fm = mean_frequency(x, dt)
    return float("inf") if fm == 0.0 else 1.0 / fm
