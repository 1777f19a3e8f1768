"""The launch-description API: ``launch_scripts/master_slave.py`` and ``ros-fdsmc run`` start the
same processes with the same parameters; a description with one node swapped for another
executable runs the graph.

References: the command lines come from the same :meth:`Node.command`, so they are compared
for equality, token by token (nothing is started); before this API the launcher built them with
:func:`ros_fdsmc.launch.commands.node_command`, which must still give the same tokens. The run
of a swapped description is compared with the reference simulation (built-in ``pd``), which the
example external PD equals bit for bit (``tests/external``): ``array_equal``.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ros_fdsmc.cli import build_parser
from ros_fdsmc.cli.run import options_from_args
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.launch.commands import node_command, recorder_parameters
from ros_fdsmc.launch.description import LaunchDescription, Node, Recorder, graph_description
from ros_fdsmc.protocol.topology import nodes_for

ROOT = Path(__file__).resolve().parents[2]
WORK = Path("/nonexistent/run-dir")


def _script():
    spec = importlib.util.spec_from_file_location("master_slave", ROOT / "launch_scripts" /
                                                  "master_slave.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _cli_options(*flags: str):
    return options_from_args(build_parser().parse_args(["run", *flags]))


def test_script_and_run_flags_start_the_same_processes():
    """The script's description == the one ``ros-fdsmc run --scenario sync-nominal --controller
    fdsmc --duration 20 --bag bags/master-slave`` builds: same names, same command lines,
    same recorder (bag and parameters)."""
    ms = _script()
    opts = _cli_options("--scenario", "sync-nominal", "--controller", "fdsmc", "--duration",
                        "20", "--bag", "bags/master-slave")
    assert opts == ms.RUN
    script, flags = ms.generate_launch_description(), graph_description(opts)
    assert [n.name for n in script.nodes] == ["clock", "master", "relay_master", "master_pd",
                                              "slave", "relay_slave", "controller"]
    assert script.node_commands(WORK) == flags.node_commands(WORK)
    assert script.recorder == flags.recorder == Recorder(bag="bags/master-slave")
    sc = opts.build_scenario()
    assert (recorder_parameters(sc, replace(opts, bag=script.recorder.bag), "b")
            == recorder_parameters(sc, opts, "b"))


@pytest.mark.parametrize("flags", [
    (), ("--scenario", "sync-uncertain", "--L", "0.01", "--no-bag"), ("--scenario", "chaos"),
    ("--controller", "pd", "--clock-stride", "1", "--window", "8", "--executor", "single"),
])
def test_description_has_the_tokens_of_node_command(flags):
    """Every process of ``graph_description`` has exactly the arguments ``node_command`` gives
    (the launcher's former command lines; ``-p`` order aside)."""
    opts = _cli_options(*flags)
    sc = opts.build_scenario()
    old = [(s.name, node_command(s, opts, sc, WORK)) for s in nodes_for(sc)]
    new = graph_description(opts).node_commands(WORK)
    assert [n for n, _ in old] == [n for n, _ in new]
    for (name, a), (_, b) in zip(old, new, strict=True):
        assert a[:5] == b[:5] and sorted(a) == sorted(b), name


def test_node_commands_and_errors():
    """An executable node gets its name, remappings, files and parameters, no record path;
    a node needs exactly one of module and executable; one recorder at most."""
    n = Node(name="controller", executable=["python3", "my.py"], parameters={"duration": 2.0,
             "flag": True, "topics": ["/a", "/b"]}, param_files=["p.yaml"],
             remappings={"/slave/tau_cmd": "/x"})
    (name, cmd), = LaunchDescription([n]).node_commands(WORK)
    assert name == "controller" and cmd == [
        "python3", "my.py", "--ros-args", "-r", "__node:=controller", "-r", "/slave/tau_cmd:=/x",
        "--params-file", "p.yaml", "-p", "duration:=2.0", "-p", "flag:=true",
        "-p", "topics:=['/a', '/b']"]
    own = Node(name="master", module="ros_fdsmc.nodes.robot_sim")
    assert own.command({"record_path": "r.npz"})[:3] == [sys.executable, "-m",
                                                         "ros_fdsmc.nodes.robot_sim"]
    assert LaunchDescription([own]).node_commands(WORK)[0][1][-1] == \
        f"record_path:={WORK / 'master.npz'}"
    with pytest.raises(ParameterError, match="exactly one of `module` and `executable`"):
        Node(name="x")
    with pytest.raises(ParameterError, match="exactly one"):
        Node(name="x", module="m", executable=["e"])
    with pytest.raises(ParameterError, match="at most one Recorder"):
        _ = LaunchDescription([Recorder("a"), Recorder("b")]).recorder


@pytest.mark.graph
@pytest.mark.slow
def test_swapped_controller_executable_runs_the_graph(tmp_path):
    """The script's description with ``controller`` swapped for the example external PD
    executable runs to the end; the bag equals the reference with the built-in pd."""
    pytest.importorskip("rclpy")
    from ros_fdsmc.analysis.run_data import load_run
    from ros_fdsmc.launch.launcher import run_description
    from ros_fdsmc.sim import build_scenario, simulate

    ms = _script()
    run_opts = replace(ms.RUN, controller="pd", duration=1.0, bag=str(tmp_path / "bag"))
    ms.RUN, ms.COMMON = run_opts, {**ms.COMMON, "controller": "pd", "duration": 1.0}
    ms.COMMON.pop("controller_module", None)
    desc = ms.generate_launch_description()
    ext = Node(name="controller", executable=[sys.executable, str(ROOT / "launch_scripts" /
                                                                  "external_pd_controller.py")],
               parameters={"duration": 1.0})
    desc = LaunchDescription([ext if getattr(e, "name", "") == "controller" else e
                              for e in desc.entities[:-1]] + [Recorder(str(tmp_path / "bag"))])
    run = run_description(desc, run_opts)
    assert run.result is None and sum(run.rejected.values()) == 0
    ref = simulate(build_scenario("sync-nominal", duration=1.0,
                                  controller={"type": "pd", "delay_placement": "through-relay"}))
    got = load_run(tmp_path / "bag")
    assert np.array_equal(got.slave.theta, ref.slave.theta)
    assert np.array_equal(got.master.theta, ref.master.theta)


def test_external_controller_description():
    """``--external controller``: the description has every node but the controller, each
    configured as for pd whatever ``--controller``/``--controller-module`` say (the graph then
    expects no diagnostics topic from the external node)."""
    module = f"{ROOT / 'launch_scripts' / 'my_pd_controller.py'}:MyPD"
    opts = _cli_options("--external", "controller", "--controller", "fdsmc",
                        "--controller-module", module)
    desc = graph_description(opts)
    assert "controller" not in [n.name for n in desc.nodes] and len(desc.nodes) == 6
    for _name, cmd in desc.node_commands(WORK):
        assert "controller:=pd" in cmd and not any("controller_module" in c for c in cmd)
