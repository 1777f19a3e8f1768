"""The whole graph in one process against the reference simulation, sample for sample."""

import numpy as np
import pytest

from ros_fdsmc.sim import build_scenario, simulate

pytestmark = pytest.mark.graph

FIELDS = ("theta", "dtheta", "tau_cmd", "tau_app")


def _max_diff(graph, ref) -> float:
    diffs = [0.0]
    for robot in ("master", "slave"):
        a, b = getattr(graph, robot), getattr(ref, robot)
        assert (a is None) == (b is None)
        if a is not None:
            diffs += [float(np.abs(getattr(a, f) - getattr(b, f)).max()) for f in FIELDS]
    return max(diffs)


@pytest.mark.parametrize(("params", "node_params"), [
    ({"scenario": "sync-nominal", "duration": 0.6}, None),
    ({"scenario": "sync-uncertain", "duration": 0.5, "delay_placement": "at-actuator"}, None),
    ({"scenario": "chaos", "duration": 0.3}, {"relay_master": {"dead_time": 0.015}}),
    ({"scenario": "sync-uncertain", "duration": 0.5, "controller": "fdsmc"}, None),
])
def test_graph_equals_reference(context, params, node_params):
    """Reference: ros_fdsmc.sim.simulate on the same Scenario. The nodes call the same core
    functions on the same floats in the same order, so the difference is exactly 0.0
    (bit for bit, the project's contract; was <= 1e-12, measured 0.0)."""
    from ros_fdsmc.nodes.in_process import run_in_process

    graph, nodes = run_in_process(params, context, timeout_s=60.0, node_params=node_params)
    sc = build_scenario(params["scenario"], duration=params["duration"],
                        controller={"type": params.get("controller", "pd"),
                                    "delay_placement": params.get("delay_placement",
                                                                  "through-relay")})
    ref = simulate(sc)
    assert graph.diagnostic_labels == ref.diagnostic_labels
    assert np.array_equal(graph.diagnostics, ref.diagnostics)
    assert graph.t.shape == ref.t.shape == (sc.n_steps + 1,)
    assert _max_diff(graph, ref) == 0.0
    assert np.abs(graph.master.theta).max() > 0.1  # it moved: the comparison is not vacuous
    assert all(sum(nd.rejected.values()) == 0 for nd in nodes.values())


def test_single_threaded_executor_fallback(context):
    """The fallback executor gives the same trajectory, bit for bit (reference: simulate)."""
    from ros_fdsmc.nodes.in_process import run_in_process

    params = {"scenario": "sync-nominal", "duration": 0.2, "executor": "single"}
    graph, _ = run_in_process(params, context, executor="single")
    ref = simulate(build_scenario("sync-nominal", duration=0.2,
                                  controller={"type": "pd", "delay_placement": "through-relay"}))
    assert _max_diff(graph, ref) == 0.0
