"""Composed containers (``ros-fdsmc run --compose``): every mode exact, nodes listed, failures
named.

Reference: the reference simulation ``ros_fdsmc.sim.simulate`` of the same scenario. Every
composition only changes which nodes share a process; they compute the same floats in the
same order, so the graph's trajectories and its bag equal the reference bit for bit
(``== 0.0``, no tolerance).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from ros_fdsmc.analysis.run_data import load_run  # noqa: E402
from ros_fdsmc.launch import GraphOptions, run_graph  # noqa: E402
from ros_fdsmc.launch.compose import groups  # noqa: E402
from ros_fdsmc.nodes.container import failing_node, parse_nodes  # noqa: E402
from ros_fdsmc.protocol.topology import nodes_for  # noqa: E402
from ros_fdsmc.sim import build_scenario, simulate  # noqa: E402

pytestmark = pytest.mark.graph
DURATION = 0.5

CASES = [  # (scenario, delay placement): nominal through the relay, uncertain at the actuator
    ("sync-nominal", "through-relay"),
    ("sync-uncertain", "at-actuator"),
]


def _worst(a, b) -> float:
    return max(float(np.nanmax(np.abs(np.asarray(a) - np.asarray(b)))), 0.0)


def _assert_bag_equals(bag, ref) -> None:
    """The bag's robot trajectories equal the reference's bit for bit."""
    played = load_run(bag)
    for robot in ("master", "slave"):
        for field in ("theta", "dtheta", "tau_cmd", "tau_app"):
            a = getattr(getattr(played, robot), field)
            b = getattr(getattr(ref, robot), field)
            assert np.array_equal(a, b), (robot, field, _worst(a, b))


@pytest.mark.slow
@pytest.mark.parametrize("compose", ["none", "sides", "all"])
@pytest.mark.parametrize(("scenario", "placement"), CASES)
def test_every_composition_is_exact_bag_included(tmp_path, domain_id, compose, scenario,
                                                 placement):
    """Graph and bag equal the reference bit for bit in every composition mode."""
    bag = tmp_path / "bag"
    run = run_graph(GraphOptions(scenario=scenario, controller="fdsmc",
                                 delay_placement=placement, duration=DURATION,
                                 domain_id=domain_id, bag=str(bag), compose=compose))
    sc = build_scenario(scenario, duration=DURATION,
                        controller={"type": "fdsmc", "delay_placement": placement})
    ref = simulate(sc)
    cols = ref.columns()
    got = run.result.columns()
    assert set(cols) <= set(got)
    for c in cols:
        assert np.array_equal(got[c], cols[c], equal_nan=True), (c, _worst(got[c], cols[c]))
    _assert_bag_equals(bag, ref)
    assert sum(run.rejected.values()) == 0


@pytest.mark.slow
def test_recorder_in_the_container_is_exact_and_closes_the_bag(tmp_path, domain_id):
    """``--recorder-in-container`` (the recorder on the ``all`` container's executor): graph
    and bag equal the reference bit for bit, every message recorded, the bag closed."""
    from ros_fdsmc.bag.reader import info

    bag = tmp_path / "bag"
    run = run_graph(GraphOptions(scenario="sync-uncertain", controller="fdsmc",
                                 duration=DURATION, domain_id=domain_id, bag=str(bag),
                                 compose="all", recorder_in_container=True,
                                 log_dir=str(tmp_path / "logs")))
    ref = simulate(build_scenario("sync-uncertain", duration=DURATION,
                                  controller={"type": "fdsmc"}))
    _assert_bag_equals(bag, ref)
    summary = info(bag)
    assert not summary.recovered
    assert summary.message_count == run.messages + 1  # + the run configuration
    pids = json.loads((tmp_path / "logs" / "pids.json").read_text())
    assert pids["recorder"] == pids["clock"]  # one process


def test_groups_of_each_mode():
    """``sides`` splits master and slave side, ``all`` is one container, ``none`` one process
    per node; a group of one node (a split part) is a plain node process."""
    specs = nodes_for(build_scenario("sync-nominal", duration=0.1))
    names = {p: [s.name for s in ss] for p, ss in groups("sides", specs).items()}
    assert names == {"master_side": ["clock", "master", "relay_master", "master_pd"],
                     "slave_side": ["slave", "relay_slave", "controller"]}
    assert list(groups("all", specs)) == ["graph"]
    assert list(groups("none", specs)) == [s.name for s in specs]
    part = [s for s in specs if s.name in ("clock", "slave", "relay_slave")]
    assert list(groups("sides", part)) == ["clock", "slave_side"]


def test_bad_node_list_is_refused():
    """``--nodes`` entries must be NAME=MODULE of a known module, each name once."""
    assert parse_nodes("a=clock,b=relay") == [("a", "clock"), ("b", "relay")]
    for bad in ("a=nosuch", "a", "a=clock,a=relay"):
        with pytest.raises(Exception, match="--nodes"):
            parse_nodes(bad)


def test_failing_node_is_found_in_the_traceback():
    """The node whose method raised is the innermost ``self`` of the traceback that is one of
    the container's nodes."""
    class Node:
        def boom(self):
            raise RuntimeError("x")

    a, b = Node(), Node()
    try:
        b.boom()
    except RuntimeError as exc:
        assert failing_node(exc, {"a": a, "b": b}) == "b"


def test_invalid_parameter_in_a_container_is_named(tmp_path, domain_id):
    """A negative link length for the slave in a user file: the slave-side container exits
    2, and the launcher's error names `slave` and the parameter `l1`."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("slave:\n  ros__parameters:\n    l1: -0.1\n")
    proc = subprocess.run([sys.executable, "-m", "ros_fdsmc.nodes.container", "--nodes",
                           "slave=robot_sim,relay_slave=relay", "--status",
                           str(tmp_path / "st.json"), "--ros-args", "-p",
                           f"param_files:=['{bad}']"],
                          capture_output=True, text=True, timeout=60,
                          env={**__import__("os").environ, "ROS_DOMAIN_ID": str(domain_id)})
    assert proc.returncode == 2, proc.stderr
    assert "'slave'" in proc.stderr and "`l1`" in proc.stderr
    st = json.loads((tmp_path / "st.json").read_text())
    assert st["failed"] == "slave" and st["status"] == 2


@pytest.mark.slow
def test_composed_run_lists_the_same_node_names(tmp_path, domain_id, context):
    """An external client's ``get_node_names()`` during a ``--compose all`` run lists every
    graph node by its own name (as one process per node would)."""
    from rclpy.node import Node

    proc = subprocess.Popen([sys.executable, "-m", "ros_fdsmc", "run", "--quiet",
                             "--duration", "30", "--no-bag", "--compose", "all",
                             "--domain-id", str(domain_id), "--log-dir", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    want = {s.name for s in nodes_for(build_scenario("sync-nominal", duration=0.1))}
    seen: set[str] = set()
    try:
        client = Node("lister", context=context)
        deadline = time.monotonic() + 60
        while not want <= seen and time.monotonic() < deadline and proc.poll() is None:
            seen = set(client.get_node_names())
            time.sleep(0.2)  # discovery polling under a deadline
        client.destroy_node()
    finally:
        proc.terminate()
        proc.communicate(timeout=20)
    assert want <= seen, (want - seen, proc.returncode)
    pids = json.loads((tmp_path / "pids.json").read_text())
    assert {pids[n] for n in want} == {pids["graph"]}


def test_launcher_names_the_node_that_failed_in_a_container(tmp_path):
    """The launcher's error for a container: the node its status file names (and the
    container), else every node of a container killed from outside."""
    from ros_fdsmc.launch.supervise import died
    from ros_fdsmc.protocol.status import write_status

    members = {"slave_side": ("slave", "relay_slave", "controller")}
    killed = died("slave_side", -9, tmp_path, members)
    assert "'slave', 'relay_slave', 'controller'" in str(killed) and "signal 9" in str(killed)
    write_status(tmp_path / "slave_side_status.json", {"failed": "controller", "status": 1})
    failed = died("slave_side", 1, tmp_path, members)
    assert failed.node == "controller" and "'slave_side'" in str(failed)
    assert died("master", 2, tmp_path, members).node == "master"


def test_cli_choices_are_the_launchers():
    """``ros-fdsmc run --compose`` offers exactly the launcher's modes; a bad mode is a
    one-line parameter error naming ``compose``."""
    from ros_fdsmc.cli.run import COMPOSE_MODES as CLI_MODES
    from ros_fdsmc.errors import ParameterError
    from ros_fdsmc.launch.compose import COMPOSE_MODES

    assert CLI_MODES == COMPOSE_MODES
    with pytest.raises(ParameterError, match="`compose`"):
        GraphOptions(compose="some")


def test_chaos_through_the_launcher_is_exact(tmp_path, domain_id):
    """`chaos` (four nodes, the master's dead time L = 15 ms from the scenario, not the
    file's 5 ms) in the default composition equals the reference bit for bit."""
    run = run_graph(GraphOptions(scenario="chaos", duration=DURATION, domain_id=domain_id))
    ref = simulate(build_scenario("chaos", duration=DURATION)).columns()
    got = run.result.columns()
    for c in ref:
        assert np.array_equal(got[c], ref[c], equal_nan=True), (c, _worst(got[c], ref[c]))
