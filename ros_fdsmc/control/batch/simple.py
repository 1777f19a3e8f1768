"""Batched PD and classic SMC: :mod:`ros_fdsmc.control.pd` and :mod:`ros_fdsmc.control.smc`
for B slaves at once (same arithmetic, numpy arrays of shape (B,))."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ros_fdsmc.control.smc import SMCConfig
from ros_fdsmc.core.robot import NOMINAL, RobotParams, acceleration, bias_torque, mass_matrix
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory, pd_torque
from ros_fdsmc.errors import ParameterError

Sample = tuple  #: (theta1, theta2, dtheta1, dtheta2, effort1, effort2), floats or (B,) arrays


class BatchedPD:
    """The slave's own PD on the reference, for a batch (ignores the master)."""

    def __init__(self, ref: ReferenceTrajectory, gains: PDGains | None = None) -> None:
        self.ref, self.gains = ref, gains or PDGains()

    def step(self, k: int, t: float, master: Sample, slave: Sample
             ) -> tuple[np.ndarray, np.ndarray]:
        """PD torques (N*m), two arrays of shape (B,)."""
        return pd_torque(t, slave[:4], self.ref, self.gains)


class BatchedSMC:
    """Classic SMC for B slaves, each with its own ``c``, ``K``, ``phi`` (shared ``switch``).

    Parameters
    ----------
    configs : sequence of SMCConfig, length B
    model, master_model : RobotParams
        The controller's nominal model of the slave and the master's model.
    """

    def __init__(self, configs: Sequence[SMCConfig], model: RobotParams = NOMINAL,
                 master_model: RobotParams = NOMINAL) -> None:
        switches = {c.switch for c in configs}
        if len(switches) != 1:
            raise ParameterError(f"a batch shares one `switch`; got {sorted(switches)}")
        self.switch = switches.pop()
        self.c = np.array([c.c for c in configs])
        self.K = np.array([c.K for c in configs])
        self.phi = np.array([c.phi for c in configs])
        self.c_hat, self.c_m = model.coeffs, master_model.coeffs

    def step(self, k: int, t: float, m: Sample, s: Sample) -> tuple[np.ndarray, np.ndarray]:
        """Torque commands (N*m), two arrays of shape (B,)."""
        c, K = self.c, self.K
        am = acceleration(m[1], m[2], m[3], m[4], m[5], self.c_m)
        e1, e2 = s[0] - m[0], s[1] - m[1]
        de1, de2 = s[2] - m[2], s[3] - m[3]
        s1, s2 = de1 + c * e1, de2 + c * e2
        if self.switch == "sgn":
            w1, w2 = np.sign(s1), np.sign(s2)
        else:
            w1, w2 = np.clip(s1 / self.phi, -1.0, 1.0), np.clip(s2 / self.phi, -1.0, 1.0)
        r1, r2 = am[0] - c * de1, am[1] - c * de2
        M11, M12, M22 = mass_matrix(s[1], self.c_hat, np)
        h1, h2 = bias_torque(s[1], s[2], s[3], self.c_hat, np)
        return M11 * r1 + M12 * r2 + h1 - K * w1, M12 * r1 + M22 * r2 + h2 - K * w2
