"""A small launch-description API (no rclpy): the graph as data, the way a ros2 launch file reads.

:class:`Node` (a Python module or any executable, its name, parameters, parameter files and
remappings), :class:`Recorder` (the bag) and :class:`LaunchDescription` (the list). The
launcher (:func:`ros_fdsmc.launch.launcher.run_description`) starts a description's processes and
supervises them; ``ros-fdsmc run`` builds its description from its flags with
:func:`graph_description`, and ``launch_scripts/master_slave.py`` writes the same one out by
hand for a user to copy and edit (swap one node for their own executable).

The launcher adds what only it knows to the project's own nodes (``ros_fdsmc.nodes.*``): the
run directory's ``record_path`` (and the clock's ``progress_path``). A node of another
executable gets exactly what its :class:`Node` says; it writes no record, the run's outcome
is then read from the bag.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ros_fdsmc.core.params_file import config_dir
from ros_fdsmc.errors import ParameterError

#: Prefix of the project's node modules (they get ``record_path`` from the launcher).
OWN_NODES = "ros_fdsmc.nodes."


def _value(v: Any) -> str:
    """A parameter value as ``-p name:=VALUE`` text (YAML, as ``ros2 run`` parses it)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(repr(x) if isinstance(x, str) else _value(x) for x in v) + "]"
    return str(v)


@dataclass(frozen=True)
class Node:
    """One process of the graph.

    Parameters
    ----------
    name : str
        The node name (``-r __node:=name``); the graph's nodes are found by name.
    module : str, optional
        A Python module run as ``python -m module`` (e.g. ``ros_fdsmc.nodes.relay``).
    executable : sequence of str, optional
        Any command line instead (e.g. ``["python3", "my_controller.py"]``).
    parameters : mapping
        ROS parameters (``-p name:=value``; strings are passed as written).
    param_files : sequence of str
        ``--params-file`` arguments, in order (later win, then ``parameters``).
    remappings : mapping
        ``-r from:=to`` topic remappings.
    """

    name: str
    module: str = ""
    executable: Sequence[str] = ()
    parameters: Mapping[str, Any] = field(default_factory=dict)
    param_files: Sequence[str] = ()
    remappings: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if bool(self.module) == bool(self.executable):
            raise ParameterError(f"Node {self.name!r}: give exactly one of `module` and "
                                 "`executable`")
        object.__setattr__(self, "executable", tuple(self.executable))
        object.__setattr__(self, "param_files", tuple(str(f) for f in self.param_files))

    @property
    def own(self) -> bool:
        """Whether this is one of the project's nodes (it writes a record)."""
        return self.module.startswith(OWN_NODES)

    def command(self, extra: Mapping[str, Any] | None = None) -> list[str]:
        """The command line (``extra`` parameters appended, as the launcher adds them)."""
        cmd = ([sys.executable, "-m", self.module] if self.module else list(self.executable))
        cmd += ["--ros-args", "-r", f"__node:={self.name}"]
        for src, dst in self.remappings.items():
            cmd += ["-r", f"{src}:={dst}"]
        for f in self.param_files:
            cmd += ["--params-file", f]
        for k, v in {**self.parameters, **(extra or {})}.items():
            cmd += ["-p", f"{k}:={_value(v)}"]
        return cmd


@dataclass(frozen=True)
class Recorder:
    """The recorder of the run (``ros_fdsmc.nodes.recorder``): every data topic into ``bag``.

    Its topics, QoS, stamp policies and acknowledgement follow from the graph
    (:func:`ros_fdsmc.launch.commands.recorder_parameters`).
    """

    bag: str
    force: bool = False
    compression: str = ""


@dataclass(frozen=True)
class LaunchDescription:
    """What the launcher starts: :class:`Node` and :class:`Recorder` entities, in order."""

    entities: Sequence[Node | Recorder]

    @property
    def nodes(self) -> list[Node]:
        """The nodes, in order."""
        return [e for e in self.entities if isinstance(e, Node)]

    @property
    def recorder(self) -> Recorder | None:
        """The recorder, if the run is recorded here."""
        recs = [e for e in self.entities if isinstance(e, Recorder)]
        if len(recs) > 1:
            raise ParameterError("a launch description has at most one Recorder")
        return recs[0] if recs else None

    def node_commands(self, workdir: Path) -> list[tuple[str, list[str]]]:
        """``(name, command)`` of every node, the launcher's parameters added."""
        out = []
        for node in self.nodes:
            extra = {}
            if node.own:
                extra["record_path"] = str(workdir / f"{node.name}.npz")
                if node.name == "clock":
                    extra["progress_path"] = str(workdir / "progress")
            out.append((node.name, node.command(extra)))
        return out


def default_param_files(scenario: str, params: Sequence[str] = ()) -> list[str]:
    """The parameter files of every node: ``default.yaml`` (+ ``uncertain.yaml``), then the
    user's."""
    files = [config_dir() / "params" / "default.yaml"]
    if scenario == "sync-uncertain":
        files.append(config_dir() / "params" / "uncertain.yaml")
    return [str(f) for f in files] + [str(p) for p in params]


def graph_description(opts, sc=None) -> LaunchDescription:
    """The description ``ros-fdsmc run`` starts for ``opts`` (:class:`GraphOptions`): this
    part's nodes (scenario order) and, if it records here, the recorder."""
    import json

    from ros_fdsmc.launch.external import graph_options
    from ros_fdsmc.launch.options import plan_part
    from ros_fdsmc.protocol.topology import RECORDER_ACK, nodes_for

    opts = graph_options(opts)
    sc = opts.build_scenario() if sc is None else sc
    part = plan_part(opts, sc)
    common = {"scenario": opts.scenario, "controller": opts.controller,
              "delay_placement": opts.delay_placement, "duration": float(sc.duration),
              "L": -1.0 if opts.L is None else float(opts.L), "window": opts.window,
              "executor": opts.executor,
              # no graph node reads its clock (every stamp is k h): see commands.node_command
              "use_sim_time": "false", "clock_mode": opts.clock,
              "wall_inputs": opts.wall_inputs}
    if opts.controller_module:
        common["controller_module"] = sc.controller["module"]
    if opts.params:
        common["param_files"] = json.dumps(list(opts.params))
    files = default_param_files(opts.scenario, opts.params)
    entities: list[Node | Recorder] = []
    for spec in nodes_for(sc):
        if spec.name not in part.local:
            continue
        p = dict(common)
        if spec.name == "relay_master":  # node-qualified: wins over the files' node block
            p["relay_master:dead_time"] = float(sc.master.dead_time)
        if spec.name == "clock":
            p["stride"] = opts.clock_stride
            if opts.recorded:
                p["ack_topics"] = [RECORDER_ACK]
        entities.append(Node(name=spec.name, module=OWN_NODES + spec.module, parameters=p,
                             param_files=files))
    if part.recorder:
        entities.append(Recorder(bag=str(opts.bag), force=opts.force,
                                 compression=opts.compression))
    return LaunchDescription(entities)
