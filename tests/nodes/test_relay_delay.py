"""The slave relay under an uncertain delay: the graph against the reference.

The relay applies the scenario's delay model through the same
:class:`~ros_fdsmc.core.delay_model.NewestArrival` object the reference simulation uses, on the
same floats in the same order, so every difference is exactly 0.0 (the bit-for-bit contract).
"""

import json

import numpy as np
import pytest

from ros_fdsmc.core.delay_model import applied_indices, write_trace
from ros_fdsmc.launch.commands import write_delay_params
from ros_fdsmc.sim import build_scenario, simulate

pytestmark = pytest.mark.graph

FIELDS = ("theta", "dtheta", "tau_cmd", "tau_app")
JITTER = {"delay_model": "uniform", "delay_min": 0.010, "delay_max": 0.020,
          "delay_loss": 0.05, "delay_seed": 3}


def _max_diff(graph, ref) -> float:
    return max(float(np.abs(getattr(getattr(graph, r), f) - getattr(getattr(ref, r), f)).max())
               for r in ("master", "slave") for f in FIELDS)


def _run(context, tmp_path, scenario, duration, delay, controller="fdsmc"):
    from ros_fdsmc.nodes.in_process import run_in_process

    files = [str(write_delay_params(tmp_path / "delay.yaml", delay))] if delay else []
    params = {"scenario": scenario, "duration": duration, "controller": controller,
              "param_files": files}
    graph, nodes = run_in_process(params, context, timeout_s=90.0)
    sc = build_scenario(scenario, duration=duration, delay=delay,
                        controller={"type": controller, "delay_placement": "through-relay"})
    return graph, nodes, sc, simulate(sc)


@pytest.mark.parametrize("scenario", ["sync-nominal", "sync-uncertain"])
def test_uniform_jitter_and_loss_graph_equals_reference(context, tmp_path, scenario):
    """uniform 10-20 ms, 5 % loss, fdsmc: graph == reference, 0.0 rad (bit for bit). The
    realised model must really jitter and lose (else the test would be the fixed case)."""
    graph, nodes, sc, ref = _run(context, tmp_path, scenario, 0.6, JITTER)
    delays, lost = sc.slave_delay.realize(sc.n_steps)
    assert sc.slave_delay.kind == "uniform" and len(set(delays.tolist())) > 5 and lost.any()
    assert _max_diff(graph, ref) == 0.0
    assert np.abs(graph.slave.tau_app).max() > 0.0  # torques flowed: not vacuous
    # the applied torque really differs from a fixed 15 ms line somewhere
    fixed = simulate(build_scenario(scenario, duration=0.6, controller=sc.controller))
    assert np.abs(fixed.slave.tau_app - graph.slave.tau_app).max() > 0.0
    assert all(sum(nd.rejected.values()) == 0 for nd in nodes.values())
    assert nodes["relay_slave"].rule is not None


def test_fixed_model_unchanged(context, tmp_path):
    """delay_model fixed given explicitly: the relay keeps its FIFO, and the graph equals the
    reference of the default scenario (today's numbers), 0.0."""
    graph, nodes, sc, ref = _run(context, tmp_path, "sync-nominal", 0.4,
                                 {"delay_model": "fixed", "delay_min": 0.015})
    assert nodes["relay_slave"].rule is None
    today = simulate(build_scenario("sync-nominal", duration=0.4, controller=sc.controller))
    assert _max_diff(graph, ref) == 0.0 and _max_diff(graph, today) == 0.0


def test_trace_file_graph_equals_reference(context, tmp_path):
    """A trace (reordering, a burst of losses, the first command lost) through the graph equals
    the reference, 0.0; the applied indices follow the newest-arrival rule."""
    rows = [0.020, 0.010, 0.015, 0.012, 0.011] + [np.nan] * 4 + [0.018, 0.013, 0.016]
    rows = [np.nan] + rows[1:]
    path = write_trace(tmp_path / "trace.csv", [0.0 if np.isnan(r) else r for r in rows],
                       [bool(np.isnan(r)) for r in rows])
    graph, nodes, sc, ref = _run(context, tmp_path, "sync-nominal", 0.4,
                                 {"delay_model": "trace", "delay_trace": str(path)})
    assert sc.slave_delay.kind == "trace"
    assert _max_diff(graph, ref) == 0.0
    assert json.dumps(sc.slave_delay.to_dict(sc.control_period))  # recorded in the run config
    j = applied_indices(*sc.slave_delay.realize(sc.n_steps), sc.n_steps)
    assert j[0] == -1 and (np.diff(j) >= 0).all()


def _recipe() -> str:
    """The python block of docs/bags.md after the ``recipe: applied-commands`` marker."""
    from pathlib import Path

    text = (Path(__file__).parents[2] / "docs" / "bags.md").read_text()
    after = text.split("<!-- recipe: applied-commands -->", 1)[1]
    return after.split("```python\n", 1)[1].split("```", 1)[0]


@pytest.mark.slow
def test_run_cli_with_jitter_bag_equals_reference_and_recipe(tmp_path, module_domain):
    """``ros-fdsmc run --delay-model uniform`` (10-20 ms, 5 % loss, fdsmc, 0.5 s, separate
    processes, recorded): the bag equals the reference, 0.0; the docs/bags.md recipe, run on
    that bag with mcap and numpy only, recovers exactly the applied indices and the realised
    delays of the reference's draws (``DelayModel.realize``, ``applied_indices``)."""
    import subprocess
    import sys

    from ros_fdsmc.analysis.run_data import load_run

    bag = tmp_path / "bag"
    flags = ["--delay-model", "uniform", "--delay-min", "0.01", "--delay-max", "0.02",
             "--delay-loss", "0.05", "--delay-seed", "3"]
    proc = subprocess.run(
        [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", "0.5",
         "--controller", "fdsmc", "--bag", str(bag), "--domain-id", str(module_domain),
         *flags], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    sc = build_scenario("sync-nominal", duration=0.5, delay=JITTER,
                        controller={"type": "fdsmc", "delay_placement": "through-relay"})
    ref = simulate(sc)
    assert _max_diff(load_run(bag), ref) == 0.0
    ns: dict = {"BAG": str(bag)}
    exec(_recipe(), ns)  # noqa: S102 - the documented recipe itself
    delays, lost = sc.slave_delay.realize(sc.n_steps)
    want = applied_indices(delays, lost, sc.n_steps)
    assert np.array_equal(ns["j"], want)
    assert ns["delay"] and all(ns["delay"][jj] == delays[jj] for jj in ns["delay"])
    assert set(np.flatnonzero(lost)) <= set(ns["never"].tolist())


def test_applied_reader_takes_both_protocol_layouts():
    """The simulators read tau_applied of protocol 2 ``[k, t1, t2, j]`` and of protocol 1
    ``[k, t1, t2]`` to the same ``(k, (t1, t2))``; any other width is rejected."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    from ros_fdsmc.nodes import messages as m

    read = m.RawAppliedReader()
    new = m.RawArrayWriter(m.APPLIED_COLUMNS).fill(7, (0.25, -1.5, 3.0))
    old = m.RawArrayWriter(m.TORQUE_COLUMNS).fill(7, (0.25, -1.5))
    assert read(new) == read(old) == (7, (0.25, -1.5))
    plain = serialize_message(Float64MultiArray(data=[7.0, 0.25, -1.5, 3.0]))  # no layout
    assert read(plain) == (7, (0.25, -1.5))
    for bad in ([7.0, 0.25], [7.0, 0.25, -1.5, 3.0, 4.0], [7.0, float("nan"), 0.0, 1.0]):
        with pytest.raises(m.RejectedMessage):
            read(serialize_message(Float64MultiArray(data=bad)))


def test_applied_reader_decodes_both_layouts_without_deserializing(monkeypatch):
    """Either template is decoded by the fast path: a protocol-1 (3-column) applied torque, as
    the master's relay sends every sample, never goes through ``deserialize_message``."""
    from ros_fdsmc.nodes import messages as m

    def no_deserialize(*_a):
        raise AssertionError("the slow path was taken")

    read = m.RawAppliedReader()
    monkeypatch.setattr(m, "_deserialize", no_deserialize)
    assert read(m.RawArrayWriter(m.TORQUE_COLUMNS).fill(9, (1.0, -2.0))) == (9, (1.0, -2.0))
    assert read(m.RawArrayWriter(m.APPLIED_COLUMNS).fill(9, (1.0, -2.0, 5.0))) == (9, (1.0, -2.0))


def test_small_window_with_jitter_still_exact(context, tmp_path):
    """The tightest window the default clock stride allows (10) with d_min 10 < d_max 20: no
    stall, nothing rejected, graph == reference 0.0; the depth counts d_max (window + 2 d_max
    + 1 + margin, lockstep.history_depth), which bounds the look-ahead d_min."""
    from ros_fdsmc.nodes.in_process import run_in_process
    from ros_fdsmc.protocol.lockstep import history_depth

    files = [str(write_delay_params(tmp_path / "delay.yaml", JITTER))]
    params = {"scenario": "sync-nominal", "duration": 0.4, "controller": "fdsmc",
              "param_files": files, "window": 10}
    graph, nodes = run_in_process(params, context, timeout_s=90.0)
    sc = build_scenario("sync-nominal", duration=0.4, delay=JITTER,
                        controller={"type": "fdsmc", "delay_placement": "through-relay"})
    assert _max_diff(graph, simulate(sc)) == 0.0
    assert all(nd.depth == history_depth(10, 20) for nd in nodes.values())
    assert all(sum(nd.rejected.values()) == 0 for nd in nodes.values())


def test_identifying_afdsmc_under_jitter_graph_equals_reference(context, tmp_path):
    """afdsmc identifying the dead time and classifying the applied commands (its defaults)
    under uniform 10-20 ms with 5 % loss: graph == reference bit for bit, diagnostics (pi^ and
    the dead time in use) included. Not vacuous: the dead time leaves the 15 ms start guess
    within the run, and the classified fit is used (the dead time in use is then the classes'
    mean age, not a whole number of periods)."""
    graph, nodes, sc, ref = _run(context, tmp_path, "sync-uncertain", 0.6, JITTER, "afdsmc")
    assert _max_diff(graph, ref) == 0.0
    assert np.array_equal(graph.diagnostics, ref.diagnostics)
    L = ref.diagnostics[:, list(ref.diagnostic_labels).index("dead_time_hat")]
    assert L[0] == 0.015 and np.any(L != 0.015)
    periods = L / sc.control_period
    assert np.any(np.abs(periods - np.round(periods)) > 1e-6)
    assert all(sum(nd.rejected.values()) == 0 for nd in nodes.values())
