"""Linear parametrisation of the two-link model (Eq. 17-22) in its five base parameters.

The dynamics ``M(theta) ddtheta + H(theta, dtheta) + D dtheta = tau`` are linear in
``pi = (J1, J2, beta, D1, D2)`` (:attr:`RobotParams.coeffs`)::

    M ddtheta + H + D dtheta = Y(theta, dtheta, ddtheta) pi

    Y = [[a1, a1 + a2, c (2 a1 + a2) - s (2 v1 v2 + v2^2), v1, 0 ],
         [0,  a1 + a2, c a1 + s v1^2,                       0,  v2]]

with ``c = cos th2``, ``s = sin th2``, ``v = dtheta``, ``a = ddtheta``.

For identification without differentiating the velocity the same equation is written as the
time derivative of a momentum-like term plus a velocity term, ``Y pi = d/dt (W pi) + N pi``::

    W = [[v1, v1 + v2, c (2 v1 + v2), 0, 0],        N = [[0, 0, 0,                 v1, 0 ],
         [0,  v1 + v2, c v1,          0, 0]]             [0, 0, s v1 (v1 + v2),  0,  v2]]

(``W pi = M dtheta``, the generalised momentum). Integrated over one control period with the
torque held (zero-order hold), ``W(x_{k+1}) pi - W(x_k) pi + int N pi dt = h tau_k``: exact
in ``W`` and in the friction terms (``int dtheta dt`` is the change of ``theta``), the one
Coriolis term of ``N`` by the trapezoidal rule (error ``O(h^3)`` per period).

Every function takes Python floats or numpy arrays (any common shape); rows are returned as
tuples of five entries each.
"""

from __future__ import annotations

import math
from types import ModuleType

from ros_fdsmc.core.robot import Num, RobotParams

#: Names of the base parameters, in the order of :func:`base_parameters`.
BASE_NAMES = ("J1", "J2", "beta", "D1", "D2")

Row = tuple[Num, Num, Num, Num, Num]


def base_parameters(params: RobotParams) -> tuple[float, float, float, float, float]:
    """``pi = (J1, J2, beta, D1, D2)`` of a robot (kg*m^2, kg*m^2, kg*m^2, N*m*s, N*m*s)."""
    return params.coeffs


def regressor(th2: Num, dth1: Num, dth2: Num, ddth1: Num, ddth2: Num,
              xp: ModuleType = math) -> tuple[Row, Row]:
    """``Y(theta, dtheta, ddtheta)``, shape (2, 5) of floats or arrays, with ``Y pi`` equal to
    ``M ddtheta + H + D dtheta`` (N*m).

    ``theta1`` does not enter the dynamics, so it is not an argument.
    """
    c, s = xp.cos(th2), xp.sin(th2)
    z = 0.0 * dth1
    a12 = ddth1 + ddth2
    row1 = (ddth1 + z, a12, c * (2.0 * ddth1 + ddth2) - s * (2.0 * dth1 * dth2 + dth2 * dth2),
            dth1 + z, z)
    row2 = (z, a12, c * ddth1 + s * dth1 * dth1, z, dth2 + z)
    return row1, row2


def momentum_regressor(th2: Num, dth1: Num, dth2: Num, xp: ModuleType = math
                       ) -> tuple[Row, Row]:
    """``W(theta, dtheta)``, shape (2, 5): ``W pi = M(theta) dtheta`` (N*m*s)."""
    c = xp.cos(th2)
    z = 0.0 * dth1
    v12 = dth1 + dth2
    return ((dth1 + z, v12, c * (2.0 * dth1 + dth2), z, z),
            (z, v12, c * dth1, z, z))


def velocity_regressor(th2: Num, dth1: Num, dth2: Num, xp: ModuleType = math
                       ) -> tuple[Row, Row]:
    """``N(theta, dtheta)``, shape (2, 5): ``Y pi = d/dt (W pi) + N pi`` (N*m)."""
    s = xp.sin(th2)
    z = 0.0 * dth1
    return ((z, z, z, dth1 + z, z),
            (z, z, s * dth1 * (dth1 + dth2), z, dth2 + z))


def period_regressor(x0: tuple, x1: tuple, h: float, xp: ModuleType = math
                     ) -> tuple[Row, Row]:
    """Regressor of one control period: ``Phi pi = int_{t_k}^{t_k + h} tau dt`` (N*m*s).

    ``Phi = W(x1) - W(x0) + int N dt`` for the states ``x0``, ``x1`` =
    ``(theta1, theta2, dtheta1, dtheta2)`` at the period's ends. The friction columns of
    ``int N dt`` are exact (``int dtheta_i dt = theta_i(x1) - theta_i(x0)``); the one
    remaining term, ``int sin th2 dth1 (dth1 + dth2) dt`` (beta, row 2), uses the trapezoidal
    rule (error ``O(h^3)``). With the torque held over the period the right-hand side is
    ``h tau_k``.
    """
    w0 = momentum_regressor(x0[1], x0[2], x0[3], xp)
    w1 = momentum_regressor(x1[1], x1[2], x1[3], xp)
    q0 = xp.sin(x0[1]) * x0[2] * (x0[2] + x0[3])
    q1 = xp.sin(x1[1]) * x1[2] * (x1[2] + x1[3])
    r1 = tuple(w1[0][j] - w0[0][j] for j in range(5))
    r2 = tuple(w1[1][j] - w0[1][j] for j in range(5))
    z = r1[4]
    return ((r1[0], r1[1], r1[2], x1[0] - x0[0] + z, z),
            (r2[0], r2[1], r2[2] + 0.5 * h * (q0 + q1), z, x1[1] - x0[1] + z))


def apply(rows: tuple[Row, Row], pi: tuple) -> tuple[Num, Num]:
    """``rows @ pi`` for a (2, 5) regressor of floats or arrays."""
    return (sum(r * p for r, p in zip(rows[0], pi, strict=True)),
            sum(r * p for r, p in zip(rows[1], pi, strict=True)))
