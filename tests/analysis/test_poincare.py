"""Poincaré sections of analytic trajectories."""

import numpy as np
import pytest

from ros_fdsmc.analysis.poincare import poincare_section
from ros_fdsmc.errors import ParameterError


def _circle(h):
    t = np.arange(0.0, 40.0, h)
    return t, np.c_[np.cos(t), np.sin(t)], np.c_[-np.sin(t), np.cos(t)]


@pytest.mark.parametrize("h", [0.1, 0.05])
def test_circle_linear_crossings_second_order(h):
    """x = (cos t, sin t) crosses cos t = 0.5 upward at t = 5π/3 + 2πk, point (0.5, −√3/2).

    Linear interpolation: errors ≤ h² |x''| / 8 (chord), |x''| = 1; checked at h²/4.
    """
    t, x, _ = _circle(h)
    sec = poincare_section(t, x, coord=0, level=0.5, direction="up")
    k = np.arange(len(sec))
    np.testing.assert_allclose(sec.times, 5 * np.pi / 3 + 2 * np.pi * k, atol=h**2 / 4)
    np.testing.assert_allclose(sec.points, [[0.5, -np.sqrt(3) / 2]] * len(sec), atol=h**2 / 4)
    assert len(sec) == 6 and sec.upward.all()
    assert sec.spread() < h**2 / 4  # a period-1 orbit: one point


@pytest.mark.parametrize("with_derivatives", [False, True])
def test_circle_cubic_crossings_fourth_order(with_derivatives):
    """Cubic (local spline, or Hermite with dx/dt): error O(h⁴); at h = 0.1 below 5e-7
    (h⁴/200 for |x⁗| = 1) and halving h divides it by ≥ 12 (16 for order 4)."""
    errs = []
    for h in (0.1, 0.05):
        t, x, dx = _circle(h)
        sec = poincare_section(
            t, x, method="cubic", direction="down", dxdt=dx if with_derivatives else None
        )
        k = np.arange(len(sec))
        errs.append(
            max(
                np.abs(sec.times - (np.pi / 3 + 2 * np.pi * k)).max(),
                np.abs(sec.points - [0.5, np.sqrt(3) / 2]).max(),
            )
        )
        assert not sec.upward.any()
    assert errs[0] < 5e-7
    assert errs[0] / errs[1] > 12


def test_both_directions_alternate():
    """'both' on the circle gives down (t = π/3) and up (t = 5π/3) crossings in turn."""
    t, x, _ = _circle(0.01)
    sec = poincare_section(t, x, direction="both")
    assert len(sec) == 13
    assert not sec.upward[0] and sec.upward[1]
    np.testing.assert_allclose(sec.times[:2], [np.pi / 3, 5 * np.pi / 3], atol=1e-4)


def test_quasi_periodic_torus_gives_closed_curve():
    """Torus ((R + r cos ωt) cos t, (R + r cos ωt) sin t, r sin ωt), ω = golden ratio
    (irrational): the section y = 0 upward holds points (x, z) on the circle of radius r
    around (R, 0), spread over it (not one point)."""
    R, r, w = 2.0, 0.5, (1 + np.sqrt(5)) / 2
    t = np.arange(0.0, 400.0, 0.01)
    rho = R + r * np.cos(w * t)
    x = np.c_[rho * np.cos(t), rho * np.sin(t), r * np.sin(w * t)]
    sec = poincare_section(t, x, coord=1, level=0.0, direction="up", method="cubic")
    assert len(sec) == 63  # t = 2πk, k = 1 .. 63 (the start at t = 0 is not a crossing)
    np.testing.assert_allclose(sec.times, 2 * np.pi * np.arange(1, 64), atol=1e-6)
    radius = np.hypot(sec.points[:, 0] - R, sec.points[:, 2])
    np.testing.assert_allclose(radius, r, atol=1e-6)
    angle = np.arctan2(sec.points[:, 2], sec.points[:, 0] - R)
    assert np.ptp(angle) > 5.5  # covers most of the circle
    assert sec.spread() == pytest.approx(r, rel=0.05)  # every point is r from the centre


def test_bad_coord_is_parameter_error():
    """coord outside the state's columns names `coord`."""
    t, x, _ = _circle(0.1)
    with pytest.raises(ParameterError, match="`coord`"):
        poincare_section(t, x, coord=2)
