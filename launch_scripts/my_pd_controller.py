"""A slave controller class for ``--controller-module`` (docs/controller.md): a PD, as a class.

The same law and arithmetic as the built-in ``pd``, ``tau = K_p (theta_d - theta) + K_d
(dtheta_d - dtheta)`` on ``theta_d = A sin(w t)``, so both commands below equal
``--controller pd`` bit for bit. Copy it, change :meth:`step`, and run it offline and in the
graph::

    ros-fdsmc simulate --controller-module launch_scripts/my_pd_controller.py:MyPD
    ros-fdsmc run --controller-module launch_scripts/my_pd_controller.py:MyPD

Gains can come from a parameter file (``controller: ros__parameters: {K_p: 5.0}``).
"""

import math


class MyPD:
    """PD on the slave's own state, ignoring the master; diagnostics: the tracking errors."""

    diagnostic_labels = ("e1", "e2")

    def __init__(self, *, control_period, reference, master_pd, delay_steps, params):
        self.A, self.w = reference.amplitude, reference.omega
        self.kp = float(params.get("K_p", master_pd.K_p))
        self.kd = float(params.get("K_d", master_pd.K_d))
        self.events = {}
        self.diagnostics = (0.0, 0.0)

    def step(self, k, t, master, slave):
        """``(tau1, tau2)`` (N*m) for sample ``k`` at ``t`` (s); samples are
        ``(theta1, theta2, dtheta1, dtheta2, effort1, effort2)``."""
        qd = self.A * math.sin(self.w * t)
        dqd = self.A * self.w * math.cos(self.w * t)
        self.diagnostics = (qd - slave[0], qd - slave[1])
        return (self.kp * (qd - slave[0]) + self.kd * (dqd - slave[2]),
                self.kp * (qd - slave[1]) + self.kd * (dqd - slave[3]))
