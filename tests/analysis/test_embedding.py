"""Delay embedding, lag and dimension rules."""

import numpy as np
import pytest

from ros_fdsmc.analysis.embedding import (
    autocorrelation,
    delay_embed,
    dimension_from_fnn,
    false_nearest_neighbours,
    lag_from_autocorrelation,
    lag_from_mutual_information,
)
from ros_fdsmc.analysis.neighbours import nearest_outside_window
from ros_fdsmc.errors import DataError


def test_delay_embed_layout():
    """Row i is [x[i], x[i+lag], x[i+2 lag]]; n − (dim−1) lag rows."""
    Y = delay_embed(np.arange(10.0), 3, 2)
    assert Y.shape == (6, 3)
    np.testing.assert_array_equal(Y[0], [0, 2, 4])
    np.testing.assert_array_equal(Y[-1], [5, 7, 9])
    with pytest.raises(DataError, match="too short"):
        delay_embed(np.arange(4.0), 3, 2)


def test_autocorrelation_lag_of_sine():
    """ACF of a sine is cos(ω k) (biased estimate: times (1 − k/n)); its first zero is at a
    quarter period, and it first drops below 1 − 1/e at ω k = arccos(0.632) ≈ 0.886 rad."""
    h = 0.01
    x = np.sin(np.arange(100_000) * h)
    assert lag_from_autocorrelation(x, criterion="zero") == pytest.approx(np.pi / 2 / h, abs=2)
    r = autocorrelation(x, 200)
    np.testing.assert_allclose(r, np.cos(np.arange(201) * h), atol=3e-3)
    expected = np.arccos(1 - 1 / np.e) / h
    assert lag_from_autocorrelation(x) == pytest.approx(expected, abs=2)


def test_mutual_information_lag_of_lorenz(lorenz_x):
    """First minimum of the mutual information of Lorenz x at dt = 0.01 lies near 0.16–0.18
    time units (Fraser & Swinney 1986 style estimate; binning moves it by a few samples)."""
    lag = lag_from_mutual_information(lorenz_x, 60)
    assert 12 <= lag <= 22


@pytest.mark.parametrize(
    ("name", "lag", "expected"), [("logistic_x", 1, 1), ("henon_x", 1, 2), ("lorenz_x", 19, 3)]
)
def test_fnn_dimension(request, name, lag, expected):
    """False nearest neighbours pick the known minimal embedding: logistic 1 (x_{n+1} = f(x_n)),
    Hénon 2 (y_n = 0.3 x_{n−1}), Lorenz 3 (Kennel et al. 1992, Fig. 2)."""
    x = request.getfixturevalue(name)
    fr = false_nearest_neighbours(x, lag, max_dim=5, min_tsep=20)
    assert dimension_from_fnn(fr) == expected
    assert fr[expected - 2] > 0.05 if expected > 1 else fr[0] <= 0.01


def test_neighbours_respect_theiler_window_and_match_brute_force():
    """Nearest neighbour outside |i − j| <= w equals an O(N²) brute-force answer (small N)."""
    rng = np.random.default_rng(3)
    t = np.arange(600) * 0.05
    P = np.c_[np.sin(t), np.cos(1.3 * t)] + 1e-3 * rng.standard_normal((600, 2))
    w = 40
    j, d = nearest_outside_window(P, w)
    D = np.linalg.norm(P[:, None] - P[None], axis=2)
    idx = np.arange(600)
    D[np.abs(idx[:, None] - idx[None]) <= w] = np.inf
    np.testing.assert_array_equal(j, np.argmin(D, axis=1))
    np.testing.assert_allclose(d, D.min(axis=1), rtol=1e-12)
