"""The Monte-Carlo slave: 1 + u xi scaling, drawn in the documented order, Eq. 26 in the box."""

import numpy as np
import pytest

from ros_fdsmc.core.robot import NOMINAL, UNCERTAIN
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.uncertainty import EQ26_XI, PARAM_ORDER, draw_slave, draw_xi, scaled


def test_u_zero_is_the_base_slave_for_every_seed():
    for seed in (0, 1, 99):
        assert draw_slave(0.0, seed) == NOMINAL


def test_draw_is_default_rng_uniform_in_parameter_order():
    """xi = default_rng(seed).uniform(-1, 1, 6) scales l1, l2, m1, m2, D1, D2 in that order
    (exact: the same floating-point expression)."""
    xi = np.random.default_rng(7).uniform(-1.0, 1.0, 6)
    p = draw_slave(0.4, 7)
    for name, x in zip(PARAM_ORDER, xi, strict=True):
        assert getattr(p, name) == getattr(NOMINAL, name) * (1.0 + 0.4 * x)
    assert np.array_equal(draw_xi(7), xi)


def test_eq26_is_a_point_of_the_u_06_box():
    """Eq. 26 (l = 0.15 m, m1 = 0.7 kg, m2 = 0.4 kg, D unchanged) is xi = EQ26_XI at u = 0.6,
    to rounding of the products (1e-15 relative)."""
    p = scaled(NOMINAL, 0.6, EQ26_XI)
    for name in PARAM_ORDER:
        assert getattr(p, name) == pytest.approx(getattr(UNCERTAIN, name), rel=1e-15)
    assert all(-1.0 <= x <= 1.0 for x in EQ26_XI)


def test_draws_stay_in_the_box():
    u = 0.9
    for seed in range(50):
        p = draw_slave(u, seed)
        for name in PARAM_ORDER:
            r = getattr(p, name) / getattr(NOMINAL, name)
            assert 1.0 - u <= r <= 1.0 + u


@pytest.mark.parametrize("u", [-0.1, 1.0, 1.5])
def test_uncertainty_outside_0_1_is_refused(u):
    with pytest.raises(ParameterError, match="uncertainty"):
        draw_slave(u, 0)
