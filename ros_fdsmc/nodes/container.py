"""A node container: several graph nodes in one process, on one executor.

rclpy has no composition API (https://github.com/ros2/rclpy/issues/575);
this is the Python counterpart of rclcpp's
component container for this graph. The nodes stay separate :class:`rclpy.node.Node` objects,
each with its own name, parameters and topics (an external ``get_node_names()`` lists them as
if they ran in processes of their own); they share one context and one executor, so the
messages between them skip the process wake-ups (DDS still carries them, intra-process)::

    python -m ros_fdsmc.nodes.container --nodes clock=clock,master=robot_sim \\
        [--node-args ARGS.json] [--status STATUS.json] [--ros-args GLOBAL_ARGS...]

With ``--recorder PARAMS.yaml`` the container also runs the bag recorder
(:class:`~ros_fdsmc.nodes.recorder.Recorder`, node ``recorder``, its parameters from that file)
on the same executor: when every node has finished, it spins on until the recorder has written
every message the nodes published, closes the bag, writes the recorder's status and exits.

``--nodes`` lists ``name=module`` (a module of :data:`NODE_CLASSES`); ``ARGS.json`` maps a
node name to its own ``--ros-args`` list (parameter files, ``-p`` values), as the node's
process would have had them; the arguments after ``--ros-args`` apply to every node. The
container exits 0 when every node has finished its part of the run (each node writes its
record as in its own process). A node refused at start-up (invalid parameter: exit 2) or
failing in a callback (exit 1) is named in the log and in ``STATUS.json``
(``{"failed": name, "status": code, "error": text}``), which the launcher reports.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ros_fdsmc.nodes.graph_node import GraphNode

#: ``module`` -> ``"module:Class"`` of the graph's node classes (imported only when used:
#: a master-side container never imports the controller's numerics).
NODE_CLASSES = {
    "clock": "ros_fdsmc.nodes.clock:ClockNode",
    "robot_sim": "ros_fdsmc.nodes.robot_sim:RobotSimNode",
    "relay": "ros_fdsmc.nodes.relay:DelayRelayNode",
    "master_pd": "ros_fdsmc.nodes.master_pd:MasterPDNode",
    "controller": "ros_fdsmc.nodes.controller:SlaveControllerNode",
}
#: Exit status of a container one of whose nodes failed in a callback.
EXIT_NODE_FAILED = 1
#: Wall seconds without a newly recorded message after which the drain gives up.
DRAIN_STALL_S = 30.0


def node_class(module: str) -> type[GraphNode]:
    """The node class of ``ros_fdsmc.nodes.<module>`` (:data:`NODE_CLASSES`)."""
    mod, _, cls = NODE_CLASSES[module].partition(":")
    return getattr(importlib.import_module(mod), cls)


def parse_nodes(text: str) -> list[tuple[str, str]]:
    """``"clock=clock,master=robot_sim"`` -> ``[(name, module), ...]``.

    Raises
    ------
    ParameterError
        An entry is not ``name=module`` with a module of :data:`NODE_CLASSES`, or a name repeats.
    """
    from ros_fdsmc.errors import ParameterError

    out: list[tuple[str, str]] = []
    for entry in text.split(","):
        name, sep, module = entry.strip().partition("=")
        if not sep or not name or module not in NODE_CLASSES:
            raise ParameterError(f"`--nodes` entry {entry!r}; allowed: NAME=MODULE with MODULE "
                                 f"one of {', '.join(NODE_CLASSES)}")
        if name in dict(out):
            raise ParameterError(f"`--nodes` names {name!r} twice")
        out.append((name, module))
    return out


def failing_node(exc: BaseException, nodes: dict[str, GraphNode]) -> str | None:
    """The name of the node whose callback raised ``exc`` (from the traceback's frames)."""
    own = {id(n): name for name, n in nodes.items()}
    tb = exc.__traceback__
    found = None
    while tb is not None:
        obj = tb.tb_frame.f_locals.get("self")
        if id(obj) in own:
            found = own[id(obj)]
        tb = tb.tb_next
    return found


class _NodeFailedError(Exception):
    def __init__(self, node: str, status: int, error: str) -> None:
        super().__init__(f"node {node!r}: {error}")
        self.node, self.status, self.error = node, status, error


def _create(specs: list[tuple[str, str]], node_args: dict[str, list[str]]
            ) -> dict[str, GraphNode]:
    """Create the nodes in order (each with its own ``cli_args``); name the one refused."""
    from ros_fdsmc.nodes.graph_node import PARAMETER_EXCEPTIONS

    nodes: dict[str, GraphNode] = {}
    for name, module in specs:
        args = ["--ros-args", "-r", f"__node:={name}", *node_args.get(name, [])]
        args = [a for a in args if a != "--ros-args"]
        try:
            nodes[name] = node_class(module)(name, cli_args=["--ros-args", *args])
        except PARAMETER_EXCEPTIONS as exc:
            for node in nodes.values():
                node.destroy_node()
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise _NodeFailedError(name, 2, f"invalid parameter: {msg}") from None
    return nodes


def _expected_counts(nodes: dict[str, GraphNode]) -> dict[str, tuple[int, list[str]]]:
    """Per node, the messages it published and its topics; the controller's live gain
    changes as :data:`~ros_fdsmc.protocol.topology.PARAM_CHANGES` (the launcher's expectation,
    :func:`ros_fdsmc.launch.completeness.finish_recording`, from the live nodes)."""
    from ros_fdsmc.protocol.topology import PARAM_CHANGES, event_topics, published_topics

    sc = next(iter(nodes.values())).scenario
    want = {name: (node.n_published, [t for t, _ in ts])
            for name, ts in published_topics(sc).items() if (node := nodes.get(name))}
    if event_topics(sc) and "controller" in nodes:
        want[PARAM_CHANGES] = (len(nodes["controller"].tuning.record()), [PARAM_CHANGES])
    return want


def _drain(recorder: Any, nodes: dict[str, GraphNode], executor: Any) -> None:
    """Spin until the recorder has every message the finished nodes published."""
    from rclpy.task import Future

    from ros_fdsmc.protocol.topology import shortfall

    expected, never = _expected_counts(nodes), Future()
    last, t_last = -1, time.monotonic()
    while short := shortfall(expected, recorder.counts):
        total = sum(recorder.counts.values())
        if total > last:
            last, t_last = total, time.monotonic()
        elif time.monotonic() - t_last > DRAIN_STALL_S:
            raise _NodeFailedError("recorder", EXIT_NODE_FAILED, "the recorder lost messages: "
                                   f"recorded/published per node {short}")
        executor.spin_until_future_complete(never, timeout_sec=0.05)


def _spin(nodes: dict[str, GraphNode], kind: str, recorder: Any = None) -> None:
    """Spin every node (and ``recorder``) on one executor until each node has finished, then
    (the recorder has everything they published and) finalize them all."""
    from rclpy.task import Future

    from ros_fdsmc.nodes.spin import make_executor

    executor = make_executor(kind)
    all_done = Future()

    def check(_fut: Future) -> None:
        if all(nd.done for nd in nodes.values()) and not all_done.done():
            all_done.set_result(True)

    if recorder is not None:
        executor.add_node(recorder)
    for node in nodes.values():
        executor.add_node(node)
        node.done_future.add_done_callback(check)
    check(all_done)
    context = next(iter(nodes.values())).context
    cpu0, t0 = time.process_time(), time.perf_counter()
    try:
        while not all_done.done() and context.ok():
            try:
                executor.spin_until_future_complete(all_done, timeout_sec=1.0)
                for node in nodes.values():  # a wall-clock tick failed (wall_scheduler.py)
                    if (err := getattr(node, "wall_error", None)) is not None:
                        raise err
            except (KeyboardInterrupt, SystemExit):
                raise
            except Exception as exc:  # a node's callback raised: name it, stop the run
                from rclpy.executors import ExternalShutdownException

                if isinstance(exc, ExternalShutdownException):
                    raise
                name = failing_node(exc, nodes) or "?"
                raise _NodeFailedError(name, EXIT_NODE_FAILED,
                               "".join(traceback.format_exception_only(exc)).strip()) from exc
        if recorder is not None and all_done.done():
            _drain(recorder, nodes, executor)
        cpu = time.process_time() - cpu0
        for node in nodes.values():
            # the container's CPU, shared evenly: the records still add up to the process's
            node.cpu_spin_s = cpu / len(nodes)
        if all_done.done():
            for node in nodes.values():
                node.finalize()
    finally:
        wall = time.perf_counter() - t0
        for node in nodes.values():
            node.report()
            node.get_logger().info(f"{node.n_published} messages published")
        print(f"container: cpu {time.process_time():.2f} s (process), wall {wall:.2f} s "
              f"(spinning), nodes {', '.join(nodes)}", file=sys.stderr, flush=True)
        executor.shutdown()


def _create_recorder(params_file: str) -> Any:
    """The recorder node of ``params_file``; a bad parameter or bag path is named."""
    from ros_fdsmc.errors import FdsmcError
    from ros_fdsmc.nodes.recorder import Recorder
    from ros_fdsmc.protocol.topology import RECORDER

    try:
        return Recorder(RECORDER, cli_args=["--ros-args", "-r", f"__node:={RECORDER}",
                                            "--params-file", params_file])
    except FdsmcError as exc:
        raise _NodeFailedError(RECORDER, 2, str(exc).splitlines()[0]) from None


def run_container(specs: list[tuple[str, str]], node_args: dict[str, list[str]],
                  ros_args: list[str], status_path: str = "", recorder_params: str = "") -> int:
    """Create, spin and finish the nodes ``specs`` (and the recorder of ``recorder_params``,
    closed in any case); return the exit status."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from ros_fdsmc.nodes.spin import EXIT_INTERRUPTED
    from ros_fdsmc.protocol.dds_profile import dds_defaults
    from ros_fdsmc.protocol.status import write_status

    dds_defaults()
    rclpy.init(args=["container", "--ros-args", *ros_args] if ros_args else None)
    nodes: dict[str, GraphNode] = {}
    recorder = None
    status = EXIT_INTERRUPTED
    try:
        if recorder_params:  # first, as the launcher starts its process first
            recorder = _create_recorder(recorder_params)
        nodes = _create(specs, node_args)
        kinds = {node.executor_kind for node in nodes.values()}
        _spin(nodes, "single" if "single" in kinds else "events", recorder)
        status = 0 if all(node.done for node in nodes.values()) else EXIT_INTERRUPTED
    except _NodeFailedError as fail:
        print(f"container: node {fail.node!r} failed: {fail.error}", file=sys.stderr,
              flush=True)
        if status_path:
            write_status(status_path, {"failed": fail.node, "status": fail.status,
                                       "error": fail.error})
        status = fail.status
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes.values():
            node.destroy_node()
        if recorder is not None:  # closes the bag, then the final counts for the launcher
            recorder.destroy_node()
            recorder.write_status()
        rclpy.try_shutdown()
    return status


def main(argv: list[str] | None = None) -> int:
    """``python -m ros_fdsmc.nodes.container``; exit status as :func:`run_container`."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i + 1:]
    p = argparse.ArgumentParser(prog="python -m ros_fdsmc.nodes.container",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--nodes", required=True, metavar="NAME=MODULE,...")
    p.add_argument("--node-args", metavar="ARGS.json",
                   help="JSON: node name -> list of that node's own ROS arguments")
    p.add_argument("--status", default="", metavar="STATUS.json",
                   help="write the failing node's name here")
    p.add_argument("--recorder", default="", metavar="PARAMS.yaml",
                   help="also run the bag recorder, with this parameter file")
    ns = p.parse_args(argv)
    from ros_fdsmc.errors import ParameterError

    try:
        specs = parse_nodes(ns.nodes)
        node_args = json.loads(Path(ns.node_args).read_text()) if ns.node_args else {}
    except (ParameterError, OSError, ValueError) as exc:
        print(f"container: error: {exc}", file=sys.stderr)
        return 2
    return run_container(specs, node_args, ros_args, ns.status, ns.recorder)


if __name__ == "__main__":  # pragma: no cover - the container process
    sys.exit(main())
