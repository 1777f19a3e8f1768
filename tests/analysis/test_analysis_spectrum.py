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


def test_columns_one_at_a_time_equal_one_transform_along_axis_0():
    """Reference: numpy's rfft along axis 0 of the whole (n, k) array (each column is its own
    transform). The column-by-column periodogram is the same doubles, for an awkward length
    (n = 19·23·31, Bluestein territory) and an even one."""
    from scipy.signal import detrend

    rng = np.random.default_rng(3)
    for n in (19 * 23 * 31, 1000):
        x = rng.standard_normal((n, 3))
        _, P = power_spectrum(x, 1e-3)
        w = np.hanning(n)[:, None]
        y = detrend(x, axis=0, type="linear") * w / np.sqrt(np.mean(w**2))
        Q = np.abs(np.fft.rfft(y, axis=0)) ** 2 * (1e-3 / n)
        Q[1:-1 if n % 2 == 0 else None] *= 2.0
        assert np.array_equal(P, Q)


def test_overwrite_x_gives_the_same_doubles():
    """Reference: the copying call on the same series. With ``overwrite_x`` the series is
    detrended and tapered in its own buffer: the same spectrum bit for bit (same operations on
    the same values), for both detrends and windows, an awkward and an even length, one and
    two columns; without it the caller's series is left as it was."""
    rng = np.random.default_rng(5)
    for shape in ((19 * 23 * 31, 2), (1000,)):
        x = rng.standard_normal(shape) + np.linspace(0.0, 3.0, shape[0]).reshape(
            (-1,) + (1,) * (len(shape) - 1))
        for detrend in ("linear", "constant"):
            for window in ("hann", "boxcar"):
                keep = x.copy()
                f, P = power_spectrum(x, 1e-3, detrend=detrend, window=window)
                assert np.array_equal(x, keep)
                work = x.copy()
                g, Q = power_spectrum(work, 1e-3, detrend=detrend, window=window,
                                      overwrite_x=True)
                assert np.array_equal(f, g) and np.array_equal(P, Q), (shape, detrend, window)
