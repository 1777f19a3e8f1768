"""The FDSMC's predictor over the newest-arrival rule."""

import numpy as np
import pytest

from ros_fdsmc.analysis.sync_metrics import sync_metrics
from ros_fdsmc.control.arrival import arrival_weights, effective_age
from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.sim.controllers import controller_config, make_controller


def test_weights_of_a_fixed_delay_select_the_commands_in_flight():
    """d_min = d_max = 15 and the command of age 16 applied at k - 1: at k + s the command of
    age 15 - s is applied with probability 1 (today's predictor)."""
    W = arrival_weights(15, 15, 16, 15)[16]
    assert np.array_equal(W, np.eye(17)[1:16])


def test_weights_are_probabilities():
    """Every row of every table sums to 1 (to rounding) and is non-negative."""
    W = arrival_weights(10, 20, 30, 12)[1:]
    assert W.min() >= 0.0
    np.testing.assert_allclose(W.sum(-1), 1.0, rtol=0, atol=1e-12)


def test_effective_age():
    """Mean age of the applied command: d for a fixed delay; for uniform 10..20 by hand:
    10 + sum_a prod_{i=10}^{a} (20 - i) / 11 = 12.852..."""
    assert effective_age(15, 15) == 15.0
    tail, p = 0.0, 1.0
    for a in range(10, 21):
        p *= (20 - a) / 11
        tail += p
    assert effective_age(10, 20) == pytest.approx(10 + tail, rel=1e-12)


JITTER = {"delay_model": "uniform", "delay_min": 0.010, "delay_max": 0.020, "delay_loss": 0.05}


def test_bounds_reach_the_controller():
    """Told the bounds 10-20 ms, the FDSMC predicts over floor(12.85) = 12 periods."""
    sc = build_scenario("sync-nominal", duration=0.1, controller=controller_config("fdsmc"),
                        delay=JITTER)
    sc.controller["params"].update(delay_min=0.010, delay_max=0.020)
    assert make_controller(sc).delay_steps == 12


@pytest.mark.slow
def test_fdsmc_meets_the_jitter_target():
    """The jitter target: FDSMC, nominal slave, uniform 10-20 ms, 5 % loss, told the bounds:
    link-2 RMSE [5, 20] s <= 1e-4 rad (measured 3.64e-5; 1.06e-4 with the fixed-delay
    predictor, 1.76e-5 at a fixed 15 ms)."""
    sc = build_scenario("sync-nominal", duration=20.0, controller=controller_config("fdsmc"),
                        delay=JITTER)
    sc.controller["params"].update(delay_min=0.010, delay_max=0.020)
    m = sync_metrics(simulate(sc))
    assert not m["diverged"] and m["rmse"]["5-20"]["link2"] <= 1e-4


def test_robustness_table_and_section(tmp_path):
    """The table generator on a 1 s, two-cell grid: rows carry the metrics; the reproduce
    section writes its files and the Markdown names both cells (values are the runs')."""
    from types import SimpleNamespace

    from ros_fdsmc.analysis import robustness_report as rr
    from ros_fdsmc.analysis.robustness import robustness_markdown, robustness_table

    rows = robustness_table(6.0, workers=1, controllers=(("fdsmc", "fdsmc", True),),
                            scenarios=("sync-nominal",), ranges=((15, 15), (10, 20)),
                            losses=(0.05,))
    assert [r["range_ms"] for r in rows] == [[15, 15], [10, 20]]
    assert all(0 < r["rmse2_5_20"] < 1e-3 and r["tv_per_s"] > 0 for r in rows)
    md = robustness_markdown(rows)
    assert "| fdsmc | 15–15 |" in md and "| fdsmc | 10–20 |" in md
    grid = {"controllers": (("pd", "pd", False),), "scenarios": ("sync-nominal",),
            "ranges": ((15, 15),), "losses": (0.0,)}
    old = rr.DEMO_GRID
    rr.DEMO_GRID = grid
    try:
        ctx = SimpleNamespace(out=tmp_path, demo=True, summary={})
        title, text = rr.robustness_section(ctx)
    finally:
        rr.DEMO_GRID = old
    assert "uncertain delay" in title and "| pd | 15–15 |" in text
    assert (tmp_path / "robustness.json").exists() and "robustness" in ctx.summary
