"""Sum-of-exponentials approximation of the Grünwald–Letnikov weight tail."""

import math

import numpy as np
import pytest

from ros_fdsmc.errors import ParameterError
from ros_fdsmc.fractional.soe import STEP, gl_tail_exponentials


def _weights_extended(q: float, k_max: int) -> np.ndarray:
    """w_k for k = 0..k_max by the recursion w_k = w_{k-1} (k - 1 - q) / k in long double."""
    k = np.arange(1, k_max + 1, dtype=np.longdouble)
    w = np.cumprod((k - 1 - np.longdouble(q)) / k)
    return np.concatenate([[1.0], w.astype(float)])


@pytest.mark.parametrize("q", [0.05, 0.5, 0.95])
def test_exponential_sum_matches_weights(q):
    """Reference: w_k = Γ(k-q)/(Γ(-q)Γ(k+1)) by recursion in extended precision, k in [n0, 1e6].

    The trapezoidal rule at step 0.25 is accurate to < 1e-12 relative (measured to 1e8; see
    the module docstring); 1e-11 leaves room for the reference's own rounding.
    """
    n0, k_max = 64, 10**6
    w = _weights_extended(q, k_max)
    soe = gl_tail_exponentials(q, n0, max_history=10**8)
    k = np.unique(np.concatenate([np.arange(n0, n0 + 200), np.geomspace(n0, k_max, 200)]))
    k = k.astype(np.int64)
    approx = soe(k - n0)
    np.testing.assert_allclose(approx, w[k], rtol=1e-11)
    assert np.all(np.sign(soe.coef) == -1.0)  # -sin(πq)/π < 0: no cancellation in the sum


def test_pole_count_grows_logarithmically():
    """Reference: nodes span u in [-log N + log(1e-16)/(1+q), log(45/n0)] at step 0.25, so
    100 times the history adds ln(100)/0.25 ≈ 18.4 poles."""
    j = [len(gl_tail_exponentials(0.7, 64, n).pole) for n in (10**4, 10**6, 10**8)]
    step = math.log(100.0) / STEP
    assert abs((j[1] - j[0]) - step) <= 1
    assert abs((j[2] - j[1]) - step) <= 1
    assert j[2] < 220


def test_order_outside_unit_interval_rejected():
    """The moment representation needs 0 < q < 1."""
    with pytest.raises(ParameterError, match="`q`"):
        gl_tail_exponentials(1.2, 64)
