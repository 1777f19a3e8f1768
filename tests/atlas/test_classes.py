"""Run classes (atlas/classes.py) and window names by the run.

References: the class definitions themselves at their boundaries (tracks: late link-2 RMSE
<= 1e-2 rad; bounded: max error <= pi; else diverged), and the loop reference simulation for
the batched loop's largest tracking error (the same samples: equal to 1e-9 relative, the
batched loop's bound).
"""

from __future__ import annotations

import math

import numpy as np

from ros_fdsmc.atlas.classes import classify, late_metric, window_columns
from ros_fdsmc.atlas.spec import AtlasSpec, metric_columns, row_member, row_scenario
from ros_fdsmc.sim.batch_loop import simulate_batch
from ros_fdsmc.sim.controllers import make_controller
from ros_fdsmc.sim.oracle import simulate


def test_classes_at_their_boundaries():
    """At the thresholds the better class wins; NaN RMSE does not track; a divergence flag or a
    non-finite max error is diverged whatever the RMSE."""
    assert classify(1e-2, 0.5, False) == "tracks"
    assert classify(np.nextafter(1e-2, 1.0), 0.5, False) == "bounded"
    assert classify(0.3, math.pi, False) == "bounded"
    assert classify(0.3, np.nextafter(math.pi, 4.0), False) == "diverged"
    assert classify(float("nan"), 1.0, False) == "bounded"
    assert classify(1e-5, 0.1, True) == "diverged"
    assert classify(1e-5, float("nan"), False) == "diverged"


def test_window_names_follow_the_run():
    """A 6 s run's windows are 5-6 s and 0.1-6 s (as `simulate --json` names them), a 20 s
    run's 5-20 and 0.1-20; the late metric of a run under 6 s is the 0.1 s window."""
    assert window_columns(6.0) == ("rmse_link1_5_6", "rmse_link2_5_6", "rmse_link1_0.1_6",
                                   "rmse_link2_0.1_6")
    assert window_columns(20.0)[1] == "rmse_link2_5_20" == late_metric(20.0)
    assert late_metric(30.0) == "rmse_link2_5_20" and late_metric(1.5) == "rmse_link2_0.1_1.5"
    assert "max_error" in metric_columns(6.0) and "class" in metric_columns(6.0)


def test_batched_max_error_equals_the_loop():
    """The batched loop's largest tracking error (either link, whole run) equals the loop
    reference's max |theta_s - theta_m| to 1e-9 relative on every member that does not
    diverge; a diverging one (u = 0.9 at 30 ms; the loop goes on to NaN) exceeds pi there."""
    spec = AtlasSpec(axes={"uncertainty": (0.0, 0.9), "dead_time": (0.015, 0.03)}, samples=1,
                     controllers=("fdsmc",), duration=1.5, seed=2)
    rows = [spec.row(r) for r in range(spec.n_rows)]
    out = simulate_batch(spec.base, [row_member(spec, r) for r in rows])
    assert out.diverged.any() and not out.diverged.all()
    for b, row in enumerate(rows):
        sc, _ = row_scenario(spec, row)
        res = simulate(sc, controller=make_controller(sc))
        ref = float(np.abs(res.slave.theta - res.master.theta).max())
        if out.diverged[b]:
            assert out.max_error[b] > math.pi and not np.isfinite(ref) or ref > 10.0
            continue
        assert abs(out.max_error[b] - ref) <= 1e-9 * ref, (row, out.max_error[b], ref)
