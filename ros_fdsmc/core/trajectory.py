"""Desired joint trajectory and the robots' own PD law (Fig. 1b of the paper)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ros_fdsmc.core.validate import as_float, non_negative, positive


@dataclass(frozen=True)
class ReferenceTrajectory:
    """``theta_d(t) = A sin(omega t)`` for both joints (rad).

    Parameters
    ----------
    amplitude : float
        ``A`` (rad); the paper's pi/4.
    omega : float
        ``omega`` (rad/s); the paper's 0.5 pi, a period of 4 s.
    """

    amplitude: float = math.pi / 4.0
    omega: float = 0.5 * math.pi

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", as_float("reference_amplitude", self.amplitude))
        object.__setattr__(self, "omega", positive("reference_omega", self.omega))

    @property
    def period(self) -> float:
        """Period of the reference (s)."""
        return 2.0 * math.pi / self.omega

    def at(self, t: float) -> tuple[float, float, float]:
        """``(theta_d, dtheta_d, ddtheta_d)`` at time ``t`` (rad, rad/s, rad/s^2)."""
        A, w = self.amplitude, self.omega
        s, c = math.sin(w * t), math.cos(w * t)
        return A * s, A * w * c, -A * w * w * s


@dataclass(frozen=True)
class PDGains:
    """PD gains ``K_p + K_d s`` (N*m/rad, N*m*s/rad); the paper's K_p = K_d = 4."""

    K_p: float = 4.0
    K_d: float = 4.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "K_p", non_negative("K_p", self.K_p))
        object.__setattr__(self, "K_d", non_negative("K_d", self.K_d))


def pd_torque(t: float, x: tuple[float, float, float, float], ref: ReferenceTrajectory,
              gains: PDGains) -> tuple[float, float]:
    """PD torque ``K_p (theta_d - theta) + K_d (dtheta_d - dtheta)`` (N*m) at time ``t``.

    ``x`` is ``(theta1, theta2, dtheta1, dtheta2)``.
    """
    qd, dqd, _ = ref.at(t)
    kp, kd = gains.K_p, gains.K_d
    return (kp * (qd - x[0]) + kd * (dqd - x[2]),
            kp * (qd - x[1]) + kd * (dqd - x[3]))
