"""Caputo for 1 < q < 2: the three-point start makes the scheme second order."""

import numpy as np
import pytest

from ros_fdsmc.fractional import StreamingDifferintegral, differintegral
from ros_fdsmc.fractional.analytic import exp_differintegral, power_rl


def _error_at_1(f, exact_at_1: float, q: float, n: int) -> float:
    h = 1.0 / n
    t = h * np.arange(n + 1)
    return abs(differintegral(f(t), q, h, "caputo")[-1] - exact_at_1)


@pytest.mark.parametrize("q", [1.2, 1.5, 1.8])
@pytest.mark.parametrize("case", ["t^2", "exp"])
def test_caputo_above_one_is_second_order(case, q):
    """Reference: Caputo D^q t² = 2 t^(2-q)/Γ(3-q) (Podlubny eq. 2.117, t² has f(0)=f'(0)=0)
    and D^q exp(t) = sum_{k>=2} t^(k-q)/Γ(k+1-q) (Caputo drops k < ceil(q) = 2), at t = 1.
    The observed order log(e(h))/log(h), fitted over N = 250..2000 samples per second, is
    2 ± 0.1 (the first-difference start gave 1: it leaves f''(0) h/2 t^(1-q)/Γ(2-q))."""
    if case == "t^2":
        f, exact = (lambda t: t**2), float(power_rl(np.array([1.0]), 2.0, q)[0])
    else:
        f, exact = np.exp, float(exp_differintegral(np.array([1.0]), q, kind="caputo")[0])
    ns = np.array([250, 500, 1000, 2000])
    errs = [_error_at_1(f, exact, q, int(n)) for n in ns]
    slope = np.polyfit(np.log(1.0 / ns), np.log(errs), 1)[0]
    assert abs(slope - 2.0) < 0.1


def test_three_point_start_error_below_1e6_for_t2_q15_n1000():
    """Reference: the error measured with the two-point start is 1.8e-3 for t² at
    q = 1.5, N = 1000, T = 1 (= f''(0) h/2 · t^(-1/2)/Γ(1/2) = 1e-3/√π · ... ); second order with
    an error constant < 1 gives < 1e-6 there."""
    exact = float(power_rl(np.array([1.0]), 2.0, 1.5)[0])
    assert _error_at_1(lambda t: t**2, exact, 1.5, 1000) < 1e-6


@pytest.mark.parametrize("method", ["fast", "direct"])
def test_streaming_matches_batch_with_three_point_start(method):
    """Reference: the batch scheme; the streaming operator re-estimates the slope at sample 2
    and replays samples 0, 1, so it equals the batch values to rounding (1e-10 relative for
    the fast method's exponential sum, see test_streaming)."""
    h = 1e-3
    t = h * np.arange(3000)
    f = np.column_stack([np.exp(t), 1.0 + np.sin(3.0 * t) + t**2])
    ref = differintegral(f, 1.5, h, "caputo")
    got = StreamingDifferintegral(1.5, h, channels=2, kind="caputo", method=method).update_block(f)
    assert np.max(np.abs(got - ref)) / np.max(np.abs(ref)) < 1e-10
