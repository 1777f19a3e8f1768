"""Seeded measurement noise on the slave's sample as the controller reads it.

At every control period the controller receives the slave's ``(theta1, theta2, dtheta1,
dtheta2)`` plus ``(sigma_theta n0, sigma_theta n1, sigma_dtheta n2, sigma_dtheta n3)``, with
``n`` four standard normals drawn per period from ``numpy.random.default_rng([seed, 1])``
(the efforts are not noisy; the master's sample is the reference signal and stays exact). The
robot's true state, the recorded trajectories and the metrics are noise-free.

:class:`NoisyController` adds this to any loop controller (``simulate(sc, controller=...)``);
the batched simulator draws the same streams in blocks (a Generator's normals do not depend
on the block size), so both agree. A parameter file carries the noise in a
``measurement_noise`` block (``theta``, ``dtheta``, ``seed``), read by :func:`noise_from_params`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ros_fdsmc.core.validate import non_negative

#: Node name of the parameter-file block.
NODE = "measurement_noise"


@dataclass(frozen=True)
class NoiseSpec:
    """Standard deviations (rad, rad/s) and seed of the measurement noise."""

    theta: float = 0.0
    dtheta: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "theta", non_negative("noise_theta", self.theta))
        object.__setattr__(self, "dtheta", non_negative("noise_dtheta", self.dtheta))

    @property
    def active(self) -> bool:
        """Whether any noise is added."""
        return self.theta > 0.0 or self.dtheta > 0.0

    def rng(self) -> np.random.Generator:
        """The generator of the noise stream."""
        return np.random.default_rng([int(self.seed), 1])


def noise_from_params(nodes: dict) -> NoiseSpec:
    """The :class:`NoiseSpec` of a merged parameter set's ``measurement_noise`` block."""
    b = nodes.get(NODE, {})
    return NoiseSpec(float(b.get("theta", 0.0)), float(b.get("dtheta", 0.0)),
                     int(b.get("seed", 0)))


class NoisyController:
    """Wraps a loop controller: adds the noise to the slave's sample before each step."""

    def __init__(self, inner, spec: NoiseSpec) -> None:
        self.inner, self.spec = inner, spec
        self._rng = spec.rng()
        self.diagnostic_labels = inner.diagnostic_labels

    @property
    def events(self) -> dict:
        """The wrapped controller's events."""
        return getattr(self.inner, "events", {})

    @property
    def diagnostics(self) -> tuple[float, ...]:
        """The wrapped controller's diagnostics."""
        return self.inner.diagnostics

    def step(self, k, t, master, slave):
        """Step the wrapped controller on the noisy slave sample."""
        n = self._rng.standard_normal(4)
        st, sd = self.spec.theta, self.spec.dtheta
        noisy = (slave[0] + st * float(n[0]), slave[1] + st * float(n[1]),
                 slave[2] + sd * float(n[2]), slave[3] + sd * float(n[3]), slave[4], slave[5])
        return self.inner.step(k, t, master, noisy)
