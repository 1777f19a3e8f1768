"""Poincaré sections of sampled trajectories: where one coordinate crosses a level."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from ros_fdsmc.analysis._series import as_series, as_time
from ros_fdsmc.core.validate import as_float, choice
from ros_fdsmc.errors import DataError, ParameterError

#: Samples on each side of a crossing that the local cubic spline is fitted to.
_SPLINE_HALF_WIDTH = 3


@dataclass(frozen=True)
class PoincareSection:
    """Crossings of ``x[:, coord] = level``.

    Attributes
    ----------
    times : ndarray, shape (p,)
        Crossing times (unit of ``t``), increasing.
    points : ndarray, shape (p, d)
        Interpolated state at each crossing; column ``coord`` equals ``level`` up to rounding.
    upward : ndarray of bool, shape (p,)
        True where the coordinate was increasing through the level.
    coord, level, direction, method
        The section's definition, as passed.
    """

    times: np.ndarray
    points: np.ndarray
    upward: np.ndarray
    coord: int
    level: float
    direction: str
    method: str

    def __post_init__(self) -> None:
        p = self.times.shape[0]
        if self.points.ndim != 2 or self.points.shape[0] != p or self.upward.shape != (p,):
            raise DataError(
                f"PoincareSection arrays disagree: times {self.times.shape}, points "
                f"{self.points.shape}, upward {self.upward.shape}"
            )

    def __len__(self) -> int:
        return int(self.times.shape[0])

    def spread(self) -> float:
        """RMS distance of the points from their centroid (unit of ``x``).

        0 (to interpolation accuracy) for a period-1 orbit crossing once per period.
        """
        if len(self) == 0:
            return 0.0
        c = self.points - self.points.mean(axis=0)
        return float(np.sqrt(np.mean(np.sum(c**2, axis=1))))


def poincare_section(
    t: object,
    x: object,
    *,
    coord: int = 0,
    level: float = 0.5,
    direction: str = "up",
    method: str = "linear",
    dxdt: object | None = None,
) -> PoincareSection:
    """Find where ``x[:, coord]`` crosses ``level`` and the state there.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times (s); need not be uniform.
    x : array_like, shape (n, d) or (n,)
        Trajectory samples; a vector counts as d = 1.
    coord : int
        Column whose crossings define the section (e.g. 0 for θ1).
    level : float
        Section level in the unit of that column (the paper: θ1 = 0.5 rad).
    direction : {'up', 'down', 'both'}
        Keep crossings where the coordinate increases, decreases, or both. A sample exactly on
        the level counts as the end of a crossing.
    method : {'linear', 'cubic'}
        Interpolation between the two samples that bracket a crossing.
        'linear': chord; time and state errors O(h²) for sample step h (≈ h² |x''| / 8).
        'cubic': with ``dxdt``, the cubic Hermite interpolant on the bracket (O(h⁴));
        without, a not-a-knot cubic spline through the 2·3 samples around the crossing
        (O(h⁴) for smooth data, falls back to fewer samples near the ends).
    dxdt : array_like, shape like ``x``, optional
        Time derivatives of ``x`` at the samples, used by ``method='cubic'``.

    Returns
    -------
    PoincareSection
    """
    X = as_series("x", x)
    if X.ndim == 1:
        X = X[:, None]
    tt = as_time(t, X.shape[0])
    d = X.shape[1]
    if isinstance(coord, bool) or not isinstance(coord, int | np.integer) or not 0 <= coord < d:
        raise ParameterError(f"`coord` = {coord!r} must be a column index in [0, {d - 1}]")
    level = as_float("level", level)
    direction = choice("direction", direction, ("up", "down", "both"))
    method = choice("method", method, ("linear", "cubic"))
    D = None
    if dxdt is not None:
        D = as_series("dxdt", dxdt)
        D = D[:, None] if D.ndim == 1 else D
        if D.shape != X.shape:
            raise DataError(f"`dxdt` has shape {D.shape}; expected {X.shape} like `x`")

    s = X[:, coord] - level
    up = (s[:-1] < 0.0) & (s[1:] >= 0.0)
    down = (s[:-1] > 0.0) & (s[1:] <= 0.0)
    keep = {"up": up, "down": down, "both": up | down}[direction]
    idx = np.flatnonzero(keep)
    upward = up[idx]

    # Linear estimate, also the starting bracket for the cubic refinement.
    frac = s[idx] / (s[idx] - s[idx + 1])
    h = tt[idx + 1] - tt[idx]
    times = tt[idx] + frac * h
    points = X[idx] + frac[:, None] * (X[idx + 1] - X[idx])
    if method == "cubic":
        for m, i in enumerate(idx):
            times[m], points[m] = _cubic_crossing(tt, X, D, int(i), coord, level, times[m])
        points[:, coord] = level
    return PoincareSection(
        times=times,
        points=points,
        upward=upward,
        coord=coord,
        level=level,
        direction=direction,
        method=method,
    )


def _cubic_crossing(
    t: np.ndarray,
    X: np.ndarray,
    D: np.ndarray | None,
    i: int,
    coord: int,
    level: float,
    t_lin: float,
) -> tuple[float, np.ndarray]:
    """Refine the crossing in [t[i], t[i+1]] with a local cubic; return (time, state)."""
    if D is not None:
        knots = t[i : i + 2]
        spline = CubicHermiteSpline(knots, X[i : i + 2], D[i : i + 2], axis=0)
        comp = CubicHermiteSpline(knots, X[i : i + 2, coord], D[i : i + 2, coord])
    else:
        lo = max(0, i - _SPLINE_HALF_WIDTH + 1)
        hi = min(t.shape[0], i + _SPLINE_HALF_WIDTH + 1)
        if hi - lo < 4:
            return t_lin, X[i] + (t_lin - t[i]) / (t[i + 1] - t[i]) * (X[i + 1] - X[i])
        spline = CubicSpline(t[lo:hi], X[lo:hi], axis=0, bc_type="not-a-knot")
        comp = CubicSpline(t[lo:hi], X[lo:hi, coord], bc_type="not-a-knot")
    roots = comp.solve(level, extrapolate=False)
    roots = roots[(roots >= t[i]) & (roots <= t[i + 1])]
    tc = float(roots[np.argmin(np.abs(roots - t_lin))]) if roots.size else t_lin
    return tc, np.asarray(spline(tc), dtype=float)
