"""Tracking and chattering metrics of sampled signals.

:func:`rmse` is the paper's synchronisation figure (RMSE of the link-2 error over a time
window); :func:`chattering_index` quantifies how much a control torque chatters by its total
variation per second and by the share of its energy above a cut-off frequency.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ros_fdsmc.analysis._series import as_series, as_time, uniform_step
from ros_fdsmc.analysis.spectrum import power_spectrum
from ros_fdsmc.core.validate import as_float, positive
from ros_fdsmc.errors import DataError


def window_mask(t: np.ndarray, window: tuple[float, float] | None) -> np.ndarray:
    """Boolean mask of the samples with ``t0 <= t <= t1``; raise if fewer than 2 remain.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Strictly increasing sample times (s).
    window : (t0, t1) or None
        Closed time window (s); ``None`` selects every sample.
    """
    if window is None:
        return np.ones(t.shape, dtype=bool)
    try:
        t0, t1 = window
    except (TypeError, ValueError):
        raise DataError(f"`window` = {window!r} must be a pair (t0, t1) of times in s") from None
    t0 = as_float("window[0]", t0)
    t1 = as_float("window[1]", t1)
    if t1 < t0:
        raise DataError(f"`window` = ({t0:g}, {t1:g}) s ends before it starts")
    mask = (t >= t0) & (t <= t1)
    count = int(np.count_nonzero(mask))
    if count < 2:
        raise DataError(
            f"`window` = ({t0:g}, {t1:g}) s holds {count} sample(s) of data spanning "
            f"[{t[0]:g}, {t[-1]:g}] s; at least 2 are needed"
        )
    return mask


def rmse(t: object, err: object, window: tuple[float, float] | None = None) -> float | np.ndarray:
    """Root-mean-square of ``err`` over the samples with ``t0 <= t <= t1``.

    Every sample counts equally (no time weighting), as the paper's figures do for uniformly
    sampled runs.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times (s).
    err : array_like, shape (n,) or (n, k)
        Error samples (e.g. rad); columns are treated separately.
    window : (t0, t1) or None
        Closed window (s). ``None``: the whole series.

    Returns
    -------
    float or ndarray, shape (k,)
        RMSE in the unit of ``err``: a float for a vector, one value per column otherwise.

    Raises
    ------
    DataError
        If the window holds fewer than 2 samples (the message names the window and the data's
        time range), or the arrays are malformed.
    """
    e = as_series("err", err)
    tt = as_time(t, e.shape[0])
    mask = window_mask(tt, window)
    out = np.sqrt(np.mean(e[mask] ** 2, axis=0))
    return float(out) if e.ndim == 1 else out


@dataclass(frozen=True)
class ChatteringIndex:
    """Chattering figures of a torque signal.

    Attributes
    ----------
    tv_per_s : float
        Total variation ``sum |tau[i+1] - tau[i]|`` (summed over columns) divided by the
        duration ``t[-1] - t[0]`` (N·m/s for a torque in N·m).
    hf_fraction : float
        Fraction in [0, 1] of the detrended, tapered signal's energy at frequencies strictly
        above ``f_cut`` (energy summed over columns); 0 for a signal that is exactly linear.
    f_cut : float
        The cut-off frequency used (Hz).
    """

    tv_per_s: float
    hf_fraction: float
    f_cut: float

    def __post_init__(self) -> None:
        if not self.tv_per_s >= 0.0:
            raise DataError(f"`tv_per_s` = {self.tv_per_s!r} must be >= 0")
        if not 0.0 <= self.hf_fraction <= 1.0:
            raise DataError(f"`hf_fraction` = {self.hf_fraction!r} must lie in [0, 1]")
        positive("f_cut", self.f_cut)


def chattering_index(t: object, tau: object, *, f_cut: float = 50.0,
                     overwrite_tau: bool = False) -> ChatteringIndex:
    """Total variation per second and high-frequency energy fraction of a torque.

    Parameters
    ----------
    t : array_like, shape (n,)
        Uniformly sampled, strictly increasing times (s); steps may differ by at most a
        relative 1e-6 (resample jittery data first).
    tau : array_like, shape (n,) or (n, k)
        Torque (N·m). For several columns (joints) both figures are totals: the variations are
        summed, and the energies above ``f_cut`` and in all are summed before the ratio.
    f_cut : float
        Cut-off frequency (Hz), below the Nyquist frequency ``1 / (2 dt)``.
    overwrite_tau : bool
        Let the spectrum detrend and taper a float64 ``tau`` in place (its values are lost):
        the same figures without a copy of the torque
        (:func:`~ros_fdsmc.analysis.spectrum.power_spectrum`'s ``overwrite_x``).

    Returns
    -------
    ChatteringIndex

    Notes
    -----
    The spectrum is the one-sided periodogram of each column after removing its least-squares
    line (an offset or a linear drift adds no energy) and tapering with a Hann window (a
    record that is not periodic leaks little energy to high frequencies). Measured accuracy
    of the split: 5 Hz + 200 Hz sines over 2 s at 2 kHz, with or without a ramp added, within
    0.5 % of the exact share. A spectral line closer than 2 / (t[-1] - t[0]) to ``f_cut`` is
    split between the two sides by the window. The DC bin is excluded. Total variation of
    the samples underestimates that of the continuous signal by at most the missed extrema,
    O(dt²) per extremum.
    """
    tq = as_series("tau", tau)
    tt = as_time(t, tq.shape[0])
    dt = uniform_step(tt)
    f_cut = positive("f_cut", f_cut)
    nyquist = 0.5 / dt
    if f_cut >= nyquist:
        raise DataError(
            f"`f_cut` = {f_cut:g} Hz must be below the Nyquist frequency {nyquist:g} Hz "
            f"of data sampled every {dt:g} s"
        )
    tv = float(np.sum(np.abs(np.diff(tq, axis=0)))) / float(tt[-1] - tt[0])
    f, P = power_spectrum(tq, dt, detrend="linear", window="hann", overwrite_x=overwrite_tau)
    if P.ndim == 2:
        P = P.sum(axis=1)
    total = float(P[1:].sum())
    hf = float(P[f > f_cut].sum()) / total if total > 0.0 else 0.0
    return ChatteringIndex(tv_per_s=tv, hf_fraction=min(max(hf, 0.0), 1.0), f_cut=f_cut)
