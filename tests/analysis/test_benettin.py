"""Benettin's two-trajectory method on maps with published exponents.

Reference values: Sprott (2003), Chaos and Time-Series Analysis, Appendix A: Hénon 0.4192
per iteration, Lorenz 0.9056 per unit time; logistic r = 4: ln 2 exactly.
"""

import numpy as np
import pytest

from ros_fdsmc.analysis.benettin import benettin
from ros_fdsmc.analysis.reference_systems import (
    HENON_EXPONENT,
    LOGISTIC_EXPONENT,
    LORENZ_EXPONENT,
    henon_step,
    logistic_step,
    lorenz_rk4_step,
)
from ros_fdsmc.errors import DataError, ParameterError


def test_henon_batched_seeds():
    """Hénon, 4 seeds × 20 000 iterations in one batch: 0.4192 within 2 %.

    Finite-time estimates fluctuate by ≈ 1/√n_steps relative (≈ 0.7 % per seed here)."""
    x0 = np.array([[0.1, 0.1], [0.2, 0.0], [0.0, 0.1], [0.3, 0.1]])
    r = benettin(henon_step, x0, n_steps=20_000, transient=100, batched=True)
    assert r.exponent == pytest.approx(HENON_EXPONENT, rel=0.02)
    assert r.exponents.shape == (4,) and r.running.shape == (20_000,)
    assert r.running[-1] == pytest.approx(r.exponent, rel=1e-12)


def test_logistic_unbatched():
    """Logistic r = 4, one trajectory, step called per state: ln 2 within 1 %."""
    r = benettin(logistic_step, [0.3], n_steps=20_000, transient=100)
    assert r.exponent == pytest.approx(LOGISTIC_EXPONENT, rel=0.01)


def test_lorenz_rk4():
    """Lorenz by RK4 (h = 0.01, global error O(h⁴) ≈ 1e-8 per unit time, negligible), 4 seeds
    × 200 time units, renormalised every 10 steps: 0.9056 within 3 % (seed spread measured
    ±0.7 % standard error)."""
    x0 = np.array([[1.0, 1.0, 1.0], [2.0, 1.0, 20.0], [-3.0, 2.0, 25.0], [0.5, -1.0, 10.0]])
    h = 0.01
    r = benettin(
        lorenz_rk4_step(h),
        x0,
        n_steps=20_000,
        renorm_every=10,
        transient=1000,
        dt=h,
        batched=True,
    )
    assert r.exponent == pytest.approx(LORENZ_EXPONENT, rel=0.03)
    assert r.time[-1] == pytest.approx(200.0)


def test_contracting_map_is_negative():
    """x → x/2: every separation halves, exponent ln(1/2) exactly (to rounding)."""
    r = benettin(lambda x: 0.5 * x, [1.0, 2.0], n_steps=50, renorm_every=5)
    assert r.exponent == pytest.approx(np.log(0.5), rel=1e-9)


def test_errors():
    """A diverging map and bad settings raise named errors."""
    with pytest.raises(DataError, match="non-finite"):
        benettin(lambda x: np.full_like(x, np.nan), [1.0], n_steps=10)
    with pytest.raises(ParameterError, match="`renorm_every`"):
        benettin(logistic_step, [0.3], n_steps=5, renorm_every=10)
    with pytest.raises(DataError, match="shape"):
        benettin(lambda x: np.zeros(3), [0.3], n_steps=5, batched=True)


def test_alignment_is_discarded():
    """x → diag(0.5, 0.9) x: the exponent is ln 0.9 exactly once the perturbation lies along
    the second axis. From a random direction the first cycle's ln growth carries the ln of its
    projection (here O(0.1)), biasing 50 steps by that / 50; with 100 alignment steps the
    other component is (0.5 / 0.9)^100 ≈ 3e-26 of it, so the estimate is ln 0.9 to 1e-12
    (raw: off by 4.9e-3)."""

    def step(x):
        return x * np.array([0.5, 0.9])

    raw = benettin(step, [1.0, 1.0], n_steps=50, renorm_every=5, seed=3)
    aligned = benettin(step, [1.0, 1.0], n_steps=50, renorm_every=5, seed=3, align=100)
    assert aligned.exponent == pytest.approx(np.log(0.9), abs=1e-12)
    assert abs(raw.exponent - np.log(0.9)) > 1e-3
    assert aligned.time[-1] == 50 and aligned.running.shape == (10,)


def test_block_standard_error_covers_the_reference():
    """Hénon, 4 seeds × 10 blocks of 2000 iterations: the 40 block estimates average to the
    seeds' mean, their standard error (≈ 0.7 % / √40 relative, measured 0.0012 per iteration)
    is below 0.005, and the published 0.4192 lies within 4 standard errors (measured
    0.4201 ± 0.0012)."""
    x0 = np.array([[0.1, 0.1], [0.2, 0.0], [0.0, 0.1], [0.3, 0.1]])
    r = benettin(henon_step, x0, n_steps=20_000, transient=100, batched=True, blocks=10)
    assert r.block_exponents.shape == (10, 4)
    assert r.block_exponents.mean() == pytest.approx(r.exponent, rel=1e-12)
    assert 0.0 < r.stderr < 0.005
    assert abs(r.exponent - HENON_EXPONENT) < 4 * r.stderr
    with pytest.raises(ParameterError, match="`blocks`"):
        benettin(henon_step, x0, n_steps=10, batched=True, blocks=11)
    with pytest.raises(ParameterError, match="`align`"):
        benettin(henon_step, x0, n_steps=10, batched=True, align=-1)
