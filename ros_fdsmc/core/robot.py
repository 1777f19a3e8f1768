"""Two-link planar pneumatic robot of the paper (Eq. 17-22).

The model is ``M(theta) ddtheta + H(theta, dtheta) + D dtheta = tau(t - L)`` with

    M = [[J1 + J2 + 2 beta cos th2, J2 + beta cos th2],
         [J2 + beta cos th2,        J2              ]]                      (Eq. 19)
    H = [-beta (2 dth1 dth2 + dth2^2) sin th2,  beta dth1^2 sin th2]        (Eq. 20)
    J1 = I1 + (m1 + 4 m2) l1^2, J2 = I2 + m2 l2^2, beta = 2 m2 l1 l2,
    I_i = m_i l_i^2 / 3                                                      (Eq. 22)

Link ``i`` is ``2 l_i`` long with its centre of mass at ``l_i``; there is no gravity (the arm
moves in a horizontal plane), so the kinetic energy ``E = dtheta' M dtheta / 2`` is the whole
energy and ``dE/dt = dtheta' (tau - D dtheta)``.

Every function works on Python floats *and* on numpy arrays of any common shape (a batch of
robots): pass ``xp=math`` for floats (fast, used by the simulators and nodes) or ``xp=numpy`` for
arrays. The 2x2 systems are solved in closed form, so both paths compute the same expression.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

from ros_fdsmc.core.validate import positive

Num = Any  #: a float or a numpy array (broadcastable)


@dataclass(frozen=True)
class RobotParams:
    """Physical parameters of one two-link robot (Eq. 22).

    Parameters
    ----------
    l1, l2 : float
        Half lengths of links 1 and 2 (m); a link is ``2 l_i`` long.
    m1, m2 : float
        Link masses (kg).
    D1, D2 : float
        Viscous friction of joints 1 and 2 (N*m*s/rad).
    """

    l1: float = 0.25
    l2: float = 0.25
    m1: float = 1.0
    m2: float = 1.0
    D1: float = 0.5
    D2: float = 0.5
    J1: float = field(init=False, repr=False)
    J2: float = field(init=False, repr=False)
    beta: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("l1", "l2", "m1", "m2", "D1", "D2"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        I1 = self.m1 * self.l1**2 / 3.0  # Eq. 22
        I2 = self.m2 * self.l2**2 / 3.0
        object.__setattr__(self, "J1", I1 + (self.m1 + 4.0 * self.m2) * self.l1**2)
        object.__setattr__(self, "J2", I2 + self.m2 * self.l2**2)
        object.__setattr__(self, "beta", 2.0 * self.m2 * self.l1 * self.l2)

    @property
    def coeffs(self) -> tuple[float, float, float, float, float]:
        """``(J1, J2, beta, D1, D2)``, the only numbers the dynamics use."""
        return (self.J1, self.J2, self.beta, self.D1, self.D2)

    def as_dict(self) -> dict[str, float]:
        """The six defining parameters as a plain dict."""
        return {k: getattr(self, k) for k in ("l1", "l2", "m1", "m2", "D1", "D2")}


#: The paper's nominal robot (Eq. 22): l1 = l2 = 0.25 m, m1 = m2 = 1 kg, D1 = D2 = 0.5 N*m*s.
NOMINAL = RobotParams()
#: The paper's uncertain slave (Eq. 26): l1 = l2 = 0.15 m, m1 = 0.7 kg, m2 = 0.4 kg.
UNCERTAIN = RobotParams(l1=0.15, l2=0.15, m1=0.7, m2=0.4)
PRESETS = {"nominal": NOMINAL, "uncertain": UNCERTAIN}


def mass_matrix(th2: Num, coeffs: tuple, xp: ModuleType = math) -> tuple[Num, Num, Num]:
    """Inertia matrix ``M(theta)`` (Eq. 19) as ``(M11, M12, M22)`` (kg*m^2); ``M21 = M12``."""
    J1, J2, beta = coeffs[0], coeffs[1], coeffs[2]
    c = xp.cos(th2)
    return J1 + J2 + 2.0 * beta * c, J2 + beta * c, J2


def bias_torque(th2: Num, dth1: Num, dth2: Num, coeffs: tuple, xp: ModuleType = math):
    """``h = H(theta, dtheta) + D dtheta`` (Eq. 20-21) as ``(h1, h2)`` (N*m)."""
    beta, D1, D2 = coeffs[2], coeffs[3], coeffs[4]
    s = xp.sin(th2)
    return (-beta * (2.0 * dth1 * dth2 + dth2 * dth2) * s + D1 * dth1,
            beta * dth1 * dth1 * s + D2 * dth2)


def acceleration(th2: Num, dth1: Num, dth2: Num, tau1: Num, tau2: Num, coeffs: tuple,
                 xp: ModuleType = math) -> tuple[Num, Num]:
    """Joint accelerations ``M^-1 (tau - H - D dtheta)`` (rad/s^2), Eq. 17.

    ``theta1`` does not enter the dynamics, so it is not an argument.
    """
    J1, J2, beta, D1, D2 = coeffs
    c = xp.cos(th2)
    s = xp.sin(th2)
    M11 = J1 + J2 + 2.0 * beta * c
    M12 = J2 + beta * c
    r1 = tau1 + beta * (2.0 * dth1 * dth2 + dth2 * dth2) * s - D1 * dth1
    r2 = tau2 - beta * dth1 * dth1 * s - D2 * dth2
    det = M11 * J2 - M12 * M12
    return (J2 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det


def mass_matrix_rate(th2: Num, dth2: Num, coeffs: tuple, xp: ModuleType = math):
    """``dM/dt`` as ``(dM11, dM12, dM22)`` (kg*m^2/s)."""
    beta = coeffs[2]
    d = -beta * xp.sin(th2) * dth2
    return 2.0 * d, d, 0.0 * d


def bias_torque_rate(th2: Num, dth1: Num, dth2: Num, ddth1: Num, ddth2: Num, coeffs: tuple,
                     xp: ModuleType = math):
    """``dh/dt`` for ``h = H + D dtheta`` as ``(dh1, dh2)`` (N*m/s)."""
    beta, D1, D2 = coeffs[2], coeffs[3], coeffs[4]
    s = xp.sin(th2)
    c = xp.cos(th2)
    q = 2.0 * dth1 * dth2 + dth2 * dth2
    dq = 2.0 * (ddth1 * dth2 + dth1 * ddth2 + dth2 * ddth2)
    dh1 = -beta * (dq * s + q * c * dth2) + D1 * ddth1
    dh2 = beta * (2.0 * dth1 * ddth1 * s + dth1 * dth1 * c * dth2) + D2 * ddth2
    return dh1, dh2


def kinetic_energy(th2: Num, dth1: Num, dth2: Num, coeffs: tuple, xp: ModuleType = math) -> Num:
    """Kinetic energy ``dtheta' M dtheta / 2`` (J), the arm's whole energy (no gravity)."""
    M11, M12, M22 = mass_matrix(th2, coeffs, xp)
    return 0.5 * (M11 * dth1 * dth1 + 2.0 * M12 * dth1 * dth2 + M22 * dth2 * dth2)


def forward_kinematics(th1: Num, th2: Num, params: RobotParams, xp: ModuleType = math):
    """End-effector position ``(x, y)`` (m); link ``i`` is ``2 l_i`` long."""
    a1, a2 = 2.0 * params.l1, 2.0 * params.l2
    return (a1 * xp.cos(th1) + a2 * xp.cos(th1 + th2),
            a1 * xp.sin(th1) + a2 * xp.sin(th1 + th2))
