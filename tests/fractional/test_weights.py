"""Convolution weights: closed forms and generating-function identities."""

import numpy as np
import pytest
from scipy import special

from ros_fdsmc.fractional.weights import bdf2_factor, bdf2_weights, gl_weights


@pytest.mark.parametrize("q", [-1.7, -0.5, 0.3, 0.7, 1.4])
def test_gl_weights_are_signed_binomials(q):
    """Reference: w_k = (-1)^k binom(q, k), the coefficients of (1 - z)^q (Podlubny eq. 2.2)."""
    k = np.arange(30)
    np.testing.assert_allclose(gl_weights(q, 30), (-1.0) ** k * special.binom(q, k), rtol=1e-12)


def test_gl_weights_whole_orders():
    """Reference: (1 - z)^1 = 1 - z, (1 - z)^-1 = sum z^k, (1 - z)^-2 = sum (k+1) z^k."""
    np.testing.assert_array_equal(gl_weights(1.0, 5), [1.0, -1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(gl_weights(-1.0, 5), np.ones(5))
    np.testing.assert_allclose(gl_weights(-2.0, 5), np.arange(1, 6), rtol=1e-15)
    np.testing.assert_array_equal(gl_weights(0.0, 3), [1.0, 0.0, 0.0])


@pytest.mark.parametrize(("a", "b"), [(0.3, 0.5), (0.7, -0.7), (-1.2, 0.9)])
def test_gl_weights_compose(a, b):
    """Reference: (1 - z)^a (1 - z)^b = (1 - z)^(a+b), so the weight sequences convolve."""
    n = 200
    got = np.convolve(gl_weights(a, n), gl_weights(b, n))[:n]
    np.testing.assert_allclose(got, gl_weights(a + b, n), rtol=1e-11, atol=1e-14)


def test_bdf2_first_derivative_weights():
    """Reference: the BDF2 difference (3/2 f_n - 2 f_{n-1} + 1/2 f_{n-2}) is omega(z) at q = 1."""
    np.testing.assert_allclose(bdf2_weights(1.0, 5), [1.5, -2.0, 0.5, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("q", [0.4, 1.3, -1.6])
def test_bdf2_weights_invert(q):
    """Reference: omega_q(z) omega_-q(z) = 1, so the sequences convolve to the unit impulse."""
    n = 300
    got = np.convolve(bdf2_weights(q, n), bdf2_weights(-q, n))[:n]
    expected = np.zeros(n)
    expected[0] = 1.0
    np.testing.assert_allclose(got, expected, atol=1e-13)


def test_bdf2_factor_truncation_below_rounding():
    """Reference: |binom(q, k)| 3^-k < 1e-17 for k >= 40 and all |q| < 2 (the FIR length)."""
    for q in (-1.999, -1.0, 0.5, 1.999):
        assert abs(gl_weights(q, 41)[40]) * 3.0**-40 < 1e-17
        assert bdf2_factor(q)[0] == 1.0
