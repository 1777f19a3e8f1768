"""The three discrete differintegrals: parameters, validation and exact starting terms.

``kind`` selects the scheme (all on samples ``f[n] = f(n dt)``, lower terminal a = 0):

``'gl'``
    Grünwald–Letnikov: ``D^q f(t_n) ≈ dt**-q * sum_k w_k f[n-k]``, ``w`` the coefficients of
    ``(1 - z)**q``. It approximates the Riemann–Liouville differintegral with error
    ``O(dt)`` at any fixed t > 0 (leading term ``-(q dt / 2) D^{q+1} f``).
``'rl'``
    Riemann–Liouville by Lubich's fractional BDF2 convolution quadrature applied to
    ``f - p``, where ``p(t) = f[0] + s t`` with ``s = (f[1] - f[0]) / dt``, plus the exact
    ``D^q p = f[0] t**-q / Γ(1-q) + s t**(1-q) / Γ(2-q)``. Error ``O(dt**2)`` at fixed t > 0
    for smooth f (Lubich 1986, starting weights of the polynomials 1 and t).
``'caputo'``
    The same with the Caputo differintegral of ``p``: for 0 < q <= 1 only ``s t**(1-q)/Γ(2-q)``,
    for 1 < q < 2 zero (the Caputo derivative of a line vanishes); for q <= 0 Caputo equals
    Riemann–Liouville. For 1 < q < 2 the line must be the Taylor line of f at 0, so ``s`` is
    the second-order three-point estimate ``(-3 f[0] + 4 f[1] - f[2]) / (2 dt)`` of f'(0)
    (the first difference would leave an error ``f''(0) dt / 2 · t**(1-q) / Γ(2-q)``, first
    order); sample 1 is then 0, as the causal operator has only two samples there.
    Error ``O(dt**2)`` for every q.

Whole orders work and are the limits of the fractional formulas: q = 0 is the identity (exactly),
q = 1 the backward difference (GL) or the BDF2 difference (rl, caputo), q = -1 the running sum
``dt * sum f`` (GL) or the BDF2 integrator, q = -2 their double.

Sample 0: for q > 0 the Riemann–Liouville value at t = 0 of a function with f(0) ≠ 0 is
infinite; ``'rl'`` returns the finite convolution value ``dt**-q * omega_0 * f[0]`` there,
``'caputo'`` returns 0, ``'gl'`` returns ``dt**-q * f[0]``.
"""

from __future__ import annotations

import math

import numpy as np

from ros_fdsmc.core.validate import choice, in_open_interval, positive

KINDS = ("gl", "rl", "caputo")
METHODS = ("fast", "direct")


def check_q(q: object) -> float:
    """Return the order ``q`` as a float in (-2, 2), or raise ParameterError."""
    return in_open_interval("q", q, -2, 2)


def check_dt(dt: object) -> float:
    """Return the sample period ``dt`` (s) as a finite float > 0, or raise ParameterError."""
    return positive("dt", dt)


def check_kind(kind: object) -> str:
    """Return ``kind`` if it is one of :data:`KINDS`, or raise ParameterError."""
    return choice("kind", kind, KINDS)


def check_method(method: object) -> str:
    """Return ``method`` if it is one of :data:`METHODS`, or raise ParameterError."""
    return choice("method", method, METHODS)


def order_of_accuracy(q: float, kind: str) -> int:
    """Return the nominal order in ``dt`` of scheme ``kind`` at order ``q`` (fixed t > 0)."""
    q = check_q(q)
    kind = check_kind(kind)
    if kind == "gl":
        return 1
    return 2


def rgamma(x: float) -> float:
    """``1 / Gamma(x)``, zero at the poles ``x = 0, -1, -2, ...`` (as scipy's ``rgamma``)."""
    if x <= 0.0 and x == math.floor(x):
        return 0.0
    return 1.0 / math.gamma(x)


def start_coefficients(q: float, kind: str) -> tuple[float, float]:
    """Return ``(a0, a1)`` with ``D^q [f0 + s t] = a0 f0 t**-q + a1 s t**(1-q)``.

    Parameters
    ----------
    q : float
        Order.
    kind : {'rl', 'caputo'}
        Which differintegral of the starting line is added back.
    """
    a0 = rgamma(1.0 - q)
    a1 = rgamma(2.0 - q)
    if kind == "caputo" and q > 0.0:
        a0 = 0.0
        if q > 1.0:
            a1 = 0.0
    return a0, a1


def split_order(q: float) -> tuple[int, float]:
    """Return ``(m, r)`` with ``q = m + r``, m whole and ``0 <= r < 1``."""
    m = math.floor(q)
    r = q - m
    return m, r


def three_point(q: float, kind: str) -> bool:
    """True if scheme ``kind`` at order ``q`` needs f'(0) to second order (Caputo, 1 < q < 2)."""
    return kind == "caputo" and q > 1.0


def start_slope(f: np.ndarray, dt: float, three: bool) -> np.ndarray:
    """Return the slope ``s`` of the starting line ``f[0] + s t``, units of f per s.

    Parameters
    ----------
    f : numpy.ndarray, shape (n, channels)
        The first samples (only ``f[:3]`` is read).
    dt : float
        Sample period, s.
    three : bool
        Use the three-point estimate ``(-3 f[0] + 4 f[1] - f[2]) / (2 dt)`` of f'(0) (error
        ``O(dt**2)``) when n >= 3; otherwise the first difference ``(f[1] - f[0]) / dt``.

    Returns
    -------
    numpy.ndarray, shape (channels,)
        Zero when n < 2.
    """
    if f.shape[0] < 2:
        return np.zeros_like(f[0])
    if three and f.shape[0] > 2:
        return (-3.0 * f[0] + 4.0 * f[1] - f[2]) / (2.0 * dt)
    return (f[1] - f[0]) / dt
