"""Private validators for the arrays the analysis routines take.

Each raises :class:`~ros_fdsmc.errors.DataError` naming the argument, its shape and what is
expected; the cleaned array is returned as float64.
"""

from __future__ import annotations

import numpy as np

from ros_fdsmc.errors import DataError

#: Relative spread of the sampling steps below which a series counts as uniformly sampled.
UNIFORM_RTOL = 1e-6


def as_series(
    name: str, x: object, *, ndim: tuple[int, ...] = (1, 2), min_len: int = 2
) -> np.ndarray:
    """Return ``x`` as a finite float64 array with ``ndim`` in ``ndim`` and >= ``min_len`` rows."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"`{name}` cannot be read as an array of numbers") from None
    if arr.ndim not in ndim:
        raise DataError(f"`{name}` has shape {arr.shape}; expected {ndim} dimension(s)")
    if arr.shape[0] < min_len:
        raise DataError(f"`{name}` has {arr.shape[0]} samples; at least {min_len} are needed")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise DataError(f"`{name}` holds {bad} non-finite value(s) (NaN or inf)")
    return arr


def as_time(t: object, n: int) -> np.ndarray:
    """Return ``t`` as a strictly increasing float64 vector of length ``n`` (s)."""
    arr = as_series("t", t, ndim=(1,))
    if arr.shape[0] != n:
        raise DataError(f"`t` has {arr.shape[0]} samples but the data has {n}")
    if np.any(np.diff(arr) <= 0.0):
        raise DataError("`t` must be strictly increasing")
    return arr


def uniform_step(t: np.ndarray) -> float:
    """Return the sampling step of ``t`` (s), or raise if the steps are not uniform."""
    steps = np.diff(t)
    dt = float(np.mean(steps))
    spread = float(np.max(np.abs(steps - dt))) / dt
    if spread > UNIFORM_RTOL:
        raise DataError(
            f"`t` is not uniformly sampled: steps vary by {spread:.3g} of the mean step "
            f"{dt:.6g} s (allowed {UNIFORM_RTOL:g}); resample first"
        )
    return dt
