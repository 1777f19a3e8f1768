"""Figures are written as readable PNGs (synthetic data: a Lissajous arm motion)."""

import struct
from pathlib import Path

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
        fg.workspace_overlay((q1, q2), (q1 + 1e-3, q2), tmp_path / "overlay.png"),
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


def test_figures_draw_the_data(tmp_path, motion, monkeypatch):
    """What each figure draws is the data, checked against hand values (the figures are
    captured as they are saved; the PNGs are still written).

    References: the end-effector radius from the law of cosines with links 2 l = 0.5 m,
    r² = 0.25 + 0.25 + 0.5 cos θ2 (independent of the angle convention of x, y); the upward
    crossings of θ1 = 0.8 sin(πt/2) through 0.5 rad at t = (2/π) asin(0.625) + 4n (10 in 40 s),
    where θ2 and θ̇2 are the closed forms of the synthetic motion (measured errors: θ2 9e-12
    rad, bound 1e-9; θ̇2 3.6e-5 rad/s, from np.gradient's O(h²) differences, bound 2e-4);
    the error panels e2 and log10|e2|; L drawn in ms."""
    from matplotlib.figure import Figure

    captured = {}
    real = Figure.savefig

    def spy(fig, path, *args, **kwargs):
        captured[Path(path).name] = fig
        return real(fig, path, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", spy)
    t, q1, q2, dq2 = motion
    fg.workspace_path(q1, q2, tmp_path / "ws.png")
    x, y = captured["ws.png"].axes[0].lines[0].get_data()
    np.testing.assert_allclose(np.hypot(x, y) ** 2, 0.5 + 0.5 * np.cos(q2), rtol=0, atol=1e-12)

    fg.theta2_series(t, q2, tmp_path / "th2.png")
    assert np.array_equal(captured["th2.png"].axes[0].lines[0].get_ydata(), q2)

    e2 = 1e-3 * np.exp(-t) * np.cos(5 * t) + 1e-9
    fg.tracking_error(t, e2, tmp_path / "err.png")
    top, bottom = captured["err.png"].axes
    assert np.array_equal(top.lines[0].get_ydata(), e2)
    np.testing.assert_allclose(bottom.lines[0].get_ydata(), np.log10(np.abs(e2)), rtol=1e-15)

    tau = np.c_[np.sin(t), np.cos(t)]
    fg.control_inputs(t, tau, tmp_path / "tau.png")
    lines = captured["tau.png"].axes[0].lines
    assert [ln.get_label() for ln in lines] == ["τ1", "τ2"]
    assert all(np.array_equal(lines[j].get_ydata(), tau[:, j]) for j in (0, 1))

    L, m = np.repeat([5e-3, 15e-3], 10), np.r_[np.ones(10), np.linspace(-1, 2, 10)]
    fg.bifurcation(L, m, tmp_path / "bif.png")
    offsets = captured["bif.png"].axes[0].collections[0].get_offsets()
    np.testing.assert_allclose(offsets, np.c_[1e3 * L, m], rtol=1e-15)

    fg.poincare_map(t, q1, q2, dq2, tmp_path / "poin.png")
    px, py = captured["poin.png"].axes[0].lines[0].get_data()
    tc = 2 / np.pi * np.arcsin(0.625) + 4 * np.arange(10)
    q2c = 0.8 * np.sin(0.5 * np.pi * tc + 0.3) + 0.2 * np.sin(1.3 * tc)
    assert px.size == 10
    np.testing.assert_allclose(px, q2c, atol=1e-9)
    dq2c = 0.4 * np.pi * np.cos(0.5 * np.pi * tc + 0.3) + 0.26 * np.cos(1.3 * tc)
    np.testing.assert_allclose(py, dq2c, atol=2e-4)
