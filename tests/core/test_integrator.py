"""RK4 over a held torque: energy balance and fourth-order convergence."""

import math

import numpy as np
import pytest

from ros_fdsmc.core.integrator import rk4_period
from ros_fdsmc.core.robot import NOMINAL, kinetic_energy
from ros_fdsmc.sim import build_scenario, simulate


def test_unforced_undamped_arm_conserves_energy():
    """With tau = 0 and D = 0 the kinetic energy is a first integral; RK4's drift over 5 s at
    h = 1 ms is O(h^4) ~ 1e-10 relative, far below 1e-8."""
    J1, J2, beta, _, _ = NOMINAL.coeffs
    c = (J1, J2, beta, 0.0, 0.0)
    x = (0.1, 0.8, 3.0, -5.0)
    e0 = kinetic_energy(x[1], x[2], x[3], c)
    for _ in range(5000):
        x = rk4_period(x, 0.0, 0.0, c, 1e-3)
    assert kinetic_energy(x[1], x[2], x[3], c) == pytest.approx(e0, rel=1e-8)


def test_damped_forced_energy_balance():
    """E(T) - E(0) = integral of dtheta'(tau - D dtheta) dt for a held torque; the integral by
    the trapezoidal rule on 0.1 ms substeps is accurate to ~1e-7 relative."""
    c = NOMINAL.coeffs
    x = (0.0, 0.5, 1.0, 0.0)
    tau = (0.3, -0.2)
    e0 = kinetic_energy(x[1], x[2], x[3], c)
    work = 0.0
    h = 1e-4

    def power(s):
        return (s[2] * (tau[0] - c[3] * s[2]) + s[3] * (tau[1] - c[4] * s[3]))

    for _ in range(10000):
        x1 = rk4_period(x, tau[0], tau[1], c, h)
        work += 0.5 * h * (power(x) + power(x1))
        x = x1
    e1 = kinetic_energy(x[1], x[2], x[3], c)
    assert e1 - e0 == pytest.approx(work, rel=1e-6)


def test_fourth_order_convergence_in_the_substep():
    """The plant error against a 64-substep run shrinks ~16x per halving of the RK4 step (order
    4). The control period (1 ms) and the torque hold are the model, not the error."""
    errs = []
    ref = simulate(_chaos(64)).master.theta
    for sub in (1, 2, 4):
        errs.append(np.abs(simulate(_chaos(sub)).master.theta - ref).max())
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.7 < o < 4.3 for o in orders), (errs, orders)


def _chaos(substeps):
    sc = build_scenario("chaos", duration=2.0, L=0.004, control_period=0.002)
    master = type(sc.master)(**{**sc.master.__dict__, "substeps": substeps})
    return type(sc)(**{**sc.__dict__, "master": master})
