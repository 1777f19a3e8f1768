"""The uncertain-delay models and the newest-arrival rule (docs/semantics.md)."""

import numpy as np
import pytest

from ros_fdsmc.core.delay import DelayLine
from ros_fdsmc.core.delay_model import (
    ArrivalLine,
    DelayModel,
    NewestArrival,
    applied_indices,
    read_trace,
    write_trace,
)
from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.sim.controllers import controller_config


def _run(delays, lost, d_min):
    """Applied command index per sample, by pushing every command (and by the vector form)."""
    n = len(delays) - 1
    rule = NewestArrival(delays, lost, d_min, n)
    out = rule.initial()
    for j in range(n + 1):
        out += rule.push(j, (float(j), -float(j)))
    assert [k for k, _, _ in out] == list(range(n + 1))  # one sample per command, in order
    idx = [j for _, _, j in out]
    assert [tau for _, tau, _ in out] == [(0.0, 0.0) if j < 0 else (float(j), -float(j))
                                         for j in idx]
    assert idx == applied_indices(delays, lost, n).tolist()
    return idx


def test_reordering_discards_the_stale_command():
    """Command 0 takes 3 periods, command 1 only 1: 1 is applied at 2; 0 arriving at 3 is
    older than what is applied, so it is discarded."""
    assert _run([3, 1, 2, 2, 2, 2], [False] * 6, 1) == [-1, -1, 1, 1, 2, 3]


def test_burst_of_losses_holds_the_last_torque():
    """Commands 2, 3, 4 lost (d = 1): the torque of command 1 is held until 5 arrives."""
    lost = [False, False, True, True, True, False, False]
    assert _run([1] * 7, lost, 1) == [-1, 0, 1, 1, 1, 1, 5]


def test_loss_of_the_first_command_keeps_zero():
    """Command 0 lost: tau = 0 (index -1) until command 1 arrives at 1 + 2."""
    assert _run([2, 2, 2, 2, 2], [True, False, False, False, False], 2) == [-1, -1, -1, 1, 2]


def test_overtaking_by_several():
    """d = 4, 1, 1: command 2 arrives at 3, command 1 at 2, command 0 (at 4) is stale."""
    assert _run([4, 1, 1, 3, 3, 3, 3], [False] * 7, 1) == [-1, -1, 1, 2, 2, 2, 3]


def test_d_min_zero_decides_at_once():
    """d_min = 0: each push decides its own sample (the look-ahead is zero)."""
    assert _run([0, 1, 0, 0], [False] * 4, 0) == [0, 0, 2, 3]


def test_push_out_of_order_is_refused():
    rule = NewestArrival([1, 1], [False, False], 1, 1)
    with pytest.raises(ValueError, match="expected 0"):
        rule.push(1, (0.0, 0.0))


def test_fixed_rule_is_the_delay_line():
    """Constant delay, no loss: the rule releases exactly the delay line's u[k - d]."""
    rng = np.random.default_rng(0)
    u = [tuple(v) for v in rng.normal(size=(50, 2))]
    line = DelayLine(7)
    arr = ArrivalLine(NewestArrival([7] * 50, [False] * 50, 7, 49))
    assert [arr.push(x) for x in u] == [line.push(x) for x in u]


def test_randomness_convention():
    """realize() is the documented draw: integers first (all n + 1), then random() < loss."""
    m = DelayModel("uniform", 10, 20, 0.05, seed=7)
    d, lost = m.realize(99)
    rng = np.random.default_rng(7)
    np.testing.assert_array_equal(d, rng.integers(10, 20, endpoint=True, size=100))
    np.testing.assert_array_equal(lost, rng.random(100) < 0.05)
    assert d.min() >= 10 and d.max() <= 20


def test_trace_round_trip(tmp_path):
    """write_trace -> read_trace returns the periods (lost = -1) exactly."""
    d = np.array([12, 15, 10, 20, 11]) * 1e-3
    lost = [False, True, False, False, True]
    p = write_trace(tmp_path / "t.csv", d, lost)
    assert read_trace(p, 1e-3) == [12, -1, 10, 20, -1]


@pytest.mark.slow
def test_trace_replays_a_uniform_run_bit_for_bit(tmp_path):
    """The realised delays and losses of a uniform run, written as a trace and replayed, give
    the same run bit for bit (FDSMC, 2 s)."""
    h, n = 1e-3, 2000
    jit = {"delay_model": "uniform", "delay_min": 0.010, "delay_max": 0.020,
           "delay_loss": 0.05, "delay_seed": 5}
    sc = build_scenario("sync-nominal", duration=2.0, controller=controller_config("fdsmc"),
                        delay=jit)
    d, lost = sc.slave_delay.realize(n)
    path = write_trace(tmp_path / "t.csv", d * h, lost)
    sc2 = build_scenario("sync-nominal", duration=2.0, controller=controller_config("fdsmc"),
                         delay={"delay_model": "trace", "delay_trace": str(path)})
    a, b = simulate(sc), simulate(sc2)
    np.testing.assert_array_equal(a.slave.theta, b.slave.theta)
    np.testing.assert_array_equal(a.slave.tau_app, b.slave.tau_app)
    assert not np.array_equal(a.slave.tau_app, simulate(build_scenario(
        "sync-nominal", duration=2.0, controller=controller_config("fdsmc"))).slave.tau_app)


@pytest.mark.slow
def test_fixed_model_equals_today_bit_for_bit(tmp_path):
    """A constant 15 ms trace goes through the newest-arrival path; it equals the default
    fixed run (the DelayLine path) bit for bit, nominal and uncertain, fdsmc, 2 s."""
    path = write_trace(tmp_path / "c.csv", [0.015] * 2001, [False] * 2001)
    for scen in ("sync-nominal", "sync-uncertain"):
        ctrl = controller_config("fdsmc")
        ref = simulate(build_scenario(scen, duration=2.0, controller=ctrl))
        explicit = simulate(build_scenario(scen, duration=2.0, controller=ctrl,
                                           delay={"delay_model": "fixed", "delay_min": 0.015}))
        tr = simulate(build_scenario(scen, duration=2.0, controller=ctrl,
                                     delay={"delay_model": "trace", "delay_trace": str(path)}))
        for r in (explicit, tr):
            np.testing.assert_array_equal(r.slave.theta, ref.slave.theta)
            np.testing.assert_array_equal(r.slave.tau_app, ref.slave.tau_app)
