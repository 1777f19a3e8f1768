"""The adaptive FDSMC against its targets and the reference simulation.

Every number is a deterministic reference simulation (seeded noise, fixed-step RK4), so the
measured values repeat to the last bit on one platform; the asserted bounds are the study's
targets (or its goals where met with margin), the measured values quoted in each docstring.
"""

import itertools
import math
import os

import numpy as np
import pytest

from ros_fdsmc.analysis.adaptive import box_draw, run_case, scenario_for
from ros_fdsmc.control.afdsmc import AFDSMC, AFDSMCConfig, AFDSMCController, _project
from ros_fdsmc.core.robot import NOMINAL, mass_matrix
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim import simulate
from ros_fdsmc.sim.controllers import make_controller

_ids = itertools.count()


@pytest.fixture(scope="module")
def eq26_runs():
    """20 s, Eq. 26 slave, torque through 15 ms: afdsmc and fdsmc."""
    return {c: run_case({"case": "eq26", "controller": c}) for c in ("afdsmc", "fdsmc")}


def test_factory_builds_afdsmc_with_pi_hat_diagnostics():
    """`afdsmc` is a controller kind; its diagnostics carry pi^ under labels (the controller
    node publishes [k, *diagnostics] with these labels), starting at the nominal model."""
    sc = scenario_for("eq26", duration=0.01)
    c = make_controller(sc)
    assert isinstance(c, AFDSMCController) and c.delay_steps == 15
    assert c.diagnostic_labels[4:9] == ("J1_hat", "J2_hat", "beta_hat", "D1_hat", "D2_hat")
    assert len(c.diagnostics) == len(c.diagnostic_labels)
    assert c.estimate == NOMINAL.coeffs


def test_parameter_file_overrides_and_bad_values():
    """Estimator options come from the controller block; bad values name the parameter."""
    sc = scenario_for("eq26", duration=0.01, params={"forgetting": 0.999, "K_p": 50.0})
    c = make_controller(sc)
    assert (c.cfg.forgetting, c.cfg.K_p, c.cfg.filter_time) == (0.999, 50.0, AFDSMC.filter_time)
    for field, value, needle in [("forgetting", 1.5, "`forgetting` = 1.5"),
                                 ("filter_time", 0.0, "`filter_time` = 0.0"),
                                 ("predictor", "rk3", "`predictor` = 'rk3'"),
                                 ("bound_low", 1.2, "`bound_low` = 1.2"),
                                 ("noise_dtheta", -1.0, "`noise_dtheta` = -1.0")]:
        with pytest.raises(ParameterError) as exc:
            AFDSMCConfig(**{field: value})
        assert needle in str(exc.value)
    with pytest.raises(ParameterError, match="unknown AFDSMC parameter"):
        make_controller(scenario_for("eq26", duration=0.01, params={"forget": 0.9}))


def test_frozen_at_rest():
    """Robot at rest (zero samples, zero reference motion at t = 0): the regressor carries no
    information, the estimate stays exactly nominal (no drift, no covariance wind-up); with
    the dead time identified, its statistics stay the prior and the dead time the guess."""
    sc = scenario_for("eq26", duration=0.01, params={"identify_delay": False})
    c = make_controller(sc)
    z = (0.0,) * 6
    for _ in range(300):
        c._identify((0.0,) * 4, (0.0,) * 4, (0.0, 0.0))
    assert c.estimate == NOMINAL.coeffs and np.array_equal(c._P, np.eye(5) * c.cfg.p0)
    c.step(0, 0.0, z, z)
    assert c.estimate == NOMINAL.coeffs
    c = make_controller(scenario_for("eq26", duration=0.01))
    for k in range(300):  # the law commands torques, the slave's sample stays at rest
        c.step(k, k * 1e-3, z, z)
    ident = c._dt_id
    assert c.estimate == NOMINAL.coeffs and ident.excited == 0
    assert np.array_equal(ident.R, np.eye(5) / c.cfg.p0) and c.delay_steps == 15
    assert np.flatnonzero(c.arrival_estimate).tolist() == [15]


def test_projection_keeps_the_model_physical():
    """Any RLS state maps to a model inside the box with beta^2 <= 3/4 J1 J2, so the inertia
    matrix is positive definite for every theta2 (det >= J1 J2 / 4 > 0)."""
    rng = np.random.default_rng(5)
    nom = np.asarray(NOMINAL.coeffs)
    for _ in range(500):
        p = _project(rng.uniform(-20, 40, 5), AFDSMC, nom) * nom
        assert np.all(p >= AFDSMC.bound_low * nom - 1e-15)
        assert np.all(p <= AFDSMC.bound_high * nom + 1e-15)
        assert p[2] ** 2 <= 0.75 * p[0] * p[1] * (1 + 1e-12)
        for th2 in np.linspace(-math.pi, math.pi, 9):
            M11, M12, M22 = mass_matrix(th2, tuple(p))
            assert M11 * M22 - M12 * M12 >= 0.25 * p[0] * p[1] * (1 - 1e-12)


def test_uses_its_own_commands_not_the_measured_effort():
    """A real controller knows its commands, not the torque at the joints: overwriting the
    effort fields of every slave sample with garbage changes nothing (identical outputs)."""
    sc = scenario_for("eq26", duration=0.5)
    ref = simulate(sc)
    outs = []
    for garble in (False, True):
        c = make_controller(sc)
        out = []
        for k, t in enumerate(ref.t):
            m = (*ref.master.theta[k], *ref.master.dtheta[k],
                 *(ref.master.tau_app[k - 1] if k else (0.0, 0.0)))
            s = (*ref.slave.theta[k], *ref.slave.dtheta[k],
                 *((123.0, -45.0) if garble else
                   (ref.slave.tau_app[k - 1] if k else (0.0, 0.0))))
            out.append(c.step(k, float(t), tuple(map(float, m)), tuple(map(float, s))))
        outs.append(np.asarray(out))
    assert np.array_equal(outs[0], outs[1])
    assert np.array_equal(outs[0], ref.slave.tau_cmd)  # and it is the controller of the run


def test_identifies_eq26_by_5_s():
    """Eq. 26 slave, noise-free, starting from the nominal model (6x heavier): every base
    parameter within 1e-5 of the true one at t = 5 s (measured 3.6e-7: the classified window
    fit is exact to the trapezoidal rule; the single dead time's RLS alone, ``arrival:
    fixed``, 0.50 %, asserted within 1 %)."""
    r = run_case({"case": "eq26", "duration": 5.0})
    assert r["param_error_5s"] <= 1e-5
    r = run_case({"case": "eq26", "duration": 5.0, "params": {"arrival": "fixed"}})
    assert 1e-3 < r["param_error_5s"] <= 0.01


def test_nominal_is_not_disturbed():
    """Nominal slave: the estimate stays at the (true) nominal values (measured 1.3e-7
    relative at 5 s) and link-2 RMSE [5, 10] s below the goal 1e-5 (measured 20 s: 5.8e-6)."""
    sc = scenario_for("nominal", duration=10.0)
    res = simulate(sc)
    i = list(res.diagnostic_labels).index("J1_hat")
    err = np.abs(res.diagnostics[5000, i:i + 5] / np.asarray(NOMINAL.coeffs) - 1).max()
    assert err <= 1e-4
    e2 = res.error[res.t >= 5.0, 1]
    assert math.sqrt(np.mean(e2**2)) <= 1e-5


@pytest.mark.slow
def test_eq26_rmse_meets_the_goal(eq26_runs):
    """Link-2 RMSE [5, 20] s on the Eq. 26 slave through 15 ms: required 1e-4, goal 3e-5,
    measured 9.47e-6 with the dead time and the applied commands identified (1.35e-5 with one
    dead time's RLS; fdsmc: 6.56e-3, 690x more)."""
    a, f = eq26_runs["afdsmc"], eq26_runs["fdsmc"]
    assert not a["diverged"] and a["rmse_link2"] <= 3e-5
    assert f["rmse_link2"] > 100 * a["rmse_link2"]


@pytest.mark.slow
def test_eq26_torque_total_variation_at_most_twice_fdsmc(eq26_runs):
    """Smoothness kept: TV of the applied torque <= 2x fdsmc's on the same case (measured
    4.0 vs 5.3 N*m/s)."""
    assert eq26_runs["afdsmc"]["tv_per_s"] <= 2.0 * eq26_runs["fdsmc"]["tv_per_s"]


@pytest.mark.slow
def test_nominal_20s_meets_the_goal():
    """Nominal slave, 20 s: required 2e-5, goal 1e-5; measured 5.8e-6."""
    r = run_case({"case": "nominal"})
    assert not r["diverged"] and r["rmse_link2"] <= 1e-5


@pytest.mark.slow
@pytest.mark.parametrize("assumed", [0.013, 0.017])
def test_wrong_assumed_dead_time(assumed):
    """Eq. 26 slave, the controller starting from a 13 or 17 ms guess (true 15), which it
    identifies: no divergence, link-2 RMSE <= 3e-5, the goal (measured 8.93e-6 and 1.04e-5;
    assuming the guess instead gave 4.3e-4 and 3.1e-4)."""
    r = run_case({"case": "eq26", "params": {"assumed_dead_time": assumed}})
    assert not r["diverged"] and r["rmse_link2"] <= 3e-5


@pytest.mark.slow
def test_measurement_noise():
    """Eq. 26 slave, sigma = 1e-5 rad on theta and 1e-3 rad/s on dtheta (seed 1): no
    divergence, link-2 RMSE <= 3e-4 (the goal; measured 2.0e-5)."""
    r = run_case({"case": "eq26", "params": {"noise_theta": 1e-5, "noise_dtheta": 1e-3,
                                             "noise_seed": 1}})
    assert not r["diverged"] and r["rmse_link2"] <= 3e-4
    assert r["param_error_5s"] <= 0.02


def test_box_draw_is_the_documented_one():
    """Draw 0 of the u = 0.6 box: l1, l2, m1, m2, D1, D2 scaled by 1 + 0.6 xi with xi the
    first six U[-1, 1] numbers of default_rng(0), in that order."""
    xi = np.random.default_rng(0).uniform(-1, 1, 6)
    p = box_draw(0)
    assert p.l1 == 0.25 * (1 + 0.6 * xi[0]) and p.D2 == 0.5 * (1 + 0.6 * xi[5])
    assert p.m2 == 1.0 * (1 + 0.6 * xi[3])


@pytest.fixture
def context(monkeypatch):
    """A private rclpy Context on a domain of this test (DDS on loopback)."""
    import rclpy
    from rclpy.context import Context

    dom = (int(os.environ.get("ROS_DOMAIN_ID", "20")) + 53 + next(_ids)) % 100 + 1
    monkeypatch.setenv("ROS_DOMAIN_ID", str(dom))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=dom)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.mark.graph
def test_graph_equals_reference_with_afdsmc(context, tmp_path):
    """The in-process node graph with afdsmc (and seeded measurement noise) against the
    reference simulation: the same floats in the same order, so equal bit for bit,
    diagnostics (pi^) included."""
    from ros_fdsmc.nodes.in_process import run_in_process
    from ros_fdsmc.sim import build_scenario

    f = tmp_path / "noise.yaml"
    f.write_text("controller:\n  ros__parameters:\n    noise_theta: 1.0e-5\n"
                 "    noise_dtheta: 1.0e-3\n    noise_seed: 3\n")
    params = {"scenario": "sync-uncertain", "duration": 0.4, "controller": "afdsmc",
              "param_files": [str(f)]}
    graph, nodes = run_in_process(params, context, timeout_s=60.0)
    ref = simulate(build_scenario("sync-uncertain", duration=0.4, param_files=[f],
                                  controller={"type": "afdsmc",
                                              "delay_placement": "through-relay"}))
    assert graph.diagnostic_labels == ref.diagnostic_labels
    assert np.array_equal(graph.diagnostics, ref.diagnostics)
    for robot in ("master", "slave"):
        for fld in ("theta", "dtheta", "tau_cmd", "tau_app"):
            assert np.array_equal(getattr(getattr(graph, robot), fld),
                                  getattr(getattr(ref, robot), fld))
    i = list(ref.diagnostic_labels).index("J1_hat")
    assert np.abs(ref.diagnostics[-1, i] - NOMINAL.J1) > 0.1  # it adapted: not vacuous
    assert all(sum(nd.rejected.values()) == 0 for nd in nodes.values())


@pytest.mark.slow
def test_worst_box_draw():
    """The worst of the 64 seeded u = 0.6 box draws (seed 29, found by
    analysis.adaptive.box_study: 95th percentile 4.7e-5, none diverged): not diverged and
    link-2 RMSE below the goal 1e-4 for the 95th percentile (measured 5.34e-5); the model
    within 1e-5 at 5 s (measured 8.4e-8). Seed 31, the worst with one dead time's RLS
    (9.33e-5), is now 6.0e-6."""
    r = run_case({"case": "nominal", "seed": 29})
    assert not r["diverged"] and r["rmse_link2"] <= 1e-4
    assert r["param_error_5s"] <= 1e-5
