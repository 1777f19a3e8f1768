"""Monte-Carlo model of an uncertain slave: every physical parameter scaled by ``1 + u xi``.

A draw of seed ``seed`` takes ``xi = numpy.random.default_rng(seed).uniform(-1, 1, 6)`` and
scales ``(l1, l2, m1, m2, D1, D2)`` of the base robot, in that order, by ``1 + u xi_i``
(independent, uniform on [-1, 1]). ``u = 0`` is the base robot for every seed; ``u`` is the
half-width of the relative uncertainty box, so ``u = 0.6`` is the paper's "up to 60 %".

The paper's uncertain slave (Eq. 26: l1 = l2 = 0.15 m, m1 = 0.7 kg, m2 = 0.4 kg, D unchanged)
is the point :data:`EQ26_XI` of the ``u = 0.6`` box around the nominal robot:
``0.25 (1 - 0.6 * 2/3) = 0.15``, ``1 (1 - 0.6 / 2) = 0.7``, ``1 (1 - 0.6) = 0.4``.
"""

from __future__ import annotations

import numpy as np

from ros_fdsmc.core.robot import NOMINAL, RobotParams
from ros_fdsmc.errors import ParameterError

#: The order in which the six factors are drawn.
PARAM_ORDER = ("l1", "l2", "m1", "m2", "D1", "D2")
#: ``xi`` of Eq. 26 in the ``u = 0.6`` box around the nominal robot.
EQ26_XI = (-2.0 / 3.0, -2.0 / 3.0, -0.5, -1.0, 0.0, 0.0)


def check_uncertainty(u: float) -> float:
    """``u`` as a float in [0, 1) (at 1 a parameter could reach zero)."""
    u = float(u)
    if not 0.0 <= u < 1.0:
        raise ParameterError(f"`uncertainty` = {u!r} must lie in [0, 1)")
    return u


def draw_xi(seed: int) -> np.ndarray:
    """The six factors ``xi`` (shape (6,)) of draw ``seed``, in :data:`PARAM_ORDER`."""
    return np.random.default_rng(int(seed)).uniform(-1.0, 1.0, size=len(PARAM_ORDER))


def scaled(base: RobotParams, u: float, xi) -> RobotParams:
    """``base`` with parameter i scaled by ``1 + u xi[i]``."""
    u = check_uncertainty(u)
    return RobotParams(**{k: getattr(base, k) * (1.0 + u * float(x))
                          for k, x in zip(PARAM_ORDER, xi, strict=False)})


def draw_slave(u: float, seed: int, base: RobotParams = NOMINAL) -> RobotParams:
    """One Monte-Carlo slave: ``base`` scaled by ``1 + u xi``, ``xi`` from ``seed``."""
    return scaled(base, u, draw_xi(seed))
