"""Run the node graph: its nodes in processes or containers, supervised until the run is complete.

No rclpy here: the launcher only starts ``python -m ros_fdsmc.nodes.<module> --ros-args ...``
processes (:mod:`ros_fdsmc.launch.commands`) or containers of several nodes
(``python -m ros_fdsmc.nodes.container``, :mod:`ros_fdsmc.launch.compose`), watches them
(:mod:`ros_fdsmc.launch.supervise`) and assembles their records
(:mod:`ros_fdsmc.launch.outcome`). Every process gets
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (unless the options say otherwise) and the run's
own ``ROS_DOMAIN_ID`` (:mod:`ros_fdsmc.launch.domain`).

A split part (``docs/multihost.md``) also starts the peer probe (``python -m
ros_fdsmc.nodes.probe``), which waits for the other parts' nodes by name and, in a part
without the clock node, follows ``/clock`` so that the part knows the run's progress and end.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from ros_fdsmc.errors import GraphError
from ros_fdsmc.launch.commands import (
    check_bag_path,
    dds_env,
    probe_command,
    recorder_command,
    recorder_parameters,
    recorder_params_file,
)
from ros_fdsmc.launch.completeness import finish_recording
from ros_fdsmc.launch.compose import ALL, process_commands
from ros_fdsmc.launch.description import LaunchDescription, graph_description
from ros_fdsmc.launch.domain import allocate_domain
from ros_fdsmc.launch.external import (
    EXTERNAL_PROBE,
    graph_options,
    label_run_config,
    wait_for_external,
)
from ros_fdsmc.launch.external import probe_command as external_probe_command
from ros_fdsmc.launch.liveliness import WATCH, watch_command
from ros_fdsmc.launch.options import GraphOptions, Part, plan_part
from ros_fdsmc.launch.outcome import GraphRun, collect
from ros_fdsmc.launch.supervise import PROBE, start, stop, supervise
from ros_fdsmc.protocol.rejections import untrusted
from ros_fdsmc.protocol.status import read_status
from ros_fdsmc.protocol.topology import RECORDER, nodes_for

#: Status files a previous run in the same ``log_dir`` may have left.
STALE_STATUS = ("progress", "peers.json", "recorder_status.json", "abort.json", "watch.error",
                "external.json", "agreed.json")


def run_graph(opts: GraphOptions, progress: Callable[[int, int], None] | None = None
              ) -> GraphRun:
    """Start this part's nodes (all, unless ``opts.only``), wait until they finished, stop all
    on failure; return the run (:func:`run_description` of :func:`graph_description`).

    Raises
    ------
    ParameterError
        ``opts.only`` does not fit the scenario (before anything starts).
    PeersMissingError
        A split part's peers did not appear within ``opts.peer_timeout`` s.
    NodeDiedError
        A node exited non-zero (the others are stopped first).
    GraphError
        The graph made no progress for ``opts.stall_timeout`` s, or a node received two
        different samples of one index (a forged sample may have been used).
    """
    return run_description(graph_description(opts), opts, progress)


def run_description(desc: LaunchDescription, opts: GraphOptions,
                    progress: Callable[[int, int], None] | None = None) -> GraphRun:
    """Start the processes of ``desc`` and supervise them as :func:`run_graph` does.

    ``opts`` gives the run (scenario, duration, timeouts, domain, ``external``, ``only``);
    ``desc`` what is started: its :class:`Recorder` sets the bag, a node of another executable
    in place of one of the graph's is supervised like it but writes no record (the run's
    trajectories are then in the bag; :attr:`GraphRun.result` is None).
    """
    opts = graph_options(opts)
    rec = desc.recorder
    opts = replace(opts, bag=rec.bag if rec else None, force=rec.force if rec else opts.force,
                   compression=rec.compression if rec else opts.compression)
    sc = opts.build_scenario()
    planned = plan_part(opts, sc)
    own = tuple(n.name for n in desc.nodes if n.own)
    part = Part(local=tuple(n for n in planned.local if n in own), remote=planned.remote,
                recorder=rec is not None)
    check_bag_path(opts)
    lock = allocate_domain(opts.domain_id)
    workdir = Path(opts.log_dir) if opts.log_dir else Path(tempfile.mkdtemp(prefix="ros_fdsmc_"))
    workdir.mkdir(parents=True, exist_ok=True)
    for stale in STALE_STATUS:
        (workdir / stale).unlink(missing_ok=True)
    for node in part.local:  # an earlier run's records would read as this run's completion
        (workdir / f"{node}.npz").unlink(missing_ok=True)
    commands, members = desc.node_commands(workdir), {}
    if commands == graph_description(opts, sc).node_commands(workdir):
        # the graph's own description, unchanged: its nodes composed as opts.compose says
        commands, members = process_commands(
            opts, sc, [spec for spec in nodes_for(sc) if spec.name in part.local], workdir)
    env = dds_env(opts, lock.domain_id)
    procs = {}
    ok = False
    try:
        labels = {}
        if opts.external:  # they must be there first: the run config names them
            procs = start([(EXTERNAL_PROBE, external_probe_command(opts, workdir))], env,
                          workdir)
            labels = wait_for_external(procs[EXTERNAL_PROBE], opts, workdir, lock.domain_id)
        if part.recorder:  # first, so that it imports while the nodes do; the ack gates it
            params = recorder_parameters(sc, opts, Path(opts.bag).absolute(),
                                         status_path=str(workdir / "recorder_status.json"))
            if opts.external:
                params = label_run_config(params, opts, labels)
            if opts.recorder_in_container and ALL in members:  # on the graph's executor
                path = str(recorder_params_file(params, workdir))
                commands = [(proc, [*cmd, "--recorder", path] if proc == ALL else cmd)
                            for proc, cmd in commands]
                members[ALL] = (*members[ALL], RECORDER)
            else:
                commands.insert(0, (RECORDER, recorder_command(params, workdir)))
        if part.split:
            commands.insert(0, (PROBE, probe_command(part, sc, workdir)))
            commands.insert(0, (WATCH, watch_command(part, opts, sc, workdir)))
        procs = start(commands, env, workdir, members)
        supervise(procs, sc.n_steps, workdir, opts, progress,
                  domain_id=lock.domain_id, remote=list(part.remote), members=members)
        run = collect(sc, workdir, list(part.local), lock.domain_id)
        if part.recorder:
            run.bag = Path(opts.bag)
            run.bag_counts = finish_recording(procs, sc, workdir, opts.stall_timeout, part,
                                             wall=opts.clock == "wall")
            status = read_status(workdir / "recorder_status.json", {})
            if isinstance(status, dict) and status.get("rejections"):
                run.rejections[RECORDER] = status["rejections"]
        if (why := untrusted(run.rejections)) is not None:
            raise GraphError(why)
        ok = True
        return run
    finally:
        stop(procs)
        lock.release()
        if ok and not opts.log_dir:
            shutil.rmtree(workdir, ignore_errors=True)
