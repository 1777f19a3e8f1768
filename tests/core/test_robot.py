"""The robot model (Eq. 17-22) against hand-computed values and physics."""

import math

import numpy as np
import pytest

from ros_fdsmc.core.robot import (
    NOMINAL,
    UNCERTAIN,
    RobotParams,
    acceleration,
    bias_torque,
    bias_torque_rate,
    forward_kinematics,
    kinetic_energy,
    mass_matrix,
    mass_matrix_rate,
)
from ros_fdsmc.errors import ParameterError


def test_nominal_coefficients_by_hand():
    """Eq. 22 by hand: I1 = I2 = 1/48, J1 = 1/48 + 5/16 = 1/3, J2 = 1/48 + 1/16 = 1/12,
    beta = 2 * 1 * 0.25 * 0.25 = 1/8."""
    assert NOMINAL.J1 == pytest.approx(1 / 3, rel=1e-15)
    assert NOMINAL.J2 == pytest.approx(1 / 12, rel=1e-15)
    assert NOMINAL.beta == pytest.approx(1 / 8, rel=1e-15)


def test_uncertain_coefficients_by_hand():
    """Eq. 26: l = 0.15, m1 = 0.7, m2 = 0.4: J1 = 0.7*0.0225/3 + 2.3*0.0225 = 0.05700,
    J2 = 0.4*0.0225/3 + 0.4*0.0225 = 0.012, beta = 2*0.4*0.0225 = 0.018."""
    assert UNCERTAIN.J1 == pytest.approx(0.0057 / 1.0 * 10, rel=1e-12)
    assert UNCERTAIN.J2 == pytest.approx(0.012, rel=1e-12)
    assert UNCERTAIN.beta == pytest.approx(0.018, rel=1e-12)


def test_mass_matrix_at_zero_by_hand():
    """M(0) = [[J1 + J2 + 2 beta, J2 + beta], [J2 + beta, J2]] = [[2/3, 5/24], [5/24, 1/12]]."""
    M11, M12, M22 = mass_matrix(0.0, NOMINAL.coeffs)
    assert (M11, M12, M22) == pytest.approx((2 / 3, 5 / 24, 1 / 12), rel=1e-15)


@pytest.mark.parametrize("p", [NOMINAL, UNCERTAIN])
def test_mass_matrix_symmetric_positive_definite(p):
    """M(theta2) is SPD for every theta2 (det = J1 J2 - beta^2 cos^2 > 0 since J1 J2 > beta^2)."""
    th2 = np.linspace(-np.pi, np.pi, 721)
    M11, M12, M22 = mass_matrix(th2, p.coeffs, np)
    M = np.stack([np.stack([M11, M12], -1), np.stack([M12, np.full_like(M11, M22)], -1)], -2)
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    assert np.linalg.eigvalsh(M).min() > 0


def test_coriolis_centrifugal_by_hand():
    """H at non-trivial states, by hand from Eq. 19 through Lagrange's equations (not from the
    code): with M11 = J1 + J2 + 2 beta cos th2, M12 = J2 + beta cos th2, M22 = J2 only
    dM11/dth2 = -2 beta sin th2 and dM12/dth2 = -beta sin th2 are non-zero, so
    H1 = dM11/dth2 dth1 dth2 + dM12/dth2 dth2^2 = -beta (2 dth1 dth2 + dth2^2) sin th2 and
    H2 = dM12/dth2 dth1 dth2 - (1/2) dth' dM/dth2 dth = beta dth1^2 sin th2 (Eq. 20).
    ``bias_torque`` returns h = H + D dth (D1 = D2 = 0.5 N m s).

    Nominal (beta = 1/8), th2 = pi/6 (sin = 1/2), dth = (2, 3): H = (-(1/8)(12 + 9)/2,
    (1/8)(4)/2) = (-21/16, 1/4), h = (-21/16 + 1, 1/4 + 3/2) = (-5/16, 7/4).
    Uncertain (beta = 0.018), th2 = 2 pi/3 (sin = sqrt(3)/2), dth = (-1, 0.5):
    H = (-0.018 (-1 + 0.25) sqrt(3)/2, 0.018 sqrt(3)/2) = (0.00675 sqrt(3), 0.009 sqrt(3)),
    h = H + (-0.5, 0.25). Then the accelerations at tau = 0 solve M(th2) a = -h (numpy's
    solver on the hand matrix M(pi/6) = [[5/12 + sqrt(3)/8, 1/12 + sqrt(3)/16],
    [1/12 + sqrt(3)/16, 1/12]])."""
    r3 = math.sqrt(3.0)
    h = bias_torque(math.pi / 6, 2.0, 3.0, NOMINAL.coeffs)
    assert h == pytest.approx((-5 / 16, 7 / 4), rel=1e-14)
    h = bias_torque(2 * math.pi / 3, -1.0, 0.5, UNCERTAIN.coeffs)
    assert h == pytest.approx((0.00675 * r3 - 0.5, 0.009 * r3 + 0.25), rel=1e-14)
    M = np.array([[5 / 12 + r3 / 8, 1 / 12 + r3 / 16], [1 / 12 + r3 / 16, 1 / 12]])
    a = acceleration(math.pi / 6, 2.0, 3.0, 0.0, 0.0, NOMINAL.coeffs)
    np.testing.assert_allclose(a, np.linalg.solve(M, [5 / 16, -7 / 4]), rtol=1e-12)


def test_acceleration_solves_the_equation_of_motion():
    """M a + H + D dtheta = tau at random states (Eq. 17 with the torque at the joints)."""
    rng = np.random.default_rng(1)
    for _ in range(50):
        th2, d1, d2, t1, t2 = rng.normal(size=5) * [2, 5, 5, 3, 3]
        a1, a2 = acceleration(th2, d1, d2, t1, t2, NOMINAL.coeffs)
        M11, M12, M22 = mass_matrix(th2, NOMINAL.coeffs)
        h1, h2 = bias_torque(th2, d1, d2, NOMINAL.coeffs)
        assert M11 * a1 + M12 * a2 + h1 == pytest.approx(t1, abs=1e-12)
        assert M12 * a1 + M22 * a2 + h2 == pytest.approx(t2, abs=1e-12)


def test_rates_match_finite_differences():
    """dM/dt and dh/dt against central differences along a smooth path (error O(eps^2))."""
    c = NOMINAL.coeffs

    def path(t):  # theta2, dtheta1, dtheta2 with dtheta2 = d(theta2)/dt
        return 0.3 + math.sin(t), 1.2 * math.cos(2 * t), math.cos(t)

    def central(f, t, e=1e-5):
        return np.subtract(f(t + e), f(t - e)) / (2 * e)

    t = 0.7
    th2, d1, d2 = path(t)
    dd1, dd2 = -2.4 * math.sin(2 * t), -math.sin(t)
    np.testing.assert_allclose(mass_matrix_rate(th2, d2, c),
                               central(lambda s: mass_matrix(path(s)[0], c), t),
                               rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(bias_torque_rate(th2, d1, d2, dd1, dd2, c),
                               central(lambda s: bias_torque(*path(s), c), t), rtol=1e-8)


def test_forward_kinematics_links_are_two_l_long():
    """Stretched arm along x reaches 2 l1 + 2 l2 = 1 m; folded at 90 deg: (0.5, 0.5)."""
    assert forward_kinematics(0.0, 0.0, NOMINAL) == pytest.approx((1.0, 0.0))
    assert forward_kinematics(0.0, math.pi / 2, NOMINAL) == pytest.approx((0.5, 0.5))


def test_kinetic_energy_positive():
    """E = dtheta' M dtheta / 2 > 0 for non-zero velocity (M SPD)."""
    assert kinetic_energy(0.4, 1.0, -2.0, NOMINAL.coeffs) > 0


@pytest.mark.parametrize("field,value", [("l1", 0.0), ("m2", -1.0), ("D1", float("nan")),
                                         ("l2", float("inf"))])
def test_invalid_parameters_name_the_parameter(field, value):
    """Non-positive or non-finite lengths, masses, damping: ParameterError naming the field."""
    with pytest.raises(ParameterError, match=f"`{field}`"):
        RobotParams(**{field: value})
