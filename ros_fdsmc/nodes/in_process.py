"""The whole graph in one process: every node on one executor (tests, profiling).

Same nodes, same topics, same protocol as the multi-process graph; only the transport is
intra-process DDS. Used by ``tests/nodes`` to compare the graph with the reference simulation.
"""

from __future__ import annotations

from typing import Any

from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.task import Future

from ros_fdsmc.errors import GraphError
from ros_fdsmc.nodes.container import node_class
from ros_fdsmc.nodes.graph_node import GraphNode
from ros_fdsmc.nodes.spin import make_executor
from ros_fdsmc.protocol.assemble import assemble
from ros_fdsmc.protocol.topology import nodes_for
from ros_fdsmc.sim.result import SimResult


def scenario_overrides(params: dict[str, Any]) -> list[Parameter]:
    """``{name: value}`` as ``parameter_overrides`` (``use_sim_time`` on)."""
    out = [Parameter("use_sim_time", value=True)]
    for k, v in params.items():
        ptype = Parameter.Type.STRING_ARRAY if isinstance(v, list | tuple) else None
        out.append(Parameter(k, ptype, list(v) if ptype else v) if ptype
                   else Parameter(k, value=v))
    return out


def run_in_process(params: dict[str, Any], context: Context, *, executor: str = "events",
                   timeout_s: float = 60.0,
                   node_params: dict[str, dict[str, Any]] | None = None
                   ) -> tuple[SimResult, dict[str, GraphNode]]:
    """Run the graph the scenario parameters ``params`` describe; return result and nodes.

    Parameters
    ----------
    params : dict
        Scenario parameters given to every node (``scenario``, ``duration``, ...).
    context : rclpy.context.Context
        An initialised context (a private one per test).
    executor : {'events', 'single'}
        The executor spinning all nodes.
    timeout_s : float
        Wall-clock deadline (s).
    node_params : dict, optional
        Extra parameters per node name (e.g. ``{"relay_master": {"dead_time": 0.015}}``).
    """
    nodes: dict[str, GraphNode] = {}
    ex = make_executor(executor, context)
    try:
        first = None
        for spec in _ordered(params):
            extra = dict(params)
            extra.update((node_params or {}).get(spec.name, {}))
            node = node_class(spec.module)(spec.name, context=context,
                                           parameter_overrides=scenario_overrides(extra))
            nodes[spec.name] = node
            ex.add_node(node)
            first = first or node
        all_done = Future()

        def check(_fut: Future) -> None:
            if all(nd.done for nd in nodes.values()) and not all_done.done():
                all_done.set_result(True)

        for nd in nodes.values():
            nd.done_future.add_done_callback(check)
        ex.spin_until_future_complete(all_done, timeout_sec=timeout_s)
        if not all_done.done():
            late = [nm for nm, nd in nodes.items() if not nd.done]
            raise GraphError(f"in-process graph did not finish in {timeout_s} s: {late}")
        for nd in nodes.values():
            nd.finalize()
        sc = first.scenario
        return assemble(sc, {nm: nd.record() for nm, nd in nodes.items()}), nodes
    finally:
        ex.shutdown()
        for nd in nodes.values():
            nd.destroy_node()


def _ordered(params: dict[str, Any]):
    from ros_fdsmc.sim.controllers import controller_config
    from ros_fdsmc.sim.scenario import build_scenario

    L = params.get("L", -1.0)
    sc = build_scenario(params.get("scenario", "sync-nominal"),
                        param_files=list(params.get("param_files", [])),
                        duration=params.get("duration", 20.0),
                        L=None if L < 0 else L,
                        controller=controller_config(params.get("controller", "pd"),
                                                     params.get("delay_placement",
                                                                "through-relay")))
    return nodes_for(sc)
