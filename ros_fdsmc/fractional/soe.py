"""Sum-of-exponentials approximation of the tail of the Grünwald–Letnikov weights.

For ``0 < q < 1`` and ``k > q`` the weights of ``(1 - z)**q`` are a Laplace transform (a moment
sequence in ``x = exp(-s)``):

.. math::

    w_k = -\\frac{\\sin \\pi q}{\\pi} \\int_0^1 x^{k-1-q} (1-x)^q \\, dx
        = -\\frac{\\sin \\pi q}{\\pi} \\int_0^\\infty e^{-(k-q)s} (1-e^{-s})^q \\, ds ,

which follows from ``w_k = Γ(k-q) / (Γ(-q) Γ(k+1))`` and the Beta integral. With
``s = exp(u)`` the integrand is analytic in the strip ``|Im u| < π/2`` and decays exponentially
for ``u → -∞`` (like ``exp((1+q)u)``) and double-exponentially for ``u → +∞``, so the trapezoidal
rule in ``u`` converges geometrically in the number of nodes (Trefethen & Weideman 2014). For
the weights ``k >= n0`` up to a maximum history ``N`` this gives

.. math::  w_{n_0 + j} \\approx \\sum_i c_i x_i^j ,\\qquad x_i = e^{-s_i},\\ j = 0 \\ldots N

with a number of terms that grows like ``log N`` (nodes from ``u_min = -log N + log(ε)/(1+q)``
to ``u_max = log(45 / n0)`` at step ``h = 0.25``). Each term is a one-pole recursive filter
``y_i ← x_i y_i + g`` — the fast convolution of Lubich & Schädle (2002) and Jiang et al. (2017),
written for the discrete Grünwald–Letnikov kernel.

Accuracy, measured against the weights in extended precision for q in {0.01, 0.5, 0.99},
n0 = 64, N = 1e8: max relative error of the quadrature ≤ 7e-13 over k in [n0, N]. Holding
``x_i`` in double adds a relative error ≤ k * 1.1e-16 to the k-th weight, which is harmless
because the weights decay like ``k**(-1-q)``. Beyond ``N`` samples the relative error grows
slowly, like ``(k / N)**(1+q) * 1e-16``.

References
----------
C. Lubich, A. Schädle, "Fast convolution for nonreflecting boundary conditions",
SIAM J. Sci. Comput. 24 (2002) 161–182.
S. Jiang, J. Zhang, Q. Zhang, Z. Zhang, "Fast evaluation of the Caputo fractional derivative
and its applications to fractional diffusion equations", Commun. Comput. Phys. 21 (2017) 650–678.
L. N. Trefethen, J. A. C. Weideman, "The exponentially convergent trapezoidal rule",
SIAM Review 56 (2014) 385–458.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ros_fdsmc.core.validate import in_open_interval, positive_int

#: Trapezoidal step in u = log s; 0.25 reaches the 1e-12 level (0.3 gives ~3e-12, 0.35 ~2e-10).
STEP = 0.25
#: Target relative size of the truncated lower tail.
TAIL = 1e-16
#: n0 * exp(u_max): the upper tail is below exp(-45) relative.
UPPER = 45.0


@dataclass(frozen=True)
class ExponentialSum:
    """``w[n0 + j] ≈ sum_i coef[i] * pole[i]**j`` for ``0 <= j <= max_history``.

    Attributes
    ----------
    q : float
        Order, in (0, 1).
    n0 : int
        First weight index represented (the near field holds ``w_0 .. w_{n0-1}``).
    max_history : int
        Largest ``j`` the accuracy statement covers (samples).
    rate : numpy.ndarray, shape (J,)
        ``s_i`` > 0, the decay rate per sample of term i.
    pole : numpy.ndarray, shape (J,)
        ``x_i = exp(-s_i)`` in (0, 1), rounded to double (relative error of ``x_i**k`` up to
        ``k * 1.1e-16``).
    coef : numpy.ndarray, shape (J,)
        ``c_i`` (all of one sign: the sign of ``-sin(πq)``).
    """

    q: float
    n0: int
    max_history: int
    rate: np.ndarray
    pole: np.ndarray
    coef: np.ndarray

    def __call__(self, j: np.ndarray) -> np.ndarray:
        """Evaluate the approximation of ``w[n0 + j]`` from the exact rates (shape of ``j``)."""
        j = np.asarray(j, dtype=float)
        return np.exp(-np.multiply.outer(j, self.rate)) @ self.coef


def gl_tail_exponentials(q: float, n0: int, max_history: int = 10**8) -> ExponentialSum:
    """Build the exponential sum of the Grünwald–Letnikov weights ``w_k``, ``k >= n0``.

    Parameters
    ----------
    q : float
        Order, in the open interval (0, 1).
    n0 : int
        First index represented, >= 1.
    max_history : int
        Number of samples of history the accuracy is sized for.

    Returns
    -------
    ExponentialSum
    """
    q = in_open_interval("q", q, 0, 1)
    n0 = positive_int("n0", n0)
    max_history = positive_int("max_history", max_history)
    u_min = -math.log(max_history) + math.log(TAIL) / (1.0 + q)
    u_max = math.log(UPPER / n0)
    u = np.arange(u_min, u_max + STEP, STEP)
    s = np.exp(u)
    # w_{n0+j} = -(sin πq/π) ∫ e^{-js} [e^{-(n0-q)s} (1-e^{-s})^q] s du
    coef = -(math.sin(math.pi * q) / math.pi) * STEP * s * np.exp(-(n0 - q) * s)
    coef *= (-np.expm1(-s)) ** q
    return ExponentialSum(q=q, n0=n0, max_history=max_history, rate=s, pole=np.exp(-s), coef=coef)
