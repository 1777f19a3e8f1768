"""``rgamma`` (used for the starting-line correction) equals scipy's reference."""

import numpy as np
from scipy import special

from ros_fdsmc.fractional.schemes import rgamma


def test_rgamma_matches_scipy_including_poles():
    """1/Gamma on (-2, 3) and exactly 0 at the poles 0 and -1 (scipy.special.rgamma)."""
    xs = np.r_[np.linspace(-1.95, 2.95, 99), -1.0, 0.0, 1.0, 2.0]
    got = np.array([rgamma(float(x)) for x in xs])
    np.testing.assert_allclose(got, special.rgamma(xs), rtol=1e-13, atol=1e-15)
    assert rgamma(0.0) == 0.0 and rgamma(-1.0) == 0.0
