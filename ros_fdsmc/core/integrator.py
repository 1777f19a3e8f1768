"""Fixed-step RK4 for the robot over one control period with a held torque.

The torque that reaches the joints is piecewise constant: the commanded torque is a sample of
a digital controller, held over one control period ``h`` (zero-order hold), and the dead time
``L = d h`` shifts whole samples (see :mod:`ros_fdsmc.core.delay`). Within one period the
right-hand side is therefore smooth and RK4 with ``substeps`` equal steps of ``h / substeps`` is
fourth order in the step size; no interpolation of the torque history is needed, and the graph
(one torque message per period) computes exactly the same thing.
"""

from __future__ import annotations

import math
from types import ModuleType

from ros_fdsmc.core.robot import Num, acceleration

State = tuple[Num, Num, Num, Num]  #: (theta1, theta2, dtheta1, dtheta2), rad and rad/s


def rk4_period(x: State, tau1: Num, tau2: Num, coeffs: tuple, h: float, substeps: int = 1,
               xp: ModuleType = math) -> State:
    """Advance the robot state by one control period with the torque held constant.

    Parameters
    ----------
    x : tuple of 4 floats or arrays
        ``(theta1, theta2, dtheta1, dtheta2)`` at the start of the period (rad, rad/s).
    tau1, tau2 : float or array
        Torque at the joints over the period (N*m).
    coeffs : tuple
        ``RobotParams.coeffs``.
    h : float
        Control period (s).
    substeps : int
        RK4 steps per period.
    xp : module
        ``math`` for floats, ``numpy`` for arrays.

    Returns
    -------
    tuple
        The state at the end of the period; all NaN if the state overflowed (a run that blew
        up stays visibly blown up instead of raising).
    """
    try:
        return _rk4(x, tau1, tau2, coeffs, h, substeps, xp)
    except (ValueError, OverflowError):  # math.cos(inf): the state has blown up
        nan = float("nan")
        return nan, nan, nan, nan


def _rk4(x: State, tau1: Num, tau2: Num, coeffs: tuple, h: float, substeps: int,
         xp: ModuleType) -> State:
    a, b, u, v = x
    k = h / substeps
    k2 = 0.5 * k
    k6 = k / 6.0
    for _ in range(substeps):
        p1, q1 = acceleration(b, u, v, tau1, tau2, coeffs, xp)
        u2, v2 = u + k2 * p1, v + k2 * q1
        p2, q2 = acceleration(b + k2 * v, u2, v2, tau1, tau2, coeffs, xp)
        u3, v3 = u + k2 * p2, v + k2 * q2
        p3, q3 = acceleration(b + k2 * v2, u3, v3, tau1, tau2, coeffs, xp)
        u4, v4 = u + k * p3, v + k * q3
        p4, q4 = acceleration(b + k * v3, u4, v4, tau1, tau2, coeffs, xp)
        a = a + k6 * (u + 2.0 * u2 + 2.0 * u3 + u4)
        b = b + k6 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        u = u + k6 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
        v = v + k6 * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
    return a, b, u, v
