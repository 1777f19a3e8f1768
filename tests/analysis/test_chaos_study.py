"""The chaos study of the delayed robot (paper Figs. 2-4): bifurcation maxima and Lyapunov.

References: the paper (L = 5 ms periodic, L = 15 ms chaotic), jitcdde's −0.928 /s at 5 ms for
the continuous DDE, and long runs of this code's tangent estimate (docs/chaos/*.json, written by
the `ros-fdsmc lyapunov --L-range ... --json` commands of docs/analysis.md: 1000 s after a 20 s
transient and 20 s of alignment, 4 seeds × 10 blocks), which pin the chaotic L = 15 ms values.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from ros_fdsmc.analysis.bifurcation_diagram import bifurcation_diagram, local_maxima
from ros_fdsmc.analysis.delay_lyapunov import (
    delay_step,
    lyapunov_from_series,
    max_lyapunov_delay,
)
from ros_fdsmc.cli import main
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.batch import simulate_pd_batch

JITCDDE_5MS = -0.928  # jitcdde_lyap on the continuous DDE, 1000 s
#: Long-run tangent values (1/s) and their standard errors (see test_exponent_at_15ms_pinned).
DIGITAL_15MS, DIGITAL_15MS_SE = 0.5763, 0.0159
CONTINUOUS_15MS, CONTINUOUS_15MS_SE = 0.5337, 0.0178
#: Spread of 40 s estimates in those runs: the 100 s block spread × √(100 / 40).
SIGMA40 = {"digital": 0.159, "continuous": 0.178}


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


@pytest.mark.slow
@pytest.mark.parametrize(("loop", "duration", "settle", "pinned", "long_se"), [
    ("digital", 200.0, 20.0, DIGITAL_15MS, DIGITAL_15MS_SE),
    ("continuous", 200.0, 20.0, CONTINUOUS_15MS, CONTINUOUS_15MS_SE),
])
def test_exponent_at_15ms_pinned(loop, duration, settle, pinned, long_se):
    """L = 15 ms, chaotic: the tangent estimate over ``duration`` × 8 seeds (after ``settle``
    s of transient and as much alignment) lies within a fixed band of the long-run value.
    Long runs (docs/chaos/lyapunov_digital_h1ms.json, lyapunov_continuous.json): 1000 s ×
    4 seeds × 10 blocks after 20 s + 20 s; digital (h = 1 ms) +0.5763 ± 0.0159, continuous
    (RK4 step 0.5 ms) +0.5337 ± 0.0178 1/s (jitcdde's continuous value +0.54 ± 0.03). A T s
    seed estimate scatters by σ40·√(40/T) (σ of a mean over independent stretches), 8 seeds
    divide that by √8 (SE_test ≈ 0.025); band = 3·√(SE_test² + SE_long²) ≈ ±0.09, fixed in
    advance."""
    r = max_lyapunov_delay(15e-3, duration=duration, transient=settle, align=settle, seeds=8,
                           blocks=1, loop=loop, dde_step=0.5e-3)
    se_test = SIGMA40[loop] * np.sqrt(40.0 / duration) / np.sqrt(8)
    band = 3.0 * np.hypot(se_test, long_se)
    assert abs(r.exponent - pinned) < band
    assert r.exponent > 0.0
    assert r.benettin.running.shape == (round(10 * duration),)  # renormalised every 0.1 s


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
    ["lyapunov", "--L", "0.0", "--loop", "continuous"],
    ["lyapunov", "--L", "0.015", "--loop", "continuous", "--dde-step", "0.0004"],
    ["lyapunov", "--L", "0.015", "--blocks", "0"],
    ["lyapunov", "--L", "0.015", "--d0", "1e-8"],
    ["lyapunov", "--L", "0.015", "--method", "twin", "--d0", "-1"],
    ["lyapunov", "--L", "0.015", "--L-range", "0.005", "0.01", "0.001"],
    ["lyapunov", "--L-range", "0.01", "0.005", "0.001"],
    ["lyapunov", "--L", "0.015", "--plot", "x.pdf"],
    ["bifurcation", "--L-min", "0", "--L-max", "0.002", "--n", "3", "--loop", "continuous"],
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


def test_cli_lyapunov_continuous_json(capsys):
    """``lyapunov --loop continuous --json`` on a 2 s run at L = 5 ms: one JSON object naming
    the loop and the step, its exponent negative (the 5 ms orbit contracts at ≈ −0.93 /s; a
    2 s window after 1 s of start-up reads −0.9 ± 0.1), the history state 8 (L/dt + 1) long."""
    rc = main(["lyapunov", "--L", "0.005", "--duration", "2", "--transient", "1", "--align",
               "1", "--seeds", "2", "--blocks", "2", "--loop", "continuous", "--dde-step",
               "0.001", "--json", "--quiet"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["loop"] == "continuous" and out["step"] == 0.001
    assert out["state_dim"] == 8 * 6
    assert -1.2 < out["exponent_per_s"] < -0.6
    assert np.shape(out["block_exponents_per_s"]) == (2, 2)


def test_no_rclpy_no_matplotlib_at_import():
    """The chaos modules import with rclpy, rosbags and matplotlib unimportable (matplotlib
    is imported lazily by the drawing functions only)."""
    mods = ["ros_fdsmc.analysis.bifurcation_diagram", "ros_fdsmc.analysis.delay_lyapunov",
            "ros_fdsmc.analysis.figures", "ros_fdsmc.bench.chaos", "ros_fdsmc.sim.continuous",
            "ros_fdsmc.cli.reproduce_chaos"]
    code = ("import sys, importlib\n"
            "for b in ('rclpy', 'rosbags', 'mcap', 'matplotlib'): sys.modules[b] = None\n"
            f"for m in {mods!r}: importlib.import_module(m)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
