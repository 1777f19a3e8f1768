"""Batch differintegrals of a whole uniformly sampled series.

The convolution sums are evaluated exactly (up to rounding) with an FFT convolution over the
full history from t = 0 — no short-memory truncation.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from ros_fdsmc.errors import DataError
from ros_fdsmc.fractional.schemes import (
    check_dt,
    check_kind,
    check_q,
    start_coefficients,
    start_slope,
    three_point,
)
from ros_fdsmc.fractional.weights import bdf2_weights, gl_weights


def _as_series(f: object) -> tuple[np.ndarray, bool]:
    arr = np.asarray(f, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[0] == 0:
        raise DataError(
            f"`f` must have shape (n,) or (n, channels) with n >= 1, got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise DataError("`f` holds non-finite samples (nan or inf)")
    vector = arr.ndim == 1
    return (arr[:, None] if vector else arr), vector


def _convolve(weights: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``out[n] = sum_k weights[k] f[n-k]``, n = 0..len(f)-1, along axis 0."""
    n = f.shape[0]
    if n <= 64:
        out = np.empty_like(f)
        for i in range(n):
            out[i] = weights[i::-1] @ f[: i + 1]
        return out
    return signal.fftconvolve(weights[:, None], f, axes=0)[:n]


def differintegral(f: object, q: float, dt: float, kind: str = "rl") -> np.ndarray:
    """Return the differintegral ``D^q f`` of order ``q`` at every sample.

    Parameters
    ----------
    f : array_like, shape (n,) or (n, channels)
        Samples ``f[i] = f(i * dt)``, i = 0..n-1, along axis 0 (lower terminal t = 0).
    q : float
        Order in the open interval (-2, 2): q > 0 differentiates, q < 0 integrates, q = 0 is
        the identity; whole orders are allowed (see :mod:`~ros_fdsmc.fractional.schemes`).
    dt : float
        Sample period (s), > 0.
    kind : {'rl', 'caputo', 'gl'}
        Scheme: ``'gl'`` Grünwald–Letnikov (order 1), ``'rl'`` Riemann–Liouville by corrected
        fractional BDF2 (order 2), ``'caputo'`` Caputo by corrected fractional BDF2 (order 2;
        for 1 < q < 2 with a three-point estimate of f'(0), sample 1 set to 0).

    Returns
    -------
    numpy.ndarray, same shape as ``f``
        ``D^q f`` in units of ``f`` per s**q.

    Raises
    ------
    ParameterError
        ``q`` outside (-2, 2), ``dt`` <= 0 or not finite, unknown ``kind``.
    DataError
        ``f`` of the wrong shape, empty, or holding nan/inf.

    References
    ----------
    C. Lubich, "Discretized fractional calculus", SIAM J. Math. Anal. 17 (1986) 704–719.
    I. Podlubny, *Fractional Differential Equations*, Academic Press 1999, §2.2, §7.2.
    """
    q = check_q(q)
    dt = check_dt(dt)
    kind = check_kind(kind)
    arr, vector = _as_series(f)
    out = _differintegral_2d(arr, q, dt, kind)
    return out[:, 0] if vector else out


def _differintegral_2d(f: np.ndarray, q: float, dt: float, kind: str) -> np.ndarray:
    n = f.shape[0]
    if q == 0.0:
        return f.copy()
    scale = dt**-q
    if kind == "gl":
        return scale * _convolve(gl_weights(q, n), f)
    omega = bdf2_weights(q, n)
    f0 = f[0]
    s = start_slope(f, dt, three_point(q, kind))
    t = dt * np.arange(n, dtype=float)
    a = f - f0 - s * t[:, None]
    out = scale * _convolve(omega, a)
    a0, a1 = start_coefficients(q, kind)
    tt = t[1:, None]
    out[1:] += a0 * f0 * tt**-q + a1 * s * tt ** (1.0 - q)
    out[0] = _first_sample(q, kind, scale * omega[0], f0)
    if n > 1 and three_point(q, kind):
        out[1] = 0.0  # what the causal (streaming) operator gives before f[2] is known
    return out


def _first_sample(q: float, kind: str, scaled_omega0: float, f0: np.ndarray) -> np.ndarray:
    """Value at t = 0 (see :mod:`~ros_fdsmc.fractional.schemes`)."""
    if q < 0.0:
        return np.zeros_like(f0)
    if kind == "rl":
        return scaled_omega0 * f0
    return np.zeros_like(f0)
