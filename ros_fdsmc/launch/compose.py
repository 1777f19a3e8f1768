"""Composition of a run: which graph nodes share a container process (no rclpy).

``GraphOptions.compose``:

``none``
    One process per node.
``sides``
    One container for the master side (``clock, master, relay_master, master_pd``) and one
    for the slave side (``slave, relay_slave, controller``).
``all``
    One container for every graph node.

The recorder always runs in a process of its own (docs/measurements.md: on two cores
its bag writes run beside the graph's steps instead of between them). A split run
(``--only``) composes its own nodes only; a group of one node runs as a plain node process.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ros_fdsmc.launch.commands import node_command
from ros_fdsmc.launch.options import GraphOptions
from ros_fdsmc.protocol.topology import NodeSpec
from ros_fdsmc.sim.scenario import Scenario

#: The choices of ``--compose``.
COMPOSE_MODES = ("none", "sides", "all")
#: Containers of ``sides``: process name -> its nodes.
SIDES = {"master_side": ("clock", "master", "relay_master", "master_pd"),
         "slave_side": ("slave", "relay_slave", "controller")}
#: Process name of the ``all`` container.
ALL = "graph"


def groups(mode: str, specs: list[NodeSpec]) -> dict[str, list[NodeSpec]]:
    """Process name -> the nodes it runs (scenario order), for composition ``mode``."""
    if mode == "none":
        return {s.name: [s] for s in specs}
    plan = {ALL: tuple(s.name for s in specs)} if mode == "all" else SIDES
    out = {}
    for proc, names in plan.items():
        members = [s for s in specs if s.name in names]
        if len(members) == 1:
            out[members[0].name] = members
        elif members:
            out[proc] = members
    return out


def container_command(proc: str, members: list[NodeSpec], opts: GraphOptions, sc: Scenario,
                      workdir: Path) -> list[str]:
    """The command line of container ``proc`` running ``members``; each node's own ROS
    arguments (those of :func:`node_command`) go to ``<workdir>/<proc>_nodes.json``."""
    args = {}
    for spec in members:
        cmd = node_command(spec, opts, sc, workdir)
        args[spec.name] = cmd[cmd.index("--ros-args") + 1:]
    path = workdir / f"{proc}_nodes.json"
    path.write_text(json.dumps(args, indent=1))
    return [sys.executable, "-m", "ros_fdsmc.nodes.container",
            "--nodes", ",".join(f"{s.name}={s.module}" for s in members),
            "--node-args", str(path), "--status", str(workdir / f"{proc}_status.json")]


def process_commands(opts: GraphOptions, sc: Scenario, specs: list[NodeSpec], workdir: Path
                     ) -> tuple[list[tuple[str, list[str]]], dict[str, tuple[str, ...]]]:
    """``(process name, command)`` of the graph nodes ``specs`` composed as ``opts.compose``,
    and the containers' members (process name -> node names)."""
    commands, members = [], {}
    for proc, nodes in groups(opts.compose, specs).items():
        if len(nodes) == 1 and proc == nodes[0].name:
            commands.append((proc, node_command(nodes[0], opts, sc, workdir)))
        else:
            commands.append((proc, container_command(proc, nodes, opts, sc, workdir)))
            members[proc] = tuple(s.name for s in nodes)
    return commands, members
