"""The batched adaptive FDSMC equals the loop controller, member by member.

Reference: the loop ``simulate`` with :class:`~ros_fdsmc.control.afdsmc.AFDSMCController`
(dead time identified online from the start guess ``assumed_dead_time``). The batched form runs
the same arithmetic with the fractional operators' blocked far field (<= 2e-12 relative of the
scalar operator, docs/atlas.md) and its small matrix products and 5 x 5 inverse (with
``arrival='classify'`` also the window fit's sums and 5 x 5 solve, and the expected torques)
as plain sums, Gauss-Jordan and LU instead of BLAS/LAPACK: both differ from exact arithmetic
by ~1e-16 relative per operation. The bound, 1e-9 relative on every RMSE and the total
variation and 1e-9 rad on the trajectory (up to the divergence), leaves room for the closed
loop's amplification of those roundings (measured on the tracking members of
:func:`test_batched_afdsmc_members_equal_loop_runs`: <= 1.6e-12 relative with ``'fixed'``,
<= 9.4e-11 with ``'classify'``, the largest on the fixed-delay member whose 8e-6 rad RMSE
differs by 8e-16 rad; the trajectories to 1.5e-12 rad).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ros_fdsmc.analysis.sync_metrics import sync_metrics
from ros_fdsmc.atlas.engine import run_chunk
from ros_fdsmc.atlas.spec import ESTIMATE_COLUMNS, AtlasSpec, row_member, row_scenario
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.batch_loop import simulate_batch
from ros_fdsmc.sim.controllers import make_controller
from ros_fdsmc.sim.noise import NoisyController
from ros_fdsmc.sim.oracle import simulate

#: True dead times from below to beyond the candidate bank (80 ms > delay_search = 50 ms:
#: the identification cannot find it and the member diverges), the start guess 15 ms,
#: jitter +-5 ms with 5 % loss, per-member gains and measurement noise.
AXES = {"uncertainty": (0.0, 0.3, 0.6), "dead_time": (0.005, 0.019, 0.03, 0.08),
        "assumed_dead_time": (0.015,), "delay_jitter": (0.0, 0.005), "delay_loss": (0.05,),
        "K_p": (60.0, 100.0), "noise_dtheta": (0.0, 1e-3)}
#: A member with a fixed dead time (30 ms, no jitter, no loss) in the 30 % box.
FIXED_DELAY = {"uncertainty": (0.3,), "dead_time": (0.03,), "assumed_dead_time": (0.015,)}

#: Members that diverge with ``arrival='classify'``: a true dead time (200 ms) far beyond
#: the candidate bank, in the 60 % box, with and without jitter (measured: they diverge at
#: 1.4-1.6 s; with ``'classify'`` the 80 ms members of :data:`AXES` keep tracking, with
#: ``'fixed'`` they diverge and are the test's diverging members).
DIVERGING = {"uncertainty": (0.6,), "dead_time": (0.2,), "assumed_dead_time": (0.015,),
             "delay_jitter": (0.0, 0.005), "delay_loss": (0.05,), "K_p": (100.0,)}


#: Joint speed (rad/s) from which a diverging run's blow-up is under way: one period then
#: multiplies rounding by ~1e3 (measured: 1.2e-10 rad at 430-820 rad/s, 1.9e-7 one sample
#: later at 5.9e3 rad/s, the sample before the error passes 10 rad).
SPIN = 1e3


def _loop(spec, row, arrival=None):
    sc, noise = row_scenario(spec, row)
    if arrival is not None:
        sc = replace(sc, controller={**sc.controller,
                                     "params": {**sc.controller["params"], "arrival": arrival}})
    ctrl = make_controller(sc)
    res = simulate(sc, controller=NoisyController(ctrl, noise) if noise.active else ctrl)
    return res, sync_metrics(res), ctrl


def _members(spec, rows, arrival=None):
    """The batched members of ``rows``, with ``arrival`` (default: the controller's)."""
    mems = [row_member(spec, r) for r in rows]
    if arrival is None:
        return mems
    return [replace(m, config=replace(m.config, arrival=arrival)) for m in mems]


def _is(row, **values):
    return all(row[k] == v for k, v in values.items())


@pytest.mark.parametrize("arrival", ["classify", "fixed"])
def test_batched_afdsmc_members_equal_loop_runs(member_equals_loop, arrival):
    """Random grid points (jitter and loss, noise, a true dead time the start guess misses by
    4-15 ms or one beyond the candidate bank), a fixed-delay member and a jittered one with
    loss in the 60 % box whose true dead time (19 ms) is not the start guess (15 ms), plus two
    members that diverge, as one batch, for both arrival models: each tracking member equals
    its loop run in RMSEs, total variation and trajectory, and its final model and identified
    dead time equal the loop controller's; a diverging member diverges in both, within 10 ms
    (the loop controller holds its last command when a step fails, e.g. on
    ``math.cos(inf)``; the batch sends the NaN), its trajectory equal until the blow-up is
    under way (:data:`SPIN`). With ``'classify'`` the loop's classified fit is in use at the
    end in some member with an age histogram of more than one age (the batched predictor's
    expected torques are then what the comparison checks), and in the fixed-delay member."""
    spec = AtlasSpec(axes=AXES, samples=1, controllers=("afdsmc",), duration=6.0, seed=5)
    pick = np.random.default_rng(7).choice(spec.n_rows, size=6, replace=False)
    rows = [spec.row(int(r)) for r in sorted(pick)]
    every = list(map(spec.row, range(spec.n_rows)))
    jitter = next(r for r in every if _is(r, dead_time=0.019, uncertainty=0.6,
                                          delay_jitter=0.005, K_p=100.0, noise_dtheta=0.0))
    rows.append(jitter)
    specs = [spec] * len(rows)
    one = AtlasSpec(axes=FIXED_DELAY, samples=1, controllers=("afdsmc",), duration=6.0, seed=5)
    div = AtlasSpec(axes=DIVERGING, samples=1, controllers=("afdsmc",), duration=6.0, seed=5)
    assert one.base == div.base == spec.base
    fixed = one.row(0)
    rows.append(fixed)
    specs.append(one)
    if arrival == "classify":
        specs += [div] * div.n_rows
        rows += list(map(div.row, range(div.n_rows)))
    else:
        rows += [r for r in every if _is(r, dead_time=0.08, uncertainty=0.6, K_p=100.0,
                                         noise_dtheta=0.0)][:2]
        specs += [spec] * 2
    mems = [_members(sp, [r], arrival)[0] for sp, r in zip(specs, rows, strict=True)]
    out = simulate_batch(spec.base, mems, record=True)
    assert out.diverged.sum() >= 2 and (~out.diverged).sum() >= 4
    found, spread = set(), 0
    h = spec.base.control_period
    for b, row in enumerate(rows):
        res, m, ctrl = _loop(specs[b], row, arrival)
        fit = getattr(ctrl, "_em_fit", None)
        if not m["diverged"] and fit is not None:
            spread += int(np.count_nonzero(fit.ages) > 1)
        if arrival == "classify" and row is fixed:
            assert fit is not None, row
        if m["diverged"]:  # the loop's failure guards are not batched: the blow-up itself
            assert out.diverged[b], row  # may come a few samples apart
            k = int(round(min(m["diverged_at_s"], out.diverged_at_s[b]) / h))
            assert abs(m["diverged_at_s"] - out.diverged_at_s[b]) <= 0.01, row
            fast = np.flatnonzero(np.abs(res.slave.dtheta[:k]).max(axis=1) > SPIN)
            k = int(fast[0]) if fast.size else k  # a blow-up under way: no longer compared
            assert k > 300, row
            assert np.max(np.abs(out.theta[:k, b] - res.slave.theta[:k])) <= 1e-9, row
            assert np.all(np.isnan(out.rmse[b]))
            continue
        member_equals_loop(out, b, res, m, row, h)
        if not m["diverged"]:
            est = np.array(ctrl.estimate)
            assert np.max(np.abs(out.estimate[b] / est - 1.0)) <= 1e-9, row
            assert out.dead_time_hat[b] == ctrl.diagnostics[-1], row
            found.add(round(out.dead_time_hat[b] * 1e3))
    assert len(found) >= 2  # the members identified different dead times
    assert spread >= (1 if arrival == "classify" else 0)


@pytest.mark.parametrize("arrival", ["classify", "fixed"])
def test_member_result_does_not_depend_on_its_batch(arrival):
    """A member alone and in a batch whose members identify other dead times (the master's
    prediction then differs per member) gives bit-identical metrics and estimates."""
    spec = AtlasSpec(axes={"uncertainty": (0.0, 0.6), "dead_time": (0.005, 0.03),
                           "assumed_dead_time": (0.015,)}, samples=1,
                     controllers=("afdsmc",), duration=1.0)
    rows = [spec.row(r) for r in range(spec.n_rows)]
    all_ = simulate_batch(spec.base, _members(spec, rows, arrival))
    assert len(set(all_.dead_time_hat.tolist())) == 2
    for b in (0, 3):
        one = simulate_batch(spec.base, _members(spec, rows[b:b + 1], arrival))
        assert np.array_equal(one.rmse[0], all_.rmse[b], equal_nan=True)
        assert one.tv_per_s[0] == all_.tv_per_s[b]
        assert np.array_equal(one.estimate[0], all_.estimate[b])


def test_atlas_rows_carry_the_estimate_errors():
    """An afdsmc chunk's rows have the estimate columns: the model's largest relative error
    against the row's own slave (that of the loop run, computed here independently), the
    identified dead time and its error against the relay's; other controllers' rows NaN."""
    spec = AtlasSpec(axes={"uncertainty": (0.6,), "dead_time": (0.019,),
                           "assumed_dead_time": (0.015,)}, samples=1,
                     controllers=("afdsmc", "fdsmc"), duration=1.0)
    a, f = (run_chunk(spec.to_json(), i)[0] for i in range(2))
    res, m, ctrl = _loop(spec, spec.row(0))
    sc, _ = row_scenario(spec, spec.row(0))
    ref = np.max(np.abs(np.array(ctrl.estimate) / np.array(sc.slave.params.coeffs) - 1.0))
    assert a["param_error"] == pytest.approx(ref, rel=1e-9)
    assert a["dead_time_hat"] == ctrl.diagnostics[-1] == pytest.approx(0.019)
    assert a["dead_time_error"] == pytest.approx(0.0, abs=1e-12)
    assert all(np.isnan(f[c]) for c in ESTIMATE_COLUMNS)


@pytest.mark.parametrize("override, name", [({"arrival": "pattern"}, "arrival"),
                                            ({"identify_delay": False}, "identify_delay"),
                                            ({"predictor": "rk4"}, "predictor")])
def test_options_without_a_batched_form_are_refused(override, name):
    """Options the batched afdsmc does not implement: one ParameterError naming the option
    (never a silently different controller)."""
    from dataclasses import replace

    spec = AtlasSpec(axes={"dead_time": (0.015,)}, controllers=("afdsmc",), duration=0.1)
    mem = row_member(spec, spec.row(0))
    mem = replace(mem, config=replace(mem.config, **override))
    with pytest.raises(ParameterError, match=f"`{name}`"):
        simulate_batch(spec.base, [mem])


def test_zero_start_guess_is_refused_at_spec_time():
    """A dead time (start guess) of 0 with afdsmc: one line naming the axis."""
    with pytest.raises(ParameterError, match="--axis dead_time = 0"):
        AtlasSpec(axes={"dead_time": (0.0, 0.015)}, controllers=("afdsmc",))
