"""The FDSMC and its baselines in the reference simulation, against the paper's numbers."""

import math

import numpy as np
import pytest

from ros_fdsmc.analysis.sync_metrics import sync_metrics
from ros_fdsmc.control.fdsmc import PAPER, PROJECT, FDSMCConfig
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.sim.controllers import controller_config, make_controller

#: The paper's link-2 RMSEs (Sec. 5): nominal 7.089e-5 rad, 60 % uncertain 1.675e-2 rad.
PAPER_RMSE_NOMINAL = 7.089e-5
PAPER_RMSE_UNCERTAIN = 1.675e-2


def run(scenario, controller, placement="through-relay", duration=20.0):
    sc = build_scenario(scenario, duration=duration,
                        controller=controller_config(controller, placement))
    return sc, simulate(sc)


@pytest.fixture(scope="module")
def nominal_fdsmc():
    return run("sync-nominal", "fdsmc")[1]


@pytest.mark.slow
def test_nominal_through_relay_meets_paper(nominal_fdsmc):
    """Steady-state link-2 RMSE over [5, 20] s at or below the paper's 7.089e-5 rad, with the
    control torque passing the slave's 15 ms dead time."""
    m = sync_metrics(nominal_fdsmc)
    assert m["rmse"]["5-20"]["link2"] <= PAPER_RMSE_NOMINAL
    assert not m["diverged"]


@pytest.mark.slow
def test_uncertain_through_relay_meets_paper():
    """60 % uncertain slave (Eq. 26), nominal model in the controller: link-2 RMSE [5, 20] s at
    or below the paper's 1.675e-2 rad."""
    m = sync_metrics(run("sync-uncertain", "fdsmc")[1])
    assert m["rmse"]["5-20"]["link2"] <= PAPER_RMSE_UNCERTAIN
    assert not m["diverged"]


@pytest.mark.slow
def test_chattering_100x_below_classic_smc_at_actuator():
    """At the actuator (the paper's setting) the classic sgn-SMC chatters at the control rate;
    the integrated FDSMC torque is continuous: total variation per second >= 100x lower and
    its energy above 50 Hz a vanishing fraction (measured: ~1800x, 1e-12 vs 0.8)."""
    f = sync_metrics(run("sync-nominal", "fdsmc", "at-actuator", duration=10.0)[1])["chattering"]
    s = sync_metrics(run("sync-nominal", "smc", "at-actuator", duration=10.0)[1])["chattering"]
    assert f["tv_per_s"] * 100 <= s["tv_per_s"]
    assert f["hf_fraction"] < 1e-6 and s["hf_fraction"] > 0.5


@pytest.mark.slow
def test_chattering_through_relay(nominal_fdsmc):
    """Through the 15 ms dead time the sgn-SMC's switching turns into a delay limit cycle
    (measured TV ~320 N*m/s at K = 2, 17 % of its energy above 50 Hz); the FDSMC stays smooth
    (TV ~5 N*m/s): >= 50x lower TV, and a high-frequency fraction 1e6x lower."""
    f = sync_metrics(nominal_fdsmc)["chattering"]
    s = sync_metrics(run("sync-nominal", "smc", duration=10.0)[1])["chattering"]
    assert f["tv_per_s"] * 50 <= s["tv_per_s"]
    assert f["hf_fraction"] * 1e6 < s["hf_fraction"]


def test_paper_literal_reading_fails_through_relay():
    """paper-reading.md: read literally (K_p = 2, K_s = 1, surface without an e term) the law
    does not synchronise through the 15 ms dead time: the error leaves any useful bound."""
    m = sync_metrics(run("sync-nominal", "paper", duration=3.0)[1])
    assert m["diverged"] or m["max_abs_error"]["link2"] > 0.1


def test_torque_is_continuous_at_activation():
    """Activation at t_a = 0.1 s starts the integral from the torque commanded there: the
    command's jump at t_a is one Euler increment h*dT/dt, not a switch.

    Derived bound (the underived ``jump < 5 * pd_steps + 1e-3`` stays as a coarse check): the
    integral form is
    ``T_k = T_(k-1) + h dT_k`` with ``T_(k-1)`` the PD command of the last inactive sample and
    ``dT_k`` the controller's own diagnostic (``dT1``, ``dT2``). So ``T_k - T_(k-1) - h dT_k`` is
    the rounding of one addition and one subtraction, at most ``eps |T|`` each: 2 eps max|T|
    (measured: 1e-16 to 2.2e-16 against a bound of 1.6e-15; the jump itself at most 0.037 N m
    against a torque of 3.7 N m). A switch to
    an independently computed torque would miss this by the size of the torque."""
    sc, r = run("sync-nominal", "paper", "at-actuator", duration=0.2)
    h = sc.control_period
    k = int(round(PAPER.activation_time / sc.control_period))
    dT = r.diagnostics[:, [r.diagnostic_labels.index("dT1"), r.diagnostic_labels.index("dT2")]]
    tau = r.slave.tau_cmd
    assert np.all(dT[:k] == 0.0) and np.all(dT[k] != 0.0)  # inactive before t_a, active at it
    eps = np.finfo(float).eps
    for j in (k, k + 1, k + 2):
        bound = 2 * eps * np.abs(tau[j - 1:j + 1]).max()
        assert np.abs(tau[j] - tau[j - 1] - h * dT[j]).max() <= bound, j
    jump = np.abs(np.diff(r.slave.tau_cmd[k - 1:k + 2], axis=0)).max()
    pd_steps = np.abs(np.diff(r.slave.tau_cmd[k - 20:k], axis=0)).max()
    assert jump < 5 * pd_steps + 1e-3


def test_non_finite_measurement_holds_last_output():
    """A NaN reaching the controller: it holds its last valid output, counts it, never NaN."""
    sc = build_scenario("sync-nominal", duration=1.0, controller=controller_config("fdsmc"))
    c = make_controller(sc)
    good = (0.01, 0.02, 0.1, 0.2, 0.5, 0.5)
    out1 = c.step(0, 0.0, good, good)
    for bad in (float("nan"), float("inf")):
        out2 = c.step(1, 0.001, good, (bad, *good[1:]))
        assert out2 == out1 and all(math.isfinite(v) for v in out2)
    assert c.events["rejected_samples"] == 2


@pytest.mark.parametrize("field,value,needle", [
    ("lam", 1.0, "`lam` = 1.0 must lie in the open interval (0.0, 1.0)"),
    ("lam", 0.0, "`lam` = 0.0 must lie in the open interval"),
    ("K_s", 0.0, "`K_s` = 0.0 must be a finite number > 0"),
    ("K_f", -1.0, "`K_f` = -1.0 must be"),
    ("surface", "x", "`surface` = 'x' must be one of paper, position"),
])
def test_invalid_gains_name_the_parameter(field, value, needle):
    """Bad input: lambda outside (0, 1), non-positive gains: ParameterError naming it."""
    with pytest.raises(ParameterError) as exc:
        FDSMCConfig(**{**PROJECT.as_dict(), field: value})
    assert needle in str(exc.value)


def test_gains_from_parameter_file(tmp_path):
    """The `controller` block of a parameter file overrides the preset; unknown names fail."""
    f = tmp_path / "c.yaml"
    f.write_text("controller:\n  ros__parameters:\n    lam: 0.3\n    K_s: 5.0\n")
    sc = build_scenario("sync-nominal", duration=0.01, param_files=[f],
                        controller=controller_config("fdsmc"))
    c = make_controller(sc)
    assert (c.cfg.lam, c.cfg.K_s, c.cfg.K_p) == (0.3, 5.0, PROJECT.K_p)
    f.write_text("controller:\n  ros__parameters:\n    lamda: 0.3\n")
    sc = build_scenario("sync-nominal", duration=0.01, param_files=[f],
                        controller=controller_config("fdsmc"))
    with pytest.raises(ParameterError, match="unknown FDSMC parameter"):
        make_controller(sc)


@pytest.mark.slow
@pytest.mark.parametrize("true_ms", [14, 16])
def test_predictor_tolerates_a_wrong_dead_time(tmp_path, true_ms):
    """The predictor assumes 15 ms while the true slave delay is 14 or 16 ms (uncertain slave):
    still synchronised, link-2 RMSE [5, 20] s below the paper's 1.675e-2 (measured 6.5e-3)."""
    f = tmp_path / "d.yaml"
    f.write_text(f"relay_slave:\n  ros__parameters:\n    dead_time: {true_ms / 1000}\n"
                 "controller:\n  ros__parameters:\n    assumed_dead_time: 0.015\n")
    sc = build_scenario("sync-uncertain", duration=20.0, param_files=[f],
                        controller=controller_config("fdsmc"))
    assert make_controller(sc).delay_steps == 15 and sc.slave.delay_steps == true_ms
    m = sync_metrics(simulate(sc))
    assert not m["diverged"] and m["rmse"]["5-20"]["link2"] <= PAPER_RMSE_UNCERTAIN
