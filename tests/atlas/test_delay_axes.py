"""Uncertain-delay axes: batched members with jitter and loss equal the loop reference.

The reference is the loop ``simulate`` of each row's scenario (its relay's
:class:`~ros_fdsmc.core.delay_model.DelayModel` realised by ``make_line``: the
:class:`~ros_fdsmc.core.delay_model.NewestArrival` rule over ``DelayModel.realize``; the
FDSMC/DSMC told the bounds, so their predictor is the arrival-aware one of
:mod:`ros_fdsmc.control.arrival`). Tolerances as in test_batch_equiv.py: 1e-9 relative on the
RMSEs and total variation, 1e-9 rad on the trajectory.
"""

from __future__ import annotations

import numpy as np
import pytest

from ros_fdsmc.analysis.sync_metrics import sync_metrics
from ros_fdsmc.atlas.delay_axes import DELAY_SEED_OFFSET
from ros_fdsmc.atlas.spec import AtlasSpec, row_member, row_scenario
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.batch_loop import simulate_batch
from ros_fdsmc.sim.controllers import make_controller
from ros_fdsmc.sim.oracle import simulate

CASES = {  # jitter + loss for every controller; loss alone (fixed model) and bounds from dead_time
    "fdsmc": {"uncertainty": (0.0, 0.6), "delay_min": (0.01, 0.015),
              "delay_max": (0.015, 0.02, 0.025), "delay_loss": (0.0, 0.05, 0.2)},
    "dsmc": {"dead_time": (0.01, 0.02), "delay_max": (0.02, 0.03), "delay_loss": (0.05, 0.2)},
    "smc-bl": {"delay_min": (0.005, 0.01), "delay_loss": (0.0, 0.1), "noise_theta": (0.0, 1e-4)},
    "pd": {"dead_time": (0.005, 0.015), "delay_loss": (0.05, 0.3)},
}


def _assert_member_equals_loop(spec, out, b, row, check):
    sc, noise = row_scenario(spec, row)
    assert not noise.active or row["controller"] == "smc-bl"
    from ros_fdsmc.sim.noise import NoisyController

    ctrl = make_controller(sc)
    with np.errstate(all="ignore"):  # a diverging loop run overflows on its way out
        res = simulate(sc, controller=NoisyController(ctrl, noise) if noise.active else ctrl)
    check(out, b, res, sync_metrics(res), row, spec.base.control_period)


@pytest.mark.parametrize("kind", list(CASES))
def test_batched_delay_members_equal_loop_runs(kind, member_equals_loop):
    """Five random rows of a jitter/loss grid, as one batch, equal each row's loop run."""
    spec = AtlasSpec(axes=CASES[kind], samples=2, controllers=(kind,), duration=4.0, seed=5)
    pick = np.random.default_rng(17).choice(spec.n_rows, size=5, replace=False)
    rows = [spec.row(int(r)) for r in sorted(pick)]
    models = [row_scenario(spec, r)[0].slave_delay for r in rows]
    assert any(not m.is_fixed for m in models)
    out = simulate_batch(spec.base, [row_member(spec, r) for r in rows], record=True)
    for b, row in enumerate(rows):
        _assert_member_equals_loop(spec, out, b, row, member_equals_loop)


def test_diverging_delay_member_does_not_poison_the_batch(member_equals_loop):
    """A member that diverges under jitter equals its loop run up to the divergence, and the
    others' results are bit-identical to a batch without it."""
    spec = AtlasSpec(axes={"uncertainty": (0.0, 0.95), "delay_min": (0.015,),
                           "delay_max": (0.02, 0.05), "delay_loss": (0.05,)},
                     samples=1, duration=3.0)
    rows = [spec.row(r) for r in range(spec.n_rows)]
    members = [row_member(spec, r) for r in rows]
    out = simulate_batch(spec.base, members, record=True)
    assert out.diverged.tolist() == [False, False, False, True]
    _assert_member_equals_loop(spec, out, 3, rows[3], member_equals_loop)
    sane = simulate_batch(spec.base, members[:3])
    assert np.array_equal(out.rmse[:3], sane.rmse, equal_nan=True)
    assert np.array_equal(out.tv_per_s[:3], sane.tv_per_s)
    assert np.isnan(out.tv_per_s[3]) and np.isnan(out.rmse[3]).all()


def test_delay_member_does_not_depend_on_its_batch():
    """Alone, or next to members with other bounds (other horizons and depths, the fixed
    predictor), a member's metrics are bit-identical: the table does not depend on chunks."""
    spec = AtlasSpec(axes={"delay_min": (0.005, 0.015), "delay_max": (0.015, 0.04),
                           "delay_loss": (0.1,)}, samples=1, duration=1.0)
    members = [row_member(spec, spec.row(r)) for r in range(spec.n_rows)]
    big = simulate_batch(spec.base, members)
    for b in range(len(members)):
        alone = simulate_batch(spec.base, [members[b]])
        assert np.array_equal(big.rmse[b], alone.rmse[0], equal_nan=True), b
        assert big.tv_per_s[b] == alone.tv_per_s[0]


def test_row_delay_model_and_seed():
    """Rows of the delay axes: uniform model on the bounds (a missing one is the dead time),
    relay dead time = delay_max, FDSMC told the bounds, delay seed = row seed + offset."""
    spec = AtlasSpec(axes={"delay_max": (0.02,), "delay_loss": (0.05,)}, samples=2,
                     controllers=("fdsmc", "pd"), seed=7)
    sc, _ = row_scenario(spec, spec.row(1))
    d = sc.slave_delay
    assert (d.kind, d.d_min, d.d_max, d.loss, d.seed) == ("uniform", 15, 20, 0.05,
                                                          8 + DELAY_SEED_OFFSET)
    assert sc.slave.delay_steps == 20
    assert sc.controller["params"] == {"delay_min": 0.015, "delay_max": 0.02}
    sc, _ = row_scenario(spec, spec.row(2))  # pd: not told anything
    assert sc.controller["params"] == {} and sc.slave_delay.seed == 7 + DELAY_SEED_OFFSET
    loss_only = AtlasSpec(axes={"delay_loss": (0.1,)})
    d = row_scenario(loss_only, loss_only.row(0))[0].slave_delay
    assert (d.kind, d.d_min, d.d_max, d.loss) == ("fixed", 15, 15, 0.1)


@pytest.mark.parametrize("axes, words", [
    ({"delay_min": (0.02,), "delay_max": (0.01, 0.03)}, "delay_min <= delay_max"),
    ({"delay_min": (0.02,)}, "dead_time (base)"),
    ({"delay_max": (0.0105,)}, "whole number"),
    ({"delay_loss": (1.0,)}, "outside"),
    ({"dead_time": (0.01,), "delay_min": (0.01,), "delay_max": (0.02,)}, "drop one"),
    ({"dead_time": (0.0, 0.01), "delay_loss": (0.1,)}, "losses need a delay"),
])
def test_bad_delay_axes_are_refused_at_spec_time(axes, words):
    """Invalid combinations raise one ParameterError line before any run."""
    with pytest.raises(ParameterError) as exc:
        AtlasSpec(axes=axes)
    assert words in str(exc.value) and "\n" not in str(exc.value)
