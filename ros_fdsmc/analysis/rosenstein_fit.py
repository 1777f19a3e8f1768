"""The fit and the verdict of :func:`~ros_fdsmc.analysis.rosenstein.rosenstein`.

Which part of the divergence curve is fitted (given times, an automatic band of its rise, or
the whole curve), the least-squares line through it, and the three conditions of the chaos
verdict (see the Notes of :func:`~ros_fdsmc.analysis.rosenstein.rosenstein`).
"""

from __future__ import annotations

import numpy as np

from ros_fdsmc.core.validate import as_float, in_open_interval
from ros_fdsmc.errors import DataError, ParameterError

#: Verdict thresholds (see :func:`rosenstein`, Notes).
MIN_RISE = 0.5
MIN_GROWTH_PER_PERIOD = 0.1
MIN_R2 = 0.95


def check_band(fit_band: tuple[float, float]) -> tuple[float, float]:
    """``fit_band`` as two increasing fractions in (0, 1), or ParameterError."""
    lo_f = in_open_interval("fit_band[0]", fit_band[0], 0.0, 1.0)
    hi_f = in_open_interval("fit_band[1]", fit_band[1], 0.0, 1.0)
    if hi_f <= lo_f:
        raise ParameterError(f"`fit_band` = {fit_band!r} must be increasing")
    return lo_f, hi_f


def auto_fit_indices(curve: np.ndarray, band: tuple[float, float]) -> tuple[int, int]:
    """Indices (start, stop) of the part of the curve between two fractions of its rise."""
    y0 = curve[0]
    top = float(np.nanmax(curve))
    rise = top - y0
    lo = y0 + band[0] * rise
    hi = y0 + band[1] * rise
    i0 = int(np.flatnonzero(curve >= lo)[0])
    i1 = int(np.flatnonzero(curve >= hi)[0]) + 1
    if i1 - i0 < 3:
        i0, i1 = max(0, min(i0, i1 - 3)), max(i1, min(curve.size, i0 + 3))
    return i0, i1


def linear_fit(t: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares line through the finite points; returns slope, intercept, R²."""
    ok = np.isfinite(y)
    t, y = t[ok], y[ok]
    if t.size < 2:
        raise DataError("the divergence curve has fewer than 2 finite points in the fit range")
    slope, icpt = np.polyfit(t, y, 1)
    res = y - (slope * t + icpt)
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res**2)) / ss if ss > 0.0 else 0.0
    return float(slope), float(icpt), r2


def fit_indices(
    curve: np.ndarray,
    time: np.ndarray,
    fit_range: tuple[float, float] | None,
    rise: float,
    band: tuple[float, float],
) -> tuple[int, int]:
    """Index range ``[i0, i1)`` of the curve to fit: ``fit_range`` if given, the automatic
    band if the curve rises enough, else the whole curve."""
    if fit_range is not None:
        t0 = as_float("fit_range[0]", fit_range[0])
        t1 = as_float("fit_range[1]", fit_range[1])
        sel = np.flatnonzero((time >= t0) & (time <= t1))
        if sel.size < 2:
            raise DataError(
                f"`fit_range` = ({t0:g}, {t1:g}) holds {sel.size} point(s) of the divergence "
                f"curve spanning [0, {time[-1]:g}]; at least 2 are needed"
            )
        return int(sel[0]), int(sel[-1]) + 1
    if rise >= MIN_RISE:
        return auto_fit_indices(curve, band)
    return 0, curve.shape[0]


def verdict(rise: float, growth: float, r2: float) -> tuple[bool, str]:
    """``(is_chaotic, reason)`` from the rise, the ln-growth per mean period and the fit's R²
    (the three conditions of :func:`rosenstein`'s Notes)."""
    if rise < MIN_RISE:
        return False, (
            f"neighbours do not separate: the curve rises {rise:.2f} of the way to the "
            f"random-pair level (< {MIN_RISE})"
        )
    if growth < MIN_GROWTH_PER_PERIOD:
        return False, (
            f"the exponent grows a separation by {growth:.3f} (ln) per mean period "
            f"(< {MIN_GROWTH_PER_PERIOD})"
        )
    if r2 < MIN_R2:
        return False, f"the fitted part is not linear (R² = {r2:.3f} < {MIN_R2})"
    return True, (
        f"neighbours separate exponentially (rise {rise:.2f}, {growth:.2f} ln per mean "
        f"period, R² = {r2:.3f})"
    )
