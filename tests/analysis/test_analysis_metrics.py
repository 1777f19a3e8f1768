"""RMSE and chattering index against analytic cases."""

import numpy as np
import pytest

from ros_fdsmc.analysis.metrics import ChatteringIndex, chattering_index, rmse
from ros_fdsmc.errors import DataError


def test_rmse_of_sine_over_whole_periods():
    """RMS of A sin over whole periods, uniformly sampled, is A/√2 (exact up to rounding)."""
    t = np.arange(4000) * 1e-3  # 4 periods of 1 Hz
    assert rmse(t, 3.0 * np.sin(2 * np.pi * t)) == pytest.approx(3.0 / np.sqrt(2), rel=1e-12)


def test_rmse_window_is_closed_and_per_column():
    """Only 5 <= t <= 20 counts: an error 100 before t = 5 and 1 from t = 5 on (closed window)
    gives RMSE 1 (exact), per column; the whole series gives the exact sample RMS."""
    t = np.linspace(0.0, 20.0, 2001)
    e = np.where(t >= 5.0, 1.0, 100.0)
    err = np.c_[e, 2.0 * e]
    np.testing.assert_allclose(rmse(t, err, window=(5.0, 20.0)), [1.0, 2.0], rtol=1e-14)
    assert isinstance(rmse(t, e, window=(5.0, 20.0)), float)
    n_big = int(np.count_nonzero(t < 5.0))  # 500 samples of 100
    expected = np.sqrt((n_big * 100.0**2 + (t.size - n_big)) / t.size)
    assert rmse(t, e, window=(0.0, 20.0)) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("window", [(30.0, 40.0), (1.0005, 1.0008), (-5.0, 0.0)])
def test_rmse_window_without_two_samples_names_window_and_range(window):
    """A window holding < 2 samples raises DataError naming it and the data's time range."""
    t = np.linspace(0.0, 20.0, 2001)
    with pytest.raises(DataError, match=r"window.*\[0, 20\] s"):
        rmse(t, np.ones_like(t), window=window)


def test_rmse_rejects_mismatched_time():
    """t and err of different length are a DataError."""
    with pytest.raises(DataError, match="`t`"):
        rmse(np.arange(5.0), np.ones(6))


def test_chattering_sine_total_variation():
    """A sin(2π f t) over whole periods: TV per second = 4 A f exactly; no energy above 50 Hz.

    Sampling at 10 kHz misses each extremum by at most A (ω dt)²/8 ≈ 4e-7 relative.
    """
    A, f = 2.0, 3.0
    t = np.linspace(0.0, 10.0 / f, 33_334)
    c = chattering_index(t, A * np.sin(2 * np.pi * f * t))
    assert c.tv_per_s == pytest.approx(4 * A * f, rel=1e-5)
    assert c.hf_fraction < 1e-6


def test_chattering_square_wave():
    """Square wave ±A at f: TV/s = 4 A f (2A per jump); energy above f_c = 40 Hz for f = 10 Hz
    is 1 − (8/π²)(1 + 1/9) (odd harmonics with power ∝ 1/k²).

    Samples sit between the jumps; TV counts the 40 jumps over the sampled span exactly.
    The split is within 1e-3 relative: harmonics above Nyquist alias (Σ_{k>500} 1/k² ~ 2e-3
    of the energy, mostly landing above 40 Hz again).
    """
    A, f = 1.5, 10.0
    dt = 1e-4
    t = (np.arange(20_000) + 0.5) * dt
    c = chattering_index(t, A * np.sign(np.cos(2 * np.pi * f * t)), f_cut=40.0)
    assert c.tv_per_s == pytest.approx(40 * 2 * A / (t[-1] - t[0]), rel=1e-12)
    assert c.tv_per_s == pytest.approx(4 * A * f, rel=1e-4)
    assert c.hf_fraction == pytest.approx(1 - 8 / np.pi**2 * (1 + 1 / 9), rel=1e-3)


@pytest.mark.parametrize("n", [4000, 4137])
def test_chattering_two_sines_energy_split(n):
    """A1 sin(2π 5 t) + A2 sin(2π 200 t): share above 50 Hz is A2²/(A1² + A2²) = 0.2.

    Whole (n = 4000) or not whole (n = 4137) periods, with or without a ramp added (removed
    by the linear detrend): the Hann-tapered split is within 0.5 % (measured 0.12 %).
    """
    t = np.arange(n) / 2000.0
    x = np.sin(2 * np.pi * 5 * t) + 0.5 * np.sin(2 * np.pi * 200 * t)
    assert chattering_index(t, x).hf_fraction == pytest.approx(0.2, rel=5e-3)
    assert chattering_index(t, x + 5.0 * t + 1.0).hf_fraction == pytest.approx(0.2, rel=5e-3)


def test_chattering_sums_columns():
    """Columns τ and 2τ: TV adds (3×), energy shares add (same fraction as one column)."""
    t = np.arange(4000) / 2000.0
    x = np.sin(2 * np.pi * 5 * t) + 0.5 * np.sin(2 * np.pi * 200 * t)
    one = chattering_index(t, x)
    two = chattering_index(t, np.c_[x, 2 * x])
    assert two.tv_per_s == pytest.approx(3 * one.tv_per_s, rel=1e-12)
    assert two.hf_fraction == pytest.approx(one.hf_fraction, rel=1e-12)
    assert isinstance(two, ChatteringIndex)


def test_chattering_rejects_cut_above_nyquist_and_jitter():
    """f_cut at or above Nyquist, and non-uniform sampling, are DataErrors."""
    t = np.arange(100) * 0.01
    with pytest.raises(DataError, match="Nyquist"):
        chattering_index(t, np.sin(t), f_cut=50.0)
    t2 = t.copy()
    t2[50] += 0.003
    with pytest.raises(DataError, match="uniformly"):
        chattering_index(t2, np.sin(t2), f_cut=10.0)
