"""Classic (static) sliding mode control baselines: ``sgn`` and boundary layer.

Per joint ``s = de + c e`` with ``e = theta_s - theta_m``; the torque cancels the nominal
dynamics and drives ``s`` to zero:

``tau = M^ (dd theta_m - c de) + h^ - K sw(s)``, ``sw = sgn`` (``smc``) or ``sat(s / phi)``
(``smc-bl``).

The torque switches with ``sgn(s)`` at the control rate: this is the chattering the paper's
FDSMC is built to remove.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ros_fdsmc.control.base import JointSample
from ros_fdsmc.core.robot import NOMINAL, RobotParams, acceleration, bias_torque, mass_matrix
from ros_fdsmc.core.validate import choice, positive


@dataclass(frozen=True)
class SMCConfig:
    """Gains of the classic SMC.

    Parameters
    ----------
    c : float
        Surface slope (1/s).
    K : float
        Switching gain (N*m).
    switch : {'sgn', 'sat'}
    phi : float
        Boundary layer of ``sat`` (rad/s).
    """

    c: float = 10.0
    K: float = 2.0
    switch: str = "sgn"
    phi: float = 0.5

    def __post_init__(self) -> None:
        for name in ("c", "K", "phi"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        choice("switch", self.switch, ("sgn", "sat"))


class SMCController:
    """Classic SMC as a :class:`~ros_fdsmc.control.base.SlaveController`."""

    diagnostic_labels = ("surface1", "surface2")

    def __init__(self, config: SMCConfig, model: RobotParams = NOMINAL,
                 master_model: RobotParams = NOMINAL) -> None:
        self.cfg = config
        self.c_hat, self.c_m = model.coeffs, master_model.coeffs
        self.events = {"rejected_samples": 0}
        self._out = (0.0, 0.0)
        self._diag = (0.0, 0.0)

    @property
    def diagnostics(self) -> tuple[float, ...]:
        """``(s1, s2)`` of the last step."""
        return self._diag

    def step(self, k: int, t: float, m: JointSample, s: JointSample) -> tuple[float, float]:
        """Torque command (N*m); holds the last output on non-finite input."""
        if not math.isfinite(sum(m) + sum(s)):  # any NaN or inf
            self.events["rejected_samples"] += 1
            return self._out
        c, K = self.cfg.c, self.cfg.K
        am = acceleration(m[1], m[2], m[3], m[4], m[5], self.c_m)
        e1, e2 = s[0] - m[0], s[1] - m[1]
        de1, de2 = s[2] - m[2], s[3] - m[3]
        s1, s2 = de1 + c * e1, de2 + c * e2
        if self.cfg.switch == "sgn":
            w1, w2 = math.copysign(1.0, s1) if s1 else 0.0, math.copysign(1.0, s2) if s2 else 0.0
        else:
            p = self.cfg.phi
            w1, w2 = max(-1.0, min(1.0, s1 / p)), max(-1.0, min(1.0, s2 / p))
        r1, r2 = am[0] - c * de1, am[1] - c * de2
        M11, M12, M22 = mass_matrix(s[1], self.c_hat)
        h1, h2 = bias_torque(s[1], s[2], s[3], self.c_hat)
        out = (M11 * r1 + M12 * r2 + h1 - K * w1, M12 * r1 + M22 * r2 + h2 - K * w2)
        self._diag = (s1, s2)
        self._out = out
        return out
