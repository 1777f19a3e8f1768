"""Live tuning of the FDSMC family (control/tuning.py, fractional/variable_order.py): exactness of a
change at a sample boundary, refusals that change nothing."""

from dataclasses import replace

import numpy as np
import pytest

from ros_fdsmc.control.tuning import PARAMETER_IDS, Tuner, parameter_id, parameter_name, tunable
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.fractional import StreamingDifferintegral
from ros_fdsmc.fractional.variable_order import HistoryOperator
from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.sim.controllers import make_controller
from ros_fdsmc.sim.schedule import Change, Schedule

FIELDS = ("theta", "dtheta", "tau_cmd", "tau_app")


def _sc(kind="fdsmc", duration=1.0, params=None):
    sc = build_scenario("sync-nominal", duration=duration,
                        controller={"type": kind, "delay_placement": "through-relay"})
    if params:  # as a parameter file's controller block would give them
        sc = replace(sc, controller={**sc.controller, "params": params})
    return sc


def _diff(a, b):
    return max(float(np.abs(getattr(a.slave, f) - getattr(b.slave, f)).max()) for f in FIELDS)


@pytest.mark.parametrize("method", ["fast", "direct"])
def test_history_operator_changes_order_over_the_same_memory(method):
    """HistoryOperator = StreamingDifferintegral sample for sample; ``with_order(q2)`` after
    300 samples continues exactly as an operator of order q2 fed all samples from the start
    (same floats through the same arithmetic: == 0.0)."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal((600, 3))
    a = HistoryOperator(0.3, 1e-3, channels=3, method=method)
    ref = StreamingDifferintegral(0.3, 1e-3, channels=3, method=method)
    assert all(np.array_equal(a.update(r), ref.update(r)) for r in x[:300])
    b = a.with_order(-0.55)
    fresh = StreamingDifferintegral(-0.55, 1e-3, channels=3, method=method)
    fresh.update_block(x[:300])
    assert all(np.array_equal(b.update(r), fresh.update(r)) for r in x[300:])
    assert b.n_samples == 600 and np.array_equal(b.history(), x)


def test_keeping_the_history_changes_nothing():
    """keep_history only stores inputs: the run is identical, == 0.0 (reference: simulate)."""
    sc = _sc()
    assert _diff(simulate(sc, controller=make_controller(sc, keep_history=True)),
                 simulate(sc)) == 0.0


@pytest.mark.parametrize("kind", ["fdsmc", "paper", "afdsmc"])
def test_change_at_sample_zero_equals_the_configured_gains(kind):
    """Reference: the same gains given in the scenario's parameter block from the start. A
    schedule applying them before sample 0 (empty operator memory) must give the same run
    bit for bit (== 0.0): the retune rebuilds exactly what construction builds."""
    gains = {"lam": 0.3, "K_p": 40.0, "K_s": 5.0}
    if kind == "afdsmc":
        gains["filter_time"] = 0.03
    sched = Schedule(tuple(Change(0, n, v) for n, v in gains.items()))
    tuned = simulate(_sc(kind, 0.8), schedule=sched)
    direct = simulate(_sc(kind, 0.8, params=gains))
    assert _diff(tuned, direct) == 0.0
    assert _diff(direct, simulate(_sc(kind, 0.8))) > 1e-6  # the gains matter
    assert tuned.param_changes == sched.rows()


def test_mid_run_change_acts_from_its_sample():
    """A change at k = 400 leaves samples 0..400 of the tracking untouched (the command of
    sample 400 is the first computed with it, its effect reaches the joints 15 ms later) and
    changes the run after (|difference| > 1e-6 rad: the test can fail)."""
    sc = _sc(duration=1.0)
    plain = simulate(sc)
    tuned = simulate(sc, schedule=Schedule((Change(400, "lam", 0.5),)))
    assert np.array_equal(plain.slave.tau_cmd[:400], tuned.slave.tau_cmd[:400])
    assert not np.array_equal(plain.slave.tau_cmd[400], tuned.slave.tau_cmd[400])
    assert np.abs(plain.slave.theta - tuned.slave.theta).max() > 1e-6


def test_refused_changes_leave_everything_as_it_was():
    """Out of range, unknown, non-numeric, lam of the integer law, lam without history, and
    anything for the PD: each refused with the parameter named; pending stays empty."""
    ctrl = make_controller(_sc(), keep_history=True)
    t = Tuner(ctrl)
    for bad, word in [({"lam": 1.0}, "`lam`"), ({"K_p": -1.0}, "`K_p`"),
                      ({"zeta": 1.0}, "`zeta`"), ({"phi": float("nan")}, "`phi`"),
                      ({"K_d": True}, "`K_d`"), ({"K_s": 2.0, "lam": 2.0}, "`lam`")]:
        with pytest.raises(ParameterError, match=word):
            t.accept(bad)
        assert t.pending == {}
    assert t.apply(5) == [] and ctrl.cfg.lam == 0.1
    assert "lam" not in tunable(make_controller(_sc()))  # no history: lam fixed
    assert "lam" not in tunable(make_controller(_sc("dsmc"), keep_history=True))
    assert tunable(make_controller(_sc("pd"))) == {}
    with pytest.raises(ParameterError, match="tunable: none"):
        Tuner(make_controller(_sc("pd"))).accept({"K_p": 1.0})


def test_accepted_changes_merge_until_the_next_sample():
    """Two accepts before one step apply together; rows in id order; ids round-trip."""
    ctrl = make_controller(_sc(), keep_history=True)
    t = Tuner(ctrl)
    t.accept({"K_p": 35.0})
    t.accept({"lam": 0.2, "K_p": 36.0})
    assert t.apply(7) == [(7, "lam", 0.2), (7, "K_p", 36.0)]
    assert (ctrl.cfg.lam, ctrl.cfg.K_p, ctrl._kp) == (0.2, 36.0, 36.0 / ctrl.cfg.K_f)
    assert [parameter_name(float(parameter_id(n))) for n in PARAMETER_IDS] == list(
        PARAMETER_IDS)
