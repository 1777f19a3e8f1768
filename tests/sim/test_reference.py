"""The reference simulation: the paper's chaos, the batch path, the output files."""

import csv
import math

import numpy as np
import pytest

from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.sim.batch import simulate_pd_batch


@pytest.fixture(scope="module")
def chaos_runs():
    """60 s of one robot under delayed PD at L = 5 ms and 15 ms (batch of two)."""
    return simulate_pd_batch([0.005, 0.015], 60.0, record_every=1)


def _strobe(res, b):
    step = 4000  # the reference period of 4 s at h = 1 ms
    return res.theta[20000::step, b]  # after a 20 s transient


def test_L5_is_period_one(chaos_runs):
    """Paper Sec. 4 / our prototype: at L = 5 ms the arm locks to the 4 s reference (period 1):
    stroboscopic samples at 4 s coincide to < 1e-9 rad."""
    assert np.ptp(_strobe(chaos_runs, 0), axis=0).max() < 1e-9


def test_L15_is_not_periodic(chaos_runs):
    """At L = 15 ms the motion is irregular (Figs. 2-4): the stroboscopic samples spread over
    > 0.1 rad and link 2 bursts past 100 rad/s (prototype: ~210 rad/s)."""
    assert np.ptp(_strobe(chaos_runs, 1), axis=0).max() > 0.1
    assert np.abs(chaos_runs.dtheta[:, 1, 1]).max() > 100.0


def test_first_torque_reaches_joints_at_L():
    """History tau = 0 before t = 0: the applied torque is 0 on [0, L) and jumps to
    tau(0) = K_d dtheta_d(0) = 4 (pi/4)(pi/2) = pi^2/2 at t = L."""
    res = simulate(build_scenario("chaos", duration=0.05, L=0.015))
    assert np.all(res.master.tau_app[:15] == 0.0)
    assert res.master.tau_app[15] == pytest.approx([math.pi**2 / 2] * 2, rel=1e-15)
    assert np.all(res.master.theta[:16] == 0.0)


def test_batch_equals_single_runs():
    """The batched path is the scalar path's arithmetic on arrays, element for element in the
    same order: bit-identical (was atol 1e-12, measured 0.0)."""
    L = [0.0, 0.004, 0.015]
    b = simulate_pd_batch(L, 3.0)
    for i, Li in enumerate(L):
        s = simulate(build_scenario("chaos", duration=3.0, L=Li))
        np.testing.assert_array_equal(b.theta[:, i], s.master.theta)


def test_master_slave_with_pd_slave_is_two_independent_robots():
    """With the PD slave the slave is a chaos robot with L = 15 ms and the master one with 5 ms,
    bit for bit (was atol 1e-12, measured 0.0)."""
    r = simulate(build_scenario("sync-nominal", duration=2.0, controller={"type": "pd"}))
    b = simulate_pd_batch([0.005, 0.015], 2.0)
    np.testing.assert_array_equal(r.master.theta, b.theta[:, 0])
    np.testing.assert_array_equal(r.slave.theta, b.theta[:, 1])


def test_csv_reads_back_bit_for_bit(tmp_path):
    """CSV values are repr()-formatted doubles: float() recovers every bit."""
    r = simulate(build_scenario("sync-uncertain", duration=0.3, controller={"type": "pd"}))
    path = r.save(tmp_path / "run.csv")
    with path.open() as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    for name in ("t", "master_theta1", "master_theta2", "master_dtheta1", "master_dtheta2",
                 "slave_theta1", "slave_theta2", "slave_dtheta1", "slave_dtheta2",
                 "slave_tau1", "slave_tau2"):
        assert name in header
    data = np.array([[float(v) for v in row] for row in rows[1:]])
    np.testing.assert_array_equal(data[:, header.index("slave_theta2")], r.slave.theta[:, 1])
    np.testing.assert_array_equal(data[:, header.index("slave_tau1")], r.slave.tau_app[:, 0])


def test_replaced_dead_time_is_the_delay_applied():
    """A scenario whose slave dead time is replaced (as the atlas does with
    ``dataclasses.replace``) applies that delay: the applied torque is the command of
    ``d = 10`` samples earlier (zero before), not the files' 15 ms."""
    from dataclasses import replace

    from ros_fdsmc.sim import build_scenario, simulate
    from ros_fdsmc.sim.controllers import controller_config

    base = build_scenario("sync-nominal", duration=0.1, controller=controller_config("pd"))
    sc = replace(base, slave=replace(base.slave, dead_time=0.010, delay_steps=10))
    assert sc.slave_delay.d_min == sc.slave_delay.d_max == 10
    s = simulate(sc).slave
    assert np.array_equal(s.tau_app[10:], s.tau_cmd[:-10])
    assert not s.tau_app[:10].any()
