"""The wall-clock replay engine (no ROS) against the reference simulation and its own rules.

Reference: a lockstep run is one particular schedule — the controllers step on samples
``(i, i)``, a simulator applies at sample ``k`` the command ``k - d`` (none, ``-1``, for
``k < d``). :func:`~ros_fdsmc.sim.wall_replay.replay` fed that schedule must therefore give
``simulate``'s trajectories bit for bit: the same cores in a different driver.
"""

from __future__ import annotations

import numpy as np
import pytest

from ros_fdsmc.core.wall_clock import Newest, TickClock
from ros_fdsmc.errors import DataError
from ros_fdsmc.sim.controllers import controller_config
from ros_fdsmc.sim.oracle import simulate
from ros_fdsmc.sim.scenario import build_scenario, slave_delay_steps
from ros_fdsmc.sim.schedule import Change, Schedule
from ros_fdsmc.sim.wall_replay import replay


def _lockstep_schedule(sc) -> dict[str, np.ndarray]:
    n = sc.n_steps
    k = np.arange(n + 1, dtype=float)
    zero, none = np.zeros(n + 1), -np.ones(n + 1)

    def robot(d: int) -> np.ndarray:
        return np.column_stack([k, zero, np.where(k >= d, k - d, -1), none])

    return {"master": robot(sc.master.delay_steps), "slave": robot(slave_delay_steps(sc)),
            "master_pd": np.column_stack([k, zero, k, none]),
            "controller": np.column_stack([k, zero, k, none, k, none])}


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.int64)


@pytest.mark.parametrize("controller", ["fdsmc", "pd", "afdsmc"])
def test_lockstep_schedule_replays_simulate_bit_for_bit(controller):
    """The lockstep schedule through the replay engine == ``simulate`` (theta, dtheta, the
    commands and the held torques), bit for bit, for 2 s of three controllers."""
    sc = build_scenario("sync-nominal", duration=2.0,
                        controller=controller_config(controller, "through-relay", ""))
    ref = simulate(sc)
    rep = replay(sc, _lockstep_schedule(sc))
    for robot in ("master", "slave"):
        a, b = getattr(ref, robot), getattr(rep, robot)
        for field in ("theta", "dtheta", "tau_cmd"):
            assert np.array_equal(_bits(getattr(a, field)), _bits(getattr(b, field))), \
                (robot, field)
        # held torque over [k, k+1): the reference's applied torque of samples 0 .. n - 1
        assert np.array_equal(_bits(a.tau_app[:-1]), _bits(b.tau_app[:-1])), robot
    assert np.array_equal(ref.diagnostics, rep.diagnostics)


def test_gain_changes_replay_like_simulate():
    """A live gain change at sample 500 replays as ``simulate --schedule`` applies it."""
    sc = build_scenario("sync-nominal", duration=1.0,
                        controller=controller_config("fdsmc", "through-relay", ""))
    changes = Schedule((Change(500, "lam", 0.3),))
    ref = simulate(sc, schedule=changes)
    rep = replay(sc, _lockstep_schedule(sc), changes)
    assert np.array_equal(_bits(ref.slave.theta), _bits(rep.slave.theta))
    assert not np.array_equal(ref.slave.theta, simulate(sc).slave.theta)  # the change acts


def test_a_schedule_that_is_not_causal_is_refused():
    """A simulator step that applies a command its controller computes only from a later
    sample of that simulator (a cycle) cannot be ordered: DataError naming the stream."""
    sc = build_scenario("sync-nominal", duration=0.1,
                        controller=controller_config("pd", "through-relay", ""))
    s = _lockstep_schedule(sc)
    s["slave"][10, 2] = 10  # sample 11 from command 10 ...
    s["controller"][10, 4] = 11  # ... which uses slave sample 11
    with pytest.raises(DataError, match="not causal"):
        replay(sc, s)


def test_an_incomplete_schedule_is_refused():
    """A missing tick (a lost chunk) is refused, not replayed approximately."""
    sc = build_scenario("sync-nominal", duration=0.1,
                        controller=controller_config("pd", "through-relay", ""))
    s = _lockstep_schedule(sc)
    s["controller"] = s["controller"][:-1]
    with pytest.raises(DataError, match="controller"):
        replay(sc, s)


def test_tick_clock_counts_a_late_tick_as_a_miss():
    """Ticks fall due at epoch + (k + phase) h, one at a time; a tick started at or after the
    next one's due time is a miss; the ticks a stall skipped are all due at once."""
    c = TickClock(epoch_ns=1_000, h_ns=100, phase=0.5, n=10)
    assert c.take_one(1_049) is None
    assert c.take_one(1_050) == 0 and c.take_one(1_050) is None
    assert c.start(0, 1_060) == 10 and c.misses == 0
    assert [c.take_one(1_390) for _ in range(4)] == [1, 2, 3, None]  # due 1150, 1250, 1350
    assert c.start(1, 1_390) == 240 and c.misses == 1
    assert [c.take_one(10**6) for _ in range(8)] == [*range(4, 11), None] and c.finished


def test_newest_keeps_the_largest_index():
    """Reordered arrivals: an older index never replaces a newer one."""
    nw = Newest()
    assert nw.cur == (-1, None, -1)
    assert nw.offer(3, "a", 10) and not nw.offer(2, "b", 11) and not nw.offer(3, "c", 12)
    assert nw.cur == (3, "a", 10) and nw.superseded == 2
