"""Figures are written as readable PNGs (synthetic data: a Lissajous arm motion)."""

import struct

import numpy as np
import pytest

from ros_fdsmc.analysis import figures as fg
from ros_fdsmc.errors import DataError

PNG = b"\x89PNG\r\n\x1a\n"


def _png_size(path):
    """(width, height) in pixels from the IHDR chunk (PNG specification, section 11.2.2)."""
    head = path.read_bytes()[:24]
    assert head[:8] == PNG
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def motion():
    t = np.arange(0.0, 40.0, 0.01)
    q1 = 0.8 * np.sin(0.5 * np.pi * t)
    q2 = 0.8 * np.sin(0.5 * np.pi * t + 0.3) + 0.2 * np.sin(1.3 * t)
    dq2 = np.gradient(q2, t)
    return t, q1, q2, dq2


def _check(p, min_wh=(300, 300)):
    w, h = _png_size(p)
    assert w >= min_wh[0] and h >= min_wh[1]
    assert 5_000 < p.stat().st_size < 2_000_000  # a drawn figure, not an empty canvas


def test_all_figures(tmp_path, motion):
    """Every figure function writes a PNG of at least 300 × 300 pixels with content."""
    t, q1, q2, dq2 = motion
    e2 = 1e-3 * np.exp(-t) * np.cos(5 * t)
    tau = np.c_[np.sin(t), np.cos(t)]
    paths = [
        fg.workspace_path(q1, q2, tmp_path / "ws.png"),
        fg.theta2_series(t, q2, tmp_path / "th2.png"),
        fg.bifurcation(np.repeat([5e-3, 15e-3], 10), np.r_[np.ones(10), np.linspace(-1, 2, 10)],
                      tmp_path / "bif.png"),
        fg.reconstructed_attractor(t, q2, tmp_path / "rec.png"),
        fg.joint_attractor(q1, q2, tmp_path / "joint.png"),
        fg.poincare_map(t, q1, q2, dq2, tmp_path / "poin.png"),
        fg.tracking_error(t, e2, tmp_path / "err.png"),
        fg.sliding_surfaces(t, tau, tmp_path / "S.png"),
        fg.control_inputs(t, tau, tmp_path / "tau.png"),
        fg.rosenstein_curve(t[:100], 0.5 * t[:100] - 3, (0.5, -3.0), (0.1, 0.6),
                           tmp_path / "ros.png"),
        fg.benettin_running(t[1:200], 0.7 + 1 / t[1:200], tmp_path / "ben.png",
                           per_seed=np.c_[0.6 + 1 / t[1:200], 0.8 + 1 / t[1:200]]),
    ]
    for p in paths:
        _check(p)


def test_rejects_mismatched_and_non_png(tmp_path, motion):
    """Arrays of different lengths or a non-.png path are DataErrors."""
    t, q1, q2, _ = motion
    with pytest.raises(DataError, match="different lengths"):
        fg.joint_attractor(q1, q2[:-1], tmp_path / "x.png")
    with pytest.raises(DataError, match=".png"):
        fg.theta2_series(t, q2, tmp_path / "x.pdf")
