"""The base-parameter regressor (ros_fdsmc.core.regressor) against the model of Eq. 17-22."""

import math

import numpy as np
import pytest

from ros_fdsmc.core.integrator import rk4_period
from ros_fdsmc.core.regressor import (
    apply,
    base_parameters,
    momentum_regressor,
    period_regressor,
    regressor,
)
from ros_fdsmc.core.robot import NOMINAL, UNCERTAIN, RobotParams, bias_torque, mass_matrix


def _lhs(th2, v1, v2, a1, a2, coeffs, xp):
    """M ddtheta + H + D dtheta computed with ros_fdsmc.core.robot (the reference)."""
    M11, M12, M22 = mass_matrix(th2, coeffs, xp)
    h1, h2 = bias_torque(th2, v1, v2, coeffs, xp)
    return M11 * a1 + M12 * a2 + h1, M12 * a1 + M22 * a2 + h2


def _random_robot(rng):
    return RobotParams(*(p * (1 + 0.6 * rng.uniform(-1, 1))
                         for p in NOMINAL.as_dict().values()))


def test_base_parameters_are_the_model_coefficients():
    """pi = (J1, J2, beta, D1, D2) of Eq. 22 (Eq. 26 values by hand in test_robot.py)."""
    assert base_parameters(UNCERTAIN) == pytest.approx((0.057, 0.012, 0.018, 0.5, 0.5),
                                                       rel=1e-12)


def test_regressor_times_pi_equals_model_on_floats():
    """Y pi == M a + H + D v on 200 random states and robots: same terms regrouped, so the
    difference is rounding only (|values| <= ~50 N*m, 1e-12 absolute is ~100 ulp)."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        th2, v1, v2, a1, a2 = rng.uniform(-1, 1, 5) * (math.pi, 5, 5, 50, 50)
        pi = base_parameters(_random_robot(rng))
        y = apply(regressor(th2, v1, v2, a1, a2), pi)
        ref = _lhs(th2, v1, v2, a1, a2, pi, math)
        assert abs(y[0] - ref[0]) <= 1e-12 and abs(y[1] - ref[1]) <= 1e-12


def test_regressor_times_pi_equals_model_on_arrays():
    """The numpy path: the same identity elementwise on a (50, 40) batch, 1e-12 absolute."""
    rng = np.random.default_rng(2)
    th2, v1, v2, a1, a2 = (rng.uniform(-1, 1, (5, 50, 40)).T * (math.pi, 5, 5, 50, 50)).T
    pi = base_parameters(_random_robot(rng))
    y = apply(regressor(th2, v1, v2, a1, a2, np), pi)
    ref = _lhs(th2, v1, v2, a1, a2, pi, np)
    assert y[0].shape == (50, 40)
    assert np.abs(y[0] - ref[0]).max() <= 1e-12 and np.abs(y[1] - ref[1]).max() <= 1e-12
    rows = regressor(th2, v1, v2, a1, a2, np)  # float path agrees with the array path
    i, j = 3, 7
    rf = regressor(float(th2[i, j]), float(v1[i, j]), float(v2[i, j]), float(a1[i, j]),
                   float(a2[i, j]))
    assert np.allclose([[r[i, j] for r in row] for row in rows], rf, rtol=0, atol=1e-15)


def test_momentum_regressor_is_generalised_momentum():
    """W pi == M(theta) dtheta (1e-12 absolute on random states)."""
    rng = np.random.default_rng(3)
    th2, v1, v2 = (rng.uniform(-1, 1, (3, 1000)).T * (math.pi, 5, 5)).T
    pi = base_parameters(UNCERTAIN)
    p = apply(momentum_regressor(th2, v1, v2, np), pi)
    M11, M12, M22 = mass_matrix(th2, pi, np)
    assert np.abs(p[0] - (M11 * v1 + M12 * v2)).max() <= 1e-12
    assert np.abs(p[1] - (M12 * v1 + M22 * v2)).max() <= 1e-12


def test_period_regressor_integrates_the_model():
    """Along an RK4 trajectory with a held torque, Phi pi = h tau up to the trapezoidal rule
    on N (O(h^3) per period; measured 1.3e-6 N*m*s at h = 1 ms on this fast state of the light
    Eq. 26 robot, asserted 3e-6, i.e. 3e-3 of h tau = 1e-3 N*m*s), and the error falls ~8x
    when h halves (measured 7.7x: third order)."""
    pi = base_parameters(UNCERTAIN)
    x = (0.3, -0.5, 2.0, -3.0)
    errs = []
    for h in (1e-3, 5e-4):
        x1 = rk4_period(x, 1.0, -0.4, pi, h, 20)
        r = apply(period_regressor(x, x1, h), pi)
        errs.append(max(abs(r[0] - h * 1.0), abs(r[1] + h * 0.4)))
    assert errs[0] <= 3e-6
    assert 5.0 < errs[0] / errs[1] < 11.0
