"""Power spectrum scaling and mean period."""

import numpy as np
import pytest

from ros_fdsmc.analysis.spectrum import mean_period, power_spectrum


def test_boxcar_spectrum_obeys_parseval():
    """Σ P = Σ y² dt for the mean-removed series with no taper (Parseval, exact to rounding)."""
    rng = np.random.default_rng(1)
    x = rng.standard_normal(1001)
    dt = 0.002
    _, P = power_spectrum(x, dt, detrend="constant", window="boxcar")
    assert P.sum() == pytest.approx(np.sum((x - x.mean()) ** 2) * dt, rel=1e-12)


def test_mean_period_of_sine():
    """The power-weighted mean frequency of a sine over whole periods is its frequency."""
    t = np.arange(5000) * 0.01
    assert mean_period(np.sin(2 * np.pi * 0.5 * t), 0.01) == pytest.approx(2.0, rel=1e-9)
