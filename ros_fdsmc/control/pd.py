"""The slave's own PD on the reference (no synchronisation): the paper's open-loop baseline."""

from __future__ import annotations

from ros_fdsmc.control.base import JointSample
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory, pd_torque


class PDSlaveController:
    """``tau = K_p (theta_d - theta_s) + K_d (dtheta_d - dtheta_s)``, ignoring the master.

    Parameters
    ----------
    ref : ReferenceTrajectory
        The desired trajectory (the same one the master tracks).
    gains : PDGains
        The paper's K_p = K_d = 4 by default.
    """

    diagnostic_labels: tuple[str, ...] = ()

    def __init__(self, ref: ReferenceTrajectory, gains: PDGains | None = None) -> None:
        self.ref = ref
        self.gains = gains or PDGains()
        self.events: dict[str, int] = {}

    def step(self, k: int, t: float, master: JointSample, slave: JointSample
             ) -> tuple[float, float]:
        """PD torque on the slave's own state (N*m)."""
        return pd_torque(t, slave[:4], self.ref, self.gains)

    @property
    def diagnostics(self) -> tuple[float, ...]:
        """PD has no diagnostics."""
        return ()
