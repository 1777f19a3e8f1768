"""The dead time identified with the model (control/dead_time_id.py, afdsmc's default).

References: the identifier's algebra against closed forms (a fixed dead time's torque weights
are the commands in flight; the simplex minimum of a diagonal form is ``w_i ~ 1 / q_i``), and
the closed loop against the slave's true dead time, which the controller is never told.
"""

import numpy as np
import pytest

from ros_fdsmc.analysis.adaptive import scenario_for
from ros_fdsmc.control.afdsmc import AFDSMCConfig
from ros_fdsmc.control.dead_time_id import DeadTimeIdentifier, _simplex_min, torque_weights
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim import build_scenario, simulate


def _slave_delay(scenario_path, seconds):
    f = scenario_path / "relay.yaml"
    f.write_text(f"relay_slave:\n  ros__parameters:\n    dead_time: {seconds!r}\n")
    return f


def test_fixed_dead_time_weights_are_the_commands_in_flight():
    """``w = e_d`` over ``d`` samples: row ``s`` picks ``u[k + s - d]`` = history slot
    ``d - s - 1`` (the fixed-delay predictor's flight, exactly); every row sums to 1."""
    for d in (1, 7, 15):
        w = np.zeros(21)
        w[d] = 1.0
        W = torque_weights(w, d)
        assert np.array_equal(W, np.eye(21)[d - 1::-1][:d])
    w = np.random.default_rng(0).dirichlet(np.ones(21))
    assert np.allclose(torque_weights(w, 12).sum(axis=1), 1.0, rtol=0, atol=1e-12)


def test_simplex_minimum_of_a_diagonal_form():
    """``min sum q_i w_i^2`` on the simplex: ``w_i = (1/q_i) / sum_j 1/q_j`` (Lagrange);
    to 1e-6 (the constraint is a weighted row of the NNLS, weight 1e3 of the form's scale)."""
    q = np.array([1.0, 2.0, 4.0, 8.0, 0.5])
    w = _simplex_min(np.diag(q))
    assert np.allclose(w, (1 / q) / np.sum(1 / q), rtol=0, atol=1e-6)


def test_statistics_identify_a_synthetic_delay():
    """Synthetic exact data ``F pi = Y e_7`` (random regressors, random smooth command bank):
    the fixed-arrival score picks 7 and the profiled parameters are pi to 1e-9 (the prior's
    weight 1/p0 = 1e-6 against the data's ~2e4 biases them by ~5e-11)."""
    rng = np.random.default_rng(1)
    ident = DeadTimeIdentifier(20, 15, 1e6, "fixed", 1)
    pi = np.array([0.4, 0.2, 0.3, 0.9, 1.1])
    for _ in range(200):
        F = rng.normal(size=(2, 5)) * 10
        Y = rng.normal(size=(2, 21))
        Y[:, 7] = F @ pi
        ident.update(F, Y, 1.0, 1e9)
    ident.rescore()
    assert np.flatnonzero(ident.w).tolist() == [7]
    assert np.allclose(ident.parameters(), pi, rtol=1e-9)


def test_bad_options_name_the_parameter():
    """One line naming the parameter and its value (errors.ParameterError)."""
    for field, value in (("arrival", "random"), ("delay_every", 0), ("delay_search", -0.01)):
        with pytest.raises(ParameterError, match=f"`{field}`"):
            AFDSMCConfig(**{field: value})


def test_true_dead_time_differs_from_the_start_guess(tmp_path):
    """Eq. 26 slave whose relay holds 19 ms, the controller starting from a 15 ms guess (it
    is never told the delay): the dead time it uses is 19 ms from t = 0.05 s on (measured: from
    35 ms; from 0.2 s on the classified fit's, every period classified to 19 ms), the estimate
    within 1e-5 by 3 s (measured 3.7e-7; 0.24 % with one dead time's RLS alone), and link-2
    error after 2.5 s below 1e-3 rad (measured 3.9e-4; the start from the 6x heavier nominal
    model leaves a transient of 0.13 rad at 1 s that decays)."""
    sc = scenario_for("eq26", duration=3.0)
    sc = build_scenario("sync-uncertain", duration=3.0,
                        param_files=[_slave_delay(tmp_path, 0.019), _ctrl(tmp_path)],
                        controller=sc.controller | {"params": {}})
    assert sc.slave.delay_steps == 19
    res = simulate(sc)
    lab = list(res.diagnostic_labels)
    L = res.diagnostics[:, lab.index("dead_time_hat")]
    assert L[0] == pytest.approx(0.015) and np.all(np.abs(L[res.t >= 0.05] - 0.019) < 1e-12)
    i = lab.index("J1_hat")
    true = np.asarray(sc.slave.params.coeffs)
    assert np.max(np.abs(res.diagnostics[-1, i:i + 5] / true - 1)) <= 1e-5
    assert np.abs(res.error[res.t >= 2.5, 1]).max() <= 1e-3


def _ctrl(tmp_path):
    f = tmp_path / "ctrl.yaml"
    f.write_text("controller:\n  ros__parameters:\n    assumed_dead_time: 0.015\n")
    return f
