"""The continuous loop (the paper's delay-differential equation, ros_fdsmc/sim/continuous.py).

References: the exact solution on [L, 2L] (the history there is the zero past, so the torque is
a known function of time and the DDE is an ODE, solved by DOP853 at rtol 1e-13); self-convergence
(RK4 with a fourth-order Hermite history: error ratio 16 per halving of the step); and an
independent integrator, jitcdde (adaptive Bogacki-Shampine with its own Hermite history,
rtol = atol = 1e-12), started at 2L from the exact history on [L, 2L] so that neither side
smooths the jump of the torque at t = L.
"""

import contextlib
import math
import tempfile

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ros_fdsmc.core.robot import NOMINAL, acceleration
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim import build_scenario
from ros_fdsmc.sim.continuous import make_dde_step, simulate_continuous, simulate_continuous_batch

REF, GAINS = ReferenceTrajectory(), PDGains()


def _first_interval_rhs(L):
    """Right-hand side on [L, 2L]: τ(t) = PD(t − L) of the zero state, the same on both joints."""
    A, w = REF.amplitude, REF.omega

    def f(t, y):
        u = GAINS.K_p * A * math.sin(w * (t - L)) + GAINS.K_d * A * w * math.cos(w * (t - L))
        a1, a2 = acceleration(y[1], y[2], y[3], u, u, NOMINAL.coeffs)
        return [y[2], y[3], a1, a2]

    return f


def test_zero_past_and_exact_first_interval():
    """θ ≡ 0 on [0, L] exactly (τ = 0 there, the step ending at L included); at 2L the state
    equals DOP853 on the known-torque ODE to 1e-10 (measured 6.9e-13 rad, 2.3e-11 rad/s at
    dt = 0.25 ms: RK4's local error dt⁵ θ⁽⁵⁾ over 20 steps)."""
    L = 5e-3
    r = simulate_continuous_batch([L], 2 * L, dt=0.25e-3)
    assert np.all(r.theta[:21] == 0.0) and np.all(r.dtheta[:21] == 0.0)
    assert np.all(r.dtheta[21:, 0, 1] > 0.0)
    s = solve_ivp(_first_interval_rhs(L), (L, 2 * L), [0, 0, 0, 0], method="DOP853",
                  rtol=1e-13, atol=1e-15)
    assert np.abs(r.theta[-1, 0] - s.y[:2, -1]).max() < 1e-10
    assert np.abs(r.dtheta[-1, 0] - s.y[2:, -1]).max() < 1e-10


@pytest.mark.parametrize("L", [5e-3, 15e-3])
def test_fourth_order_convergence(L):
    """Max error over 1 s (θ at every ms) against dt = 1/8 ms falls by 16 per halving of dt.
    Over 2 s against 1/16 ms the measured ratios were 15.9-17.0 (L = 5 ms) and 17.8-18.9
    (15 ms); asserted > 12 (order > 3.6: a third-order history or a mishandled jump at t = L
    gives 8 or less; the 1/8 ms reference's own error, 1/16 of the 1/4 ms one, lowers the last
    ratio by at most 7 %)."""
    runs = {}
    for dt in (1e-3, 0.5e-3, 0.25e-3, 0.125e-3):
        r = simulate_continuous_batch([L], 1.0, dt=dt, record_every=round(1e-3 / dt))
        runs[dt] = r.theta[:, 0]
    fine = runs.pop(0.125e-3)
    err = [np.abs(runs[dt] - fine).max() for dt in (1e-3, 0.5e-3, 0.25e-3)]
    assert err[0] / err[1] > 12 and err[1] / err[2] > 12


def test_batch_of_dead_times_equals_single_runs():
    """Robots with different L in one batch (per-row history indices) equal their single
    runs to rounding: 1e-12 rad after 2 s (the per-row path uses numpy's sin/cos for θ_d, the
    single-L path math's; they may differ by an ulp)."""
    Ls = [3e-3, 5e-3, 15e-3]
    b = simulate_continuous_batch(Ls, 2.0, dt=0.5e-3, record_every=2)
    for i, L in enumerate(Ls):
        one = simulate_continuous_batch([L], 2.0, dt=0.5e-3, record_every=2)
        np.testing.assert_allclose(b.theta[:, i], one.theta[:, 0], rtol=0, atol=1e-12)


def _jitcdde_run(L, T):
    """θ, θ̇ at 1 ms steps on (2L, T] from jitcdde, or skip if it cannot compile."""
    jitcdde = pytest.importorskip("jitcdde")
    se = pytest.importorskip("symengine")
    y, t = jitcdde.y, jitcdde.t
    A, w = REF.amplitude, REF.omega
    tau = [GAINS.K_p * (A * se.sin(w * (t - L)) - y(i, t - L))
           + GAINS.K_d * (A * w * se.cos(w * (t - L)) - y(2 + i, t - L)) for i in (0, 1)]
    J1, J2, beta, D1, D2 = NOMINAL.coeffs
    c, s = se.cos(y(1)), se.sin(y(1))
    M11, M12 = J1 + J2 + 2 * beta * c, J2 + beta * c
    r1 = tau[0] + beta * (2 * y(2) * y(3) + y(3) ** 2) * s - D1 * y(2)
    r2 = tau[1] - beta * y(2) ** 2 * s - D2 * y(3)
    det = M11 * J2 - M12 * M12
    dde = jitcdde.jitcdde([y(2), y(3), (J2 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det],
                          max_delay=L, verbose=False)
    f = _first_interval_rhs(L)
    sol = solve_ivp(f, (L, 2 * L), [0, 0, 0, 0], method="DOP853", rtol=1e-13, atol=1e-15,
                    dense_output=True)
    for tt in np.linspace(L, 2 * L, 101):
        dde.add_past_point(tt, sol.sol(tt), f(tt, sol.sol(tt)))
    try:
        # jitcdde builds with setuptools in the working directory: not in the repository,
        # whose pyproject.toml the venv's setuptools would read
        with contextlib.chdir(tempfile.mkdtemp(prefix="jitcdde-")):
            dde.compile_C(simplify=False, verbose=False)
    except Exception as exc:  # no C compiler, or it failed: not this code's fault
        pytest.skip(f"jitcdde could not compile its C module: {exc}")
    dde.set_integration_parameters(rtol=1e-12, atol=1e-12)
    dde.initial_discontinuities_handled = True  # the past is the exact solution on [L, 2L]
    ts = np.arange(round(2 * L * 1e3) + 1, round(T * 1e3) + 1) * 1e-3
    return ts, np.array([dde.integrate(tt) for tt in ts])


@pytest.mark.parametrize(("L", "tol_q", "tol_dq"), [(5e-3, 1e-10, 1e-8), (15e-3, 1e-7, 1e-5)])
def test_agrees_with_jitcdde(L, tol_q, tol_dq):
    """Over 2 s at dt = 1/8 ms, θ and θ̇ agree with jitcdde. Measured 6.0e-12 rad and
    1.4e-9 rad/s at 5 ms, 7.6e-9 rad and 8.6e-7 rad/s at 15 ms (chaotic: the bursts amplify
    both integrators' errors); each bound is about 10x the measured difference, which is
    this code's own step error (the self-convergence test) at dt = 1/8 ms."""
    ts, ref = _jitcdde_run(L, 2.0)
    r = simulate_continuous_batch([L], 2.0, dt=0.125e-3, record_every=8)
    k = np.rint(ts / 1e-3).astype(int)
    assert np.abs(r.theta[k, 0] - ref[:, 0:2]).max() < tol_q
    assert np.abs(r.dtheta[k, 0] - ref[:, 2:4]).max() < tol_dq


def test_simulate_continuous_result():
    """The chaos scenario in the continuous loop: samples every ms, the applied torque is the
    command d samples earlier (zero before L), and it equals the batch integrator exactly."""
    sc = build_scenario("chaos", duration=1.0, L=5e-3)
    res = simulate_continuous(sc)
    assert res.t.shape == (1001,) and res.master.theta.shape == (1001, 2)
    np.testing.assert_array_equal(res.master.tau_app[:5], 0.0)
    np.testing.assert_array_equal(res.master.tau_app[5:], res.master.tau_cmd[:-5])
    b = simulate_continuous_batch([5e-3], 1.0, dt=0.25e-3, record_every=4)
    np.testing.assert_array_equal(res.master.theta, b.theta[:, 0])
    assert res.scenario["loop"] == "continuous"


def test_bad_input():
    """L off the step grid or zero, and a scenario with a slave, name the parameter."""
    with pytest.raises(ParameterError, match="`L`"):
        make_dde_step(5.1e-3, dt=1e-3)
    with pytest.raises(ParameterError, match="`L`"):
        simulate_continuous_batch([0.0], 1.0)
    with pytest.raises(ParameterError, match="`loop`"):
        simulate_continuous(build_scenario("sync-nominal", duration=1.0))
