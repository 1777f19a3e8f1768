"""The chaos study of the delayed robot (paper Figs. 2-4): bifurcation maxima and Lyapunov.

References: the paper (L = 5 ms periodic, L = 15 ms chaotic) and the prototype figures of
/work/shared/notes/paper-reading.md (largest exponent ≈ −0.93 /s at 5 ms, ≈ +0.76..0.81 /s at
15 ms). Long runs of this code (200 s, 4 seeds): −0.939 ± 0.001 /s and +0.711 ± 0.042 /s.
"""

import subprocess
import sys

import numpy as np
import pytest

from ros_fdsmc.analysis.bifurcation import bifurcation_diagram, local_maxima
from ros_fdsmc.analysis.delay_lyapunov import (
    delay_step,
    lyapunov_from_series,
    max_lyapunov_delay,
)
from ros_fdsmc.cli import main
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.batch import simulate_pd_batch

NOTES_5MS = -0.93  # paper-reading.md, Benettin on the delay system
NOTES_15MS = (0.76, 0.81)


@pytest.fixture(scope="module")
def diagram():
    """Maxima of θ2 over [15, 30] s at L = 5 and 15 ms (one batch, in this process)."""
    return bifurcation_diagram([5e-3, 15e-3], duration=30.0, transient=15.0, workers=1)


def test_period_one_at_5ms(diagram):
    """L = 5 ms is period-1 (paper Fig. 2a): one θ2 maximum per 4 s reference period, all
    equal. After 15 s at λ ≈ −0.94 /s the orbit is within e^−14 ≈ 1e-6 of the limit cycle, and
    the parabolic refinement is exact to O(h⁴) ≈ 1e-12 rad at 1 ms: one value to 1e-6 rad."""
    m = diagram.maxima_at(0)
    assert m.size == 4  # (30 − 15) s / 4 s
    assert np.ptp(m) < 1e-6
    assert diagram.n_distinct(0, tol=1e-6) == 1
    assert not diagram.diverged.any()


def test_spread_at_15ms(diagram):
    """L = 15 ms is chaotic (paper Fig. 2b): many maxima (bursts) spread over radians."""
    m = diagram.maxima_at(1)
    assert m.size > 20
    assert np.ptp(m) > 1.0
    assert diagram.n_distinct(1) > 20
    assert diagram.L_of_maxima.shape == diagram.maxima.shape


def test_pool_matches_inline():
    """Chunks computed in worker processes equal the in-process result bit for bit (the
    batch is bit-identical to the scalar path, so chunking cannot change a robot)."""
    L = [14e-3, 15e-3, 16e-3]
    a = bifurcation_diagram(L, duration=3.0, transient=1.0, workers=1)
    b = bifurcation_diagram(L, duration=3.0, transient=1.0, workers=2, chunk=2)
    np.testing.assert_array_equal(a.index, b.index)
    np.testing.assert_array_equal(a.maxima, b.maxima)


@pytest.mark.parametrize("h", [0.1, 0.05])
def test_local_maxima_parabolic(h):
    """Maxima of sin t sampled at h: value exact to O(h⁴) (measured 1.8e-6 at h = 0.1, ratio
    ≈ 12 per halving); bound h⁴ / 10. Time error O(h²): bound h² / 2."""
    t = np.arange(0.0, 20.0, h) + 0.0123
    col, tm, v = local_maxima(t, np.sin(t)[:, None])
    assert col.size == 3 and np.all(col == 0)
    assert np.abs(v - 1.0).max() < h**4 / 10
    dt = np.angle(np.exp(1j * (tm - np.pi / 2)))
    assert np.abs(dt).max() < h**2 / 2


def test_bifurcation_rejects_bad_input():
    """L off the grid, transient >= duration and unknown coordinates are ParameterErrors."""
    with pytest.raises(ParameterError, match="`L`"):
        bifurcation_diagram([5.5e-3], duration=1.0, transient=0.0)
    with pytest.raises(ParameterError, match="`transient`"):
        bifurcation_diagram([5e-3], duration=1.0, transient=1.0)
    with pytest.raises(ParameterError, match="`coord`"):
        bifurcation_diagram([5e-3], duration=1.0, transient=0.0, coord="x")


def test_delay_step_is_the_batch_simulation():
    """Iterating the Benettin map from the zero state (zero history) reproduces
    simulate_pd_batch at L = 15 ms bit for bit (same arithmetic, docs/semantics.md)."""
    step, dim = delay_step(15e-3)
    assert dim == 4 + 2 * 15
    Z = np.zeros((1, dim))
    for _ in range(2000):
        Z = step(Z)
    r = simulate_pd_batch([15e-3], 2.0)
    np.testing.assert_array_equal(Z[0, :2], r.theta[-1, 0])
    np.testing.assert_array_equal(Z[0, 2:4], r.dtheta[-1, 0])


def test_lyapunov_negative_at_5ms():
    """L = 5 ms: λ < 0, near the notes' −0.93 /s. A 10 s window is 2.5 reference periods, so
    the finite-time value is off by the within-period oscillation of the contraction rate
    (measured −1.09 ± 0.07); tolerance 3 standard errors across seeds + 0.05."""
    r = max_lyapunov_delay(5e-3, duration=10.0, transient=5.0, seeds=2)
    assert r.exponent < 0.0
    assert abs(r.exponent - NOTES_5MS) < 3 * r.stderr + 0.05
    assert r.per_sample == pytest.approx(r.exponent * 0.05, rel=1e-12)


def test_lyapunov_positive_at_15ms():
    """L = 15 ms: λ > 0 by more than 3 standard errors, and within 3 standard errors (+ half
    the notes' range) of the notes' 0.76..0.81 /s. A 20 s, 4-seed run: SE ≈ 0.14 /s (the
    bursts make finite-time estimates scatter; 200 s gives SE 0.04)."""
    r = max_lyapunov_delay(15e-3, duration=20.0, transient=5.0, seeds=4)
    assert r.exponent > 3 * r.stderr > 0.0
    mid, half = np.mean(NOTES_15MS), np.ptp(NOTES_15MS) / 2
    assert abs(r.exponent - mid) < 3 * r.stderr + half
    assert r.benettin.running.shape == (200,)  # 20 s / 0.1 s renormalisation


def test_lyapunov_from_series_units(logistic_x):
    """The data-based helper returns Rosenstein's exponent and λ·Δt (logistic map r = 4,
    ln 2 per iteration; Rosenstein's accuracy there is ±15 %, docs/analysis.md)."""
    s = lyapunov_from_series(logistic_x, 1.0, sample_interval=2.0)
    assert s.exponent == pytest.approx(np.log(2.0), rel=0.15)
    assert s.per_sample == pytest.approx(2.0 * s.exponent, rel=1e-12)


def test_lyapunov_rejects_bad_input():
    """A dead time off the 1 ms grid or a negative duration is a ParameterError."""
    with pytest.raises(ParameterError, match="`L`"):
        max_lyapunov_delay(15.5e-3, duration=1.0)
    with pytest.raises(ParameterError, match="`duration`"):
        max_lyapunov_delay(15e-3, duration=-1.0)


@pytest.mark.parametrize("argv", [
    ["bifurcation", "--L-min", "0.02", "--L-max", "0.01", "--n", "3"],
    ["bifurcation", "--n", "0"],
    ["bifurcation", "--L-min", "0.0105", "--L-max", "0.02", "--n", "3"],
    ["bifurcation", "--duration", "-5"],
    ["lyapunov", "--L", "0.0155"],
    ["lyapunov", "--L", "0.015", "--duration", "-1"],
])
def test_cli_errors_exit_2(argv, capsys):
    """User errors print one line on stderr and exit with status 2 (no traceback)."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error:" in err[0]


def test_cli_bifurcation_writes_files(tmp_path, capsys):
    """``bifurcation`` writes the PNG and the npz (a 2 s, 2-robot run), and their contents are
    the maxima of θ2 after the transient.

    Reference: the same two robots through ``simulate_pd_batch`` and scipy.signal.find_peaks
    on the raw samples (independent of ``local_maxima``). On [1, 2] s the L = 5 ms robot has one
    peak (sample 1.085 s, 0.742163 rad) and the L = 15 ms one none. The npz refines the peak
    with a parabola: its time within half a sample (0.5 ms) of the raw one and its value at or
    above the raw sample by at most h² max|θ2''| / 8 = 2.3e-7 rad (max|θ2''| = 1.8 rad/s² here;
    bound 1e-6)."""
    import json

    from scipy.signal import find_peaks

    rc = main(["bifurcation", "--L-min", "0.005", "--L-max", "0.015", "--n", "2",
               "--duration", "2", "--transient", "1", "--workers", "1", "--out",
               str(tmp_path), "--json", "--quiet"])
    assert rc == 0
    assert (tmp_path / "bifurcation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = np.load(tmp_path / "bifurcation.npz")
    np.testing.assert_allclose(data["L"], [5e-3, 15e-3])
    report = json.loads(capsys.readouterr().out)
    ref = simulate_pd_batch([0.005, 0.015], 2.0, record_every=1)
    after = ref.t >= 1.0
    t = ref.t[after]
    peaks = [find_peaks(ref.theta[after, i, 1])[0] for i in range(2)]
    assert [p.size for p in peaks] == [1, 0]
    assert [row["n_maxima"] for row in report["L"]] == [1, 0]
    assert list(data["index"]) == [0] and not data["diverged"].any()
    raw_t, raw_v = t[peaks[0][0]], ref.theta[after, 0, 1][peaks[0][0]]
    assert abs(float(data["times"][0]) - raw_t) <= 0.5e-3
    assert 0.0 <= float(data["maxima"][0]) - raw_v < 1e-6
    assert report["L"][0]["min"] == report["L"][0]["max"] == float(data["maxima"][0])


def test_no_rclpy_no_matplotlib_at_import():
    """The chaos modules import with rclpy, rosbags and matplotlib unimportable (matplotlib
    is imported lazily by the drawing functions only)."""
    mods = ["ros_fdsmc.analysis.bifurcation", "ros_fdsmc.analysis.delay_lyapunov",
            "ros_fdsmc.analysis.figures", "ros_fdsmc.bench.chaos"]
    code = ("import sys, importlib\n"
            "for b in ('rclpy', 'rosbags', 'mcap', 'matplotlib'): sys.modules[b] = None\n"
            f"for m in {mods!r}: importlib.import_module(m)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
