"""Rosenstein's method on series with published largest exponents, and on periodic series.

References: Lorenz 0.9056 per unit time, Hénon 0.4192 per iteration (Sprott 2003, Appendix A);
logistic r = 4: ln 2. Rosenstein, Collins & De Luca (1993) report their method within a few
per cent on clean series of this length and ±10–20 % on short or noisy ones. The series here
are deterministic (fixed initial conditions, no noise), so each estimate is one fixed number
(measured: Lorenz −1.48 %, Hénon −0.68 %, logistic −0.26 %); the bounds are about 3–4 times
that error (5 %, 2.5 %, 1 %), so a change to the method's defaults (lag, dimension, Theiler
window, fit range) that moves the estimate by more than a couple of per cent fails, while a
different BLAS/scipy neighbour search or integrator rounding (which moves it by far less than
the measured error) does not.
"""

import numpy as np
import pytest

from ros_fdsmc.analysis.reference_systems import (
    HENON_EXPONENT,
    LOGISTIC_EXPONENT,
    LORENZ_EXPONENT,
)
from ros_fdsmc.analysis.rosenstein import RosensteinResult, rosenstein
from ros_fdsmc.errors import DataError

LORENZ_DT = 0.01  # as in conftest.lorenz_x


def test_lorenz_x(lorenz_x):
    """Lorenz x, 20 000 samples at dt = 0.01, defaults: 0.9056 within 5 % (measured −1.48 %,
    was 15 %); defaults pick lag 19 (ACF 1 − 1/e), dimension 3 (FNN), Theiler window ≈ 1.6
    time units."""
    r = rosenstein(lorenz_x, LORENZ_DT)
    assert r.exponent == pytest.approx(LORENZ_EXPONENT, rel=0.05)
    assert r.is_chaotic, r.reason
    assert r.emb_dim == 3
    assert r.rise > 0.9
    assert r.time[1] == pytest.approx(LORENZ_DT)


def test_henon_x(henon_x):
    """Hénon x, 10 000 iterations, defaults: 0.4192 per iteration within 2.5 % (measured −0.68 %,
    was 10 %)."""
    r = rosenstein(henon_x, 1.0)
    assert r.exponent == pytest.approx(HENON_EXPONENT, rel=0.025)
    assert r.is_chaotic and r.emb_dim == 2 and r.lag == 1


def test_logistic(logistic_x):
    """Logistic r = 4, 10 000 iterations, defaults: ln 2 within 1 % (measured −0.26 %, was 10 %)."""
    r = rosenstein(logistic_x, 1.0)
    assert r.exponent == pytest.approx(LOGISTIC_EXPONENT, rel=0.01)
    assert r.is_chaotic and r.emb_dim == 1


def _periodic(kind: str) -> np.ndarray:
    t = np.arange(10_000) * 0.05
    return {
        "sine": np.sin(t),
        "two-harmonic": np.sin(t) + 0.6 * np.sin(3 * t + 0.4),
        "quasi-periodic": np.sin(t) + 0.6 * np.sin(np.sqrt(2) * t),
        "commensurate sine": np.sin(2 * np.pi * np.arange(10_000) / 100),
    }[kind]


@pytest.mark.parametrize("kind", ["sine", "two-harmonic", "quasi-periodic", "commensurate sine"])
def test_periodic_series_are_not_chaotic(kind):
    """A periodic (or quasi-periodic) series has exponent 0: neighbours keep their distance.

    The estimate must be small against the signal's own frequency (|λ| · mean period < 0.01,
    i.e. < 1 % growth per period; the chaotic references show 1.3–2.8) and the verdict
    negative. The commensurate sine repeats to rounding: its neighbour distances are ~1e-16
    and their logarithms rounding noise (measured 0.065 per period), so there the bound is the
    verdict's own growth threshold, 0.1 per period."""
    x = _periodic(kind)
    r = rosenstein(x, 0.05)
    bound = 0.1 if kind == "commensurate sine" else 0.01
    assert abs(r.exponent) * r.mean_period < bound
    assert not r.is_chaotic
    assert "do not separate" in r.reason


def test_forced_short_fit_on_torus_still_not_chaotic():
    """Fitting only the rising half-wave of a quasi-periodic curve gives a positive slope (the
    trap the notes describe), but the curve never rises toward saturation: verdict negative."""
    r = rosenstein(_periodic("quasi-periodic"), 0.05, fit_range=(0.0, 1.0))
    assert r.exponent > 0.05
    assert not r.is_chaotic and r.rise < 0.5


def test_result_fields_and_plot(henon_x):
    """Fit indices match fit_range; plot draws the curve, the fit and the saturation line."""
    import matplotlib

    matplotlib.use("Agg")
    r = rosenstein(henon_x[:3000], 1.0, emb_dim=2, lag=1, min_tsep=5, trajectory_len=30)
    assert isinstance(r, RosensteinResult)
    i0, i1 = r.fit_indices
    assert r.fit_range == (r.time[i0], r.time[i1 - 1])
    assert r.fit[0] == r.exponent and r.trajectory_len == 30 and r.min_tsep == 5
    ax = r.plot()
    assert len(ax.lines) == 3


def test_errors():
    """A constant series and a fit range outside the curve are DataErrors."""
    with pytest.raises(DataError, match="constant"):
        rosenstein(np.ones(1000))
    x = np.sin(np.arange(2000) * 0.1)
    with pytest.raises(DataError, match="fit_range"):
        rosenstein(x, 0.1, fit_range=(1e3, 2e3))
