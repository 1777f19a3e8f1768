"""The tangent (variational) Lyapunov estimate of the delayed robot, and the twin diagnostic.

References: the numpy one-step maps ``delay_step`` / ``continuous_step`` (the compiled maps
must be them bit for bit), a central finite difference of those maps (the complex-step
Jacobian-vector product must equal it), the period-1 orbit's Floquet exponent at L = 5 ms
(−0.928 1/s, jitcdde's ``jitcdde_lyap`` on the continuous DDE, 1000 s, and the project's
continuous and digital tangent runs agree with it), and the twin table of docs/analysis.md (its
d0 dependence).
"""

import numpy as np
import pytest

from ros_fdsmc.analysis.delay_lyapunov import (
    continuous_step,
    delay_step,
    max_lyapunov_delay,
)
from ros_fdsmc.analysis.tangent import EPS, tangent_benettin
from ros_fdsmc.analysis.tangent_kernels import tangent_advance
from ros_fdsmc.errors import ParameterError

FLOQUET_5MS = -0.928  # 1/s: jitcdde on the continuous DDE (1000 s); period-1 orbit
LOOPS = ("digital", "continuous")


def _numpy_map(loop: str, L: float, dt: float):
    if loop == "digital":
        return delay_step(L, control_period=dt)
    return continuous_step(L, dt=dt)


def _start(dim: int) -> np.ndarray:
    Z = np.zeros((2, dim))
    Z[1, :4] = 1e-3 * np.random.default_rng(1).standard_normal(4)
    return Z


@pytest.mark.parametrize("loop", LOOPS)
def test_compiled_map_is_the_numpy_map(loop):
    """Reference: the numpy map of the same loop. 2000 steps (2 s) at L = 15 ms from the zero
    history and from an offset start: equal bit for bit; and the real part of a complex-step
    run from there equals the float run bit for bit (the ε² terms round away)."""
    step, dim = _numpy_map(loop, 15e-3, 1e-3)
    advance, dim2 = tangent_advance(15e-3, loop=loop, dt=1e-3)
    assert dim2 == dim
    Z = _start(dim)
    K = Z.copy()
    for _ in range(2000):
        Z = step(Z)
    advance(K, 0, 2000)
    np.testing.assert_array_equal(K, Z)
    C = K + 1j * EPS * np.random.default_rng(2).standard_normal(K.shape)
    advance(C, 2000, 500)
    advance(K, 2000, 500)
    np.testing.assert_array_equal(C.real, K)


@pytest.mark.parametrize("loop", LOOPS)
@pytest.mark.parametrize("steps", [1, 100])
def test_jvp_equals_central_difference(loop, steps):
    """Reference: the central difference (F(x + δv) − F(x − δv)) / 2δ of the numpy map over
    ``steps`` steps (one period, and one renormalisation cycle of 0.1 s), δ = 1e-6 on a unit v,
    at a chaotic state (L = 15 ms, after 3 s). Its error is O(δ² F''') + O(1e-16 / δ), about
    1e-10 relative here, so a 1e-6 relative agreement tests the complex-step Jacobian."""
    dt = 1e-3
    step, dim = _numpy_map(loop, 15e-3, dt)
    advance, _ = tangent_advance(15e-3, loop=loop, dt=dt)
    X = _start(dim)[1:]
    advance(X, 0, 3000)
    v = np.random.default_rng(3).standard_normal(X.shape)
    v /= np.linalg.norm(v)
    C = X + 1j * EPS * v
    advance(C, 3000, steps)
    jvp = C.imag / EPS

    def F(x: np.ndarray) -> np.ndarray:
        f, _ = _numpy_map(loop, 15e-3, dt)
        for _ in range(3000):  # the maps count their calls: bring a fresh one to step 3000
            f(np.zeros_like(x))
        for _ in range(steps):
            x = f(x)
        return x

    delta = 1e-6
    fd = (F(X + delta * v) - F(X - delta * v)) / (2 * delta)
    assert np.linalg.norm(jvp - fd) < 1e-6 * np.linalg.norm(fd)
    assert np.linalg.norm(fd) > 1e-3  # a non-trivial product


@pytest.mark.parametrize("loop", LOOPS)
def test_tangent_exponent_at_5ms_is_the_floquet_exponent(loop):
    """L = 5 ms, period-1 orbit: the tangent exponent is its largest Floquet exponent,
    −0.928 ± 0.005 1/s (jitcdde, continuous DDE). 200 s after 20 s + 20 s, 4 seeds × 5 blocks;
    measured −0.92840 ± 0.00006 (continuous, RK4 1 ms) and −0.92838 ± 0.00005 (digital,
    h = 1 ms)."""
    r = max_lyapunov_delay(5e-3, duration=200.0, loop=loop)
    assert abs(r.exponent - FLOQUET_5MS) < 0.005
    assert r.stderr < 0.001
    assert r.settings["method"] == "tangent" and r.settings["d0"] is None
    assert r.benettin.method == "tangent" and np.isnan(r.benettin.d0)
    assert r.per_sample == pytest.approx(r.exponent * 0.05, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("loop", LOOPS)
def test_tangent_does_not_depend_on_the_renormalisation_period(loop):
    """Chaotic L = 15 ms, 200 s × 4 seeds: halving the renormalisation period (0.1 → 0.05 s)
    changes the estimate by less than its standard error. The tangent is linear, so in exact
    arithmetic the ln growth over a cycle is the sum of its halves: the difference is the
    rounding of the rescaling, amplified by the bursts' transient (non-normal) growth of the
    tangent; measured 2.6e-8 1/s (digital), bound 1e-6, five orders below the SE (≈ 0.05)."""
    a = max_lyapunov_delay(15e-3, duration=200.0, loop=loop)
    b = max_lyapunov_delay(15e-3, duration=200.0, loop=loop, renorm_every=50)
    assert abs(a.exponent - b.exponent) < min(a.stderr, 1e-6)
    assert a.exponent > 2 * a.stderr  # chaotic


@pytest.mark.slow
@pytest.mark.parametrize(("loop", "coarse", "fine"), [
    ("continuous", {"dde_step": 1e-3}, {"dde_step": 0.5e-3}),
    ("digital", {"substeps": 1}, {"substeps": 2}),
])
def test_tangent_does_not_depend_on_the_integrator_step(loop, coarse, fine):
    """Chaotic L = 15 ms, 200 s × 4 seeds × 5 blocks: halving the RK4 step (continuous: 1 →
    0.5 ms; digital: one → two RK4 steps per 1 ms period, same hold) changes the estimate by
    less than its standard error. Measured: continuous +0.517 ± 0.066 → +0.470 ± 0.040,
    digital +0.587 ± 0.045 → +0.603 ± 0.035."""
    a = max_lyapunov_delay(15e-3, duration=200.0, loop=loop, **coarse)
    b = max_lyapunov_delay(15e-3, duration=200.0, loop=loop, **fine)
    assert abs(a.exponent - b.exponent) < a.stderr
    assert a.exponent > 2 * a.stderr and b.exponent > 2 * b.stderr


@pytest.mark.slow
def test_twin_depends_on_d0_the_tangent_does_not():
    """Reference: the twin table of docs/analysis.md (digital, L = 10 ms, 100 s × 2 seeds ×
    5 blocks): d0 = 1e-11 gives +3.24 ± 0.14, 1e-8 +1.85 ± 0.12, 1e-5 +1.20 ± 0.09 1/s — the
    d0 dependence an exponent cannot have. The twins' values are pinned to ±0.01 (seeded,
    deterministic) and must decrease with d0 by many standard errors; the tangent estimate of
    the same runs is one value, far below all of them, and refuses a d0."""
    got = {d0: max_lyapunov_delay(10e-3, duration=100.0, seeds=2, method="twin", d0=d0)
           for d0 in (1e-11, 1e-8, 1e-5)}
    for d0, want in ((1e-11, 3.236), (1e-8, 1.851), (1e-5, 1.203)):
        assert got[d0].exponent == pytest.approx(want, abs=0.01)
        assert got[d0].settings["d0"] == d0 and got[d0].benettin.method == "twin"
    hi, lo = got[1e-11], got[1e-5]
    assert hi.exponent - lo.exponent > 5 * np.hypot(hi.stderr, lo.stderr)
    t = max_lyapunov_delay(10e-3, duration=100.0, seeds=2)
    assert t.exponent + 3 * t.stderr < lo.exponent
    with pytest.raises(ParameterError, match="`d0`"):
        max_lyapunov_delay(10e-3, duration=1.0, d0=1e-8)


def test_tangent_benettin_on_a_linear_map():
    """Reference: x ← A x with A = diag(2, 0.5) has largest exponent ln 2 per step exactly;
    a time-dependent map is called with its step index."""
    calls = []

    def advance(Z, k0, n):
        calls.append(k0)
        for _ in range(n):
            Z[:, 0] *= 2.0
            Z[:, 1] *= 0.5
            Z[:, 0] -= 0.0 * Z[:, 1]

    r = tangent_benettin(advance, np.ones((2, 2)), n_steps=40, renorm_every=4, transient=3,
                         align=8, blocks=2)
    assert r.exponent == pytest.approx(np.log(2.0), rel=1e-9)  # e2 left after 8 steps: 4^-8
    assert calls[:3] == [0, 3, 7]
    with pytest.raises(ParameterError, match="`blocks`"):
        tangent_benettin(advance, np.ones(2), n_steps=4, renorm_every=4, blocks=2)


def test_cli_range_and_plot(tmp_path, capsys):
    """``lyapunov --L-range 5 7 1 ms --plot``: one JSON row per L in order (method tangent,
    d0 null), and a PNG; the onset helper finds no chaos among these period-1 values;
    ``--plot-from`` redraws saved scans (and a missing file is a one-line error, exit 2)."""
    import json

    from ros_fdsmc.analysis.lyapunov_figure import chaos_onset
    from ros_fdsmc.cli import main

    png = tmp_path / "lam.png"
    rc = main(["lyapunov", "--L-range", "0.005", "0.007", "0.001", "--duration", "2",
               "--transient", "1", "--align", "1", "--seeds", "2", "--blocks", "2", "--json",
               "--quiet", "--plot", str(png)])
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["L"] for r in rows] == [0.005, 0.006, 0.007]
    assert all(r["method"] == "tangent" and r["d0"] is None for r in rows)
    assert all(r["exponent_per_s"] < 0 for r in rows)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert chaos_onset(rows) is None
    saved = tmp_path / "scan.json"
    saved.write_text(json.dumps(rows))
    png2 = tmp_path / "overlay.png"
    assert main(["lyapunov", "--plot-from", str(saved), str(saved), "--plot", str(png2),
                 "--quiet"]) == 0
    assert "onset (lambda > 2 SE) none" in capsys.readouterr().out
    assert png2.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["lyapunov", "--plot-from", str(tmp_path / "missing.json"), "--plot",
                 str(png2)]) == 2
    assert chaos_onset([{"L": 0.01, "exponent_per_s": 0.3, "stderr_per_s": 0.1},
                        {"L": 0.009, "exponent_per_s": 0.1, "stderr_per_s": 0.1}]) == 0.01


@pytest.mark.parametrize("loop", LOOPS)
def test_compiled_simulation_is_the_batch_simulation(loop):
    """Reference: ``simulate_pd_batch`` / ``simulate_continuous_batch`` (numpy, the
    bifurcation diagram's former paths): the compiled robot-by-robot run gives the same
    samples bit for bit (L = 0 or 3 ms and 15 ms, 2 s at 0.5 ms, every 4th sample from
    0.5 s)."""
    from ros_fdsmc.analysis.tangent_kernels import (
        simulate_continuous_compiled,
        simulate_pd_compiled,
    )
    from ros_fdsmc.sim.batch import simulate_pd_batch
    from ros_fdsmc.sim.continuous import simulate_continuous_batch

    kw = {"record_every": 4, "record_from": 0.5}
    if loop == "digital":
        L = [0.0, 15e-3]
        a = simulate_pd_batch(L, 2.0, control_period=0.5e-3, **kw)
        b = simulate_pd_compiled(L, 2.0, control_period=0.5e-3, **kw)
    else:
        L = [3e-3, 15e-3]
        a = simulate_continuous_batch(L, 2.0, dt=0.5e-3, **kw)
        b = simulate_continuous_compiled(L, 2.0, dt=0.5e-3, **kw)
    for f in ("t", "L", "theta", "dtheta"):
        np.testing.assert_array_equal(getattr(b, f), getattr(a, f))
