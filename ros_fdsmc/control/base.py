"""The slave-controller contract shared by the reference simulation and the controller node.

A controller is called once per control period, at ``t_k = k h``, with what the node graph
delivers at that instant: the master's and the slave's joint samples. It returns the torque
command for sample ``k``; that command reaches the slave's joints after the slave's dead time
(placement ``through-relay``) or at once (``at-actuator``).

A joint sample is the tuple ``(theta1, theta2, dtheta1, dtheta2, effort1, effort2)`` (rad, rad/s,
N*m) where ``effort`` is the torque applied at the joints over the period that ended at ``t_k``
(zero at ``k = 0``): what the robot's sensors saw up to that instant.
"""

from __future__ import annotations

from typing import Protocol

JointSample = tuple[float, float, float, float, float, float]


class SlaveController(Protocol):
    """What the simulation and the controller node need of a slave controller."""

    #: Labels of :attr:`diagnostics`, published with the command.
    diagnostic_labels: tuple[str, ...]
    #: Counters of exceptional steps, name -> count (e.g. ``rejected_samples``: a non-finite
    #: or malformed sample, answered by holding the last output). Empty when nothing happened
    #: or the controller has no such cases; reported with the run's result.
    events: dict[str, int]

    def step(self, k: int, t: float, master: JointSample, slave: JointSample
             ) -> tuple[float, float]:
        """Return the torque command ``(tau1, tau2)`` (N*m) for sample ``k`` at time ``t``."""
        ...

    @property
    def diagnostics(self) -> tuple[float, ...]:
        """Values of the last step (e.g. sliding surface per joint)."""
        ...
