"""Chaotic reference systems with published Lyapunov exponents, for tests and benchmarks.

Largest exponents (Sprott 2003, *Chaos and Time-Series Analysis*, Oxford, Appendix A):
Lorenz (σ = 10, ρ = 28, β = 8/3) 0.9056 per unit time; Hénon (a = 1.4, b = 0.3) 0.4192 per
iteration; logistic map r = 4: ln 2 = 0.6931 per iteration (exact).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ros_fdsmc.core.validate import positive, positive_int

LORENZ_EXPONENT = 0.9056
HENON_EXPONENT = 0.4192
LOGISTIC_EXPONENT = float(np.log(2.0))


def lorenz_rhs(t: float, s: np.ndarray) -> np.ndarray:
    """Lorenz vector field (σ = 10, ρ = 28, β = 8/3); ``s`` shape (3,) or (3, m)."""
    x, y, z = s
    return np.array([10.0 * (y - x), x * (28.0 - z) - y, x * y - (8.0 / 3.0) * z])


def lorenz_series(
    n: int, dt: float = 0.01, *, transient: float = 10.0, rtol: float = 1e-10
) -> np.ndarray:
    """Trajectory of the Lorenz system sampled every ``dt``, after a ``transient``.

    Integrated with scipy's DOP853 at ``rtol`` (atol = rtol) from (1, 1, 1).

    Returns
    -------
    ndarray, shape (n, 3)
        Columns x, y, z.
    """
    n = positive_int("n", n)
    dt = positive("dt", dt)
    t_eval = transient + np.arange(n) * dt
    sol = solve_ivp(
        lorenz_rhs,
        (0.0, float(t_eval[-1])),
        [1.0, 1.0, 1.0],
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=rtol,
    )
    return sol.y.T.copy()


def lorenz_rk4_step(h: float):
    """Batched classic RK4 step of the Lorenz system: ``step(X)``, X shape (m, 3)."""
    h = positive("h", h)

    def f(X: np.ndarray) -> np.ndarray:
        return lorenz_rhs(0.0, X.T).T

    def step(X: np.ndarray) -> np.ndarray:
        k1 = f(X)
        k2 = f(X + 0.5 * h * k1)
        k3 = f(X + 0.5 * h * k2)
        k4 = f(X + h * k3)
        return X + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    return step


def henon_step(X: np.ndarray) -> np.ndarray:
    """Hénon map (a = 1.4, b = 0.3) on shape (2,) or a batch (m, 2)."""
    x, y = X[..., 0], X[..., 1]
    return np.stack([1.0 - 1.4 * x * x + y, 0.3 * x], axis=-1)


def logistic_step(x: np.ndarray) -> np.ndarray:
    """Logistic map r = 4 on any shape."""
    return 4.0 * x * (1.0 - x)


def henon_series(n: int, *, transient: int = 100) -> np.ndarray:
    """x coordinate of the Hénon map from (0.1, 0.1), shape (n,)."""
    n = positive_int("n", n)
    out = np.empty(n)
    x, y = 0.1, 0.1
    for k in range(n + transient):
        x, y = 1.0 - 1.4 * x * x + y, 0.3 * x
        if k >= transient:
            out[k - transient] = x
    return out


def logistic_series(n: int, *, x0: float = 0.3, transient: int = 100) -> np.ndarray:
    """Logistic map r = 4 from ``x0``, shape (n,)."""
    n = positive_int("n", n)
    out = np.empty(n)
    x = float(x0)
    for k in range(n + transient):
        x = 4.0 * x * (1.0 - x)
        if k >= transient:
            out[k - transient] = x
    return out
