"""Convolution weights of the discrete differintegrals.

Both schemes are convolution quadratures (Lubich 1986): the value at sample ``n`` is
``dt**-q * sum_k omega_k * f[n - k]`` where ``omega_k`` are the power-series coefficients of a
generating function ``omega(z)``:

* Grünwald–Letnikov: ``omega(z) = (1 - z)**q`` (first order);
* Lubich's fractional BDF2: ``omega(z) = (3/2 - 2 z + z**2 / 2)**q
  = (3/2)**q * (1 - z/3)**q * (1 - z)**q`` (second order for functions vanishing to first order
  at t = 0; the schemes in :mod:`~ros_fdsmc.fractional.series` add exact starting terms).

References
----------
C. Lubich, "Discretized fractional calculus", SIAM J. Math. Anal. 17 (1986) 704–719.
I. Podlubny, *Fractional Differential Equations*, Academic Press 1999, §7.2.
"""

from __future__ import annotations

import numpy as np

#: Length of the finite impulse response used for ``(1 - z/3)**q``. Its coefficients decay like
#: ``3**-k * k**(-q-1)``; beyond 40 terms they are below 1e-17 for every q in (-2, 2), i.e. below
#: double rounding, so the truncation is exact in floating point.
BDF2_FACTOR_LENGTH = 40


def gl_weights(q: float, n: int) -> np.ndarray:
    """Return the first ``n`` Grünwald–Letnikov weights, the coefficients of ``(1 - z)**q``.

    Parameters
    ----------
    q : float
        Order of the differintegral (any real number).
    n : int
        Number of weights, >= 0.

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``w_0 = 1``, ``w_k = w_{k-1} * (1 - (q + 1) / k)``: ``w_k = (-1)**k * binom(q, k)``.
        For a whole number ``q >= 0`` the sequence ends in exact zeros.
    """
    w = np.empty(n)
    if n == 0:
        return w
    w[0] = 1.0
    if n > 1:
        k = np.arange(1, n, dtype=float)
        w[1:] = np.cumprod(1.0 - (q + 1.0) / k)
    return w


def bdf2_factor(q: float) -> np.ndarray:
    """Return the coefficients of ``(1 - z/3)**q``, truncated at :data:`BDF2_FACTOR_LENGTH`.

    Parameters
    ----------
    q : float
        Order of the differintegral.

    Returns
    -------
    numpy.ndarray, shape (BDF2_FACTOR_LENGTH,)
    """
    k = np.arange(BDF2_FACTOR_LENGTH, dtype=float)
    return gl_weights(q, BDF2_FACTOR_LENGTH) * 3.0**-k


def bdf2_weights(q: float, n: int) -> np.ndarray:
    """Return the first ``n`` weights of Lubich's fractional BDF2, ``(3/2 - 2z + z**2/2)**q``.

    Parameters
    ----------
    q : float
        Order of the differintegral.
    n : int
        Number of weights, >= 0.

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``(3/2)**q * conv(gl_weights(q, n), bdf2_factor(q))[:n]``.
    """
    if n == 0:
        return np.empty(0)
    w = np.convolve(gl_weights(q, n), bdf2_factor(q))[:n]
    return 1.5**q * w
