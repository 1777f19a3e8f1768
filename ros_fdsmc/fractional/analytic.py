"""Closed forms of differintegrals (lower terminal 0), used as test references.

References
----------
I. Podlubny, *Fractional Differential Equations*, Academic Press 1999: power function §2.3.7
(eq. 2.117), exponential via the Mittag-Leffler function §1.2 and §2.3.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special


def power_rl(t: np.ndarray, p: float, q: float) -> np.ndarray:
    """Riemann–Liouville ``D^q t**p = Γ(p+1) / Γ(p+1-q) * t**(p-q)`` (p > -1, t > 0)."""
    t = np.asarray(t, dtype=float)
    return math.gamma(p + 1.0) * special.rgamma(p + 1.0 - q) * t ** (p - q)


def exp_differintegral(t: np.ndarray, q: float, a: float = 1.0, kind: str = "rl") -> np.ndarray:
    """``D^q exp(a t)`` by its power series ``sum_k a**k t**(k-q) / Γ(k+1-q)`` (t > 0).

    This is ``t**-q E_{1,1-q}(a t)`` (two-parameter Mittag-Leffler function). For
    ``kind='caputo'`` and q > 0 the terms ``k < ceil(q)`` (the Taylor polynomial of the initial
    values) are left out. The series is summed to 80 terms (converged for ``|a t| <= 10``).
    """
    t = np.asarray(t, dtype=float)
    k0 = math.ceil(q) if (kind == "caputo" and q > 0) else 0
    k = np.arange(k0, 80, dtype=float)
    # a**k t**(k-q) / Γ(k+1-q), in logs for large k: coefficient a**k / Γ(k+1-q)
    coef = a**k * special.rgamma(k + 1.0 - q)
    return (coef * t[..., None] ** (k - q)).sum(axis=-1)
