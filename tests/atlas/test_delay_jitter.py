"""The ``delay_jitter`` axis: a uniform delay around each row's dead time, told to nobody.

References: the axis's definition (bounds ``dead_time -/+ j``, clipped at 0; the relay's dead
time and the controllers' configuration unchanged) and the loop reference simulation (the
batched members equal it to 1e-9, the batched loop's bound, tests/atlas/conftest.py).
"""

from __future__ import annotations

import pytest

from ros_fdsmc.analysis.sync_metrics import sync_metrics
from ros_fdsmc.atlas.spec import AtlasSpec, row_member, row_scenario
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.batch_loop import simulate_batch
from ros_fdsmc.sim.controllers import make_controller
from ros_fdsmc.sim.oracle import simulate

AXES = {"dead_time": (0.003, 0.03), "delay_jitter": (0.0, 0.005), "delay_loss": (0.05,)}


def test_rows_jitter_around_their_dead_time_and_tell_nobody():
    """Bounds [d - 5, d + 5] periods (3 ms: [0, 8]), 5 % loss; jitter 0: the fixed model
    with the loss; the relay keeps the row's dead time; no delay bounds in the controller
    block (the FDSMC's predictor then assumes the dead time, as without jitter)."""
    spec = AtlasSpec(axes=AXES, samples=1, controllers=("fdsmc",), duration=1.0)
    seen = set()
    for r in range(spec.n_rows):
        row = spec.row(r)
        sc, _ = row_scenario(spec, row)
        d = round(row["dead_time"] / 1e-3)
        m = sc.slave.delay
        want = ((max(d - 5, 0), d + 5) if row["delay_jitter"] else (d, d))
        assert (m.d_min, m.d_max, m.loss) == (*want, 0.05)
        assert m.kind == ("uniform" if row["delay_jitter"] else "fixed")
        assert sc.slave.delay_steps == d
        assert "delay_min" not in sc.controller["params"]
        seen.add(m.kind)
    assert seen == {"uniform", "fixed"}


def test_batched_members_with_jitter_equal_the_loop(member_equals_loop):
    """fdsmc and dsmc members under jitter and loss (not told): batched == loop."""
    for kind in ("fdsmc", "dsmc"):
        spec = AtlasSpec(axes={**AXES, "uncertainty": (0.6,)}, samples=1, controllers=(kind,),
                         duration=1.5, seed=4)
        rows = [spec.row(r) for r in range(spec.n_rows)]
        out = simulate_batch(spec.base, [row_member(spec, r) for r in rows], record=True)
        for b, row in enumerate(rows):
            sc, _ = row_scenario(spec, row)
            res = simulate(sc, controller=make_controller(sc))
            member_equals_loop(out, b, res, sync_metrics(res), row, spec.base.control_period)


def test_jitter_with_bounds_is_refused():
    """delay_jitter sets both bounds: with delay_min it is refused, one line."""
    with pytest.raises(ParameterError, match="delay_jitter with delay_min"):
        AtlasSpec(axes={"delay_jitter": (0.002,), "delay_min": (0.01,)}, samples=1,
                  controllers=("fdsmc",))
