"""The batched closed loop equals the loop reference, member by member.

Tolerances: the batched path computes the same expressions as the loop with numpy instead of
``math`` transcendental functions and with a blocked (but algebraically identical) far field of
the fractional operators; both differ from exact arithmetic by ~1e-16 relative per step. The
required bound, 1e-9 relative on every RMSE and 1e-9 rad on the trajectory, leaves room for
the amplification of those roundings in the closed loop (measured: <= 1e-12 relative on
tracking runs, ~6e-10 rad on a member just before it diverges).
"""

from __future__ import annotations

import numpy as np
import pytest

from ros_fdsmc.analysis.sync_metrics import sync_metrics
from ros_fdsmc.atlas.spec import AtlasSpec, row_member, row_scenario
from ros_fdsmc.sim.batch_loop import simulate_batch
from ros_fdsmc.sim.controllers import make_controller
from ros_fdsmc.sim.noise import NoisyController
from ros_fdsmc.sim.oracle import simulate

CASES = {
    "fdsmc": {"uncertainty": (0.0, 0.6, 0.95), "dead_time": (0.01, 0.015, 0.03),
              "assumed_dead_time": (0.012, 0.015), "lam": (0.1, 0.4),
              "noise_dtheta": (0.0, 1e-3)},
    "dsmc": {"uncertainty": (0.3, 0.9), "dead_time": (0.0, 0.015, 0.025), "K_p": (20.0, 30.0)},
    "smc-bl": {"uncertainty": (0.0, 0.6), "dead_time": (0.005, 0.015, 0.04), "phi": (0.2, 0.5),
               "noise_theta": (0.0, 1e-4)},
    "pd": {"uncertainty": (0.0, 0.9), "dead_time": (0.015, 0.03)},
}


def _loop(spec, row):
    sc, noise = row_scenario(spec, row)
    ctrl = make_controller(sc)
    res = simulate(sc, controller=NoisyController(ctrl, noise) if noise.active else ctrl)
    return res, sync_metrics(res)


@pytest.mark.parametrize("kind", list(CASES))
def test_batched_members_equal_loop_runs(kind, member_equals_loop):
    """A random sample of grid points (divergent members included, when the sample holds
    any) run as one batch equals each point's loop run: RMSEs, total variation, divergence
    flag and time, trajectory up to the divergence."""
    spec = AtlasSpec(axes=CASES[kind], samples=2, controllers=(kind,), duration=6.0, seed=3)
    pick = np.random.default_rng(13).choice(spec.n_rows, size=5, replace=False)
    rows = [spec.row(int(r)) for r in sorted(pick)]
    if kind == "fdsmc":  # make sure a divergent member is in the batch
        rows.append(spec.row(next(r for r in range(spec.n_rows)
                                  if spec.row(r)["dead_time"] == 0.03
                                  and spec.row(r)["uncertainty"] == 0.95)))
    out = simulate_batch(spec.base, [row_member(spec, r) for r in rows], record=True)
    for b, row in enumerate(rows):
        res, m = _loop(spec, row)
        k = member_equals_loop(out, b, res, m, row, spec.base.control_period)
        if m["diverged"]:
            assert np.all(np.isnan(out.rmse[b])) and k < len(res.t)
        assert np.array_equal(out.master_theta, res.master.theta)


def test_divergent_member_does_not_poison_the_batch():
    """A member that blows up is frozen: the others' results are bit-identical to a batch
    without it, and nothing in the outcome is non-finite except its own metrics."""
    spec = AtlasSpec(axes={"uncertainty": (0.0, 0.95), "dead_time": (0.015, 0.03)},
                     samples=1, duration=3.0)
    rows = [spec.row(r) for r in range(spec.n_rows)]
    all_ = simulate_batch(spec.base, [row_member(spec, r) for r in rows])
    assert all_.diverged.tolist() == [False, False, False, True]
    sane = simulate_batch(spec.base, [row_member(spec, r) for r in rows[:3]])
    assert np.array_equal(all_.rmse[:3], sane.rmse, equal_nan=True)
    assert np.array_equal(all_.tv_per_s[:3], sane.tv_per_s)
    assert np.isfinite(all_.tv_per_s[:3]).all() and np.isnan(all_.tv_per_s[3])


def test_member_result_does_not_depend_on_its_batch():
    """The same member gives bit-identical metrics alone, in a batch of 7, at another
    position: results do not depend on the chunking."""
    spec = AtlasSpec(axes={"uncertainty": (0.0, 0.3, 0.6, 0.9), "lam": (0.1, 0.3)},
                     samples=1, duration=1.0)
    members = [row_member(spec, spec.row(r)) for r in range(7)]
    big = simulate_batch(spec.base, members)
    alone = simulate_batch(spec.base, [members[5]])
    pair = simulate_batch(spec.base, [members[2], members[5]])
    assert np.array_equal(big.rmse[5], alone.rmse[0], equal_nan=True)
    assert np.array_equal(big.rmse[5], pair.rmse[1], equal_nan=True)
    assert np.array_equal(big.rmse[2], pair.rmse[0], equal_nan=True)
