"""Command lines and environment of a run's processes (no rclpy)."""

from __future__ import annotations

import dataclasses
import json
import os
import sys
from pathlib import Path

from ros_fdsmc.core.params_file import config_dir
from ros_fdsmc.errors import BagError
from ros_fdsmc.launch.options import DISCOVERY_RANGES, GraphOptions, Part
from ros_fdsmc.protocol.dds_profile import dds_defaults
from ros_fdsmc.protocol.lockstep import period_ns
from ros_fdsmc.protocol.topology import (
    APPLIED_COLUMNS,
    DIAGNOSTICS,
    PROTOCOL_VERSION,
    RECORDER,
    RECORDER_ACK,
    TORQUE_COLUMNS,
    NodeSpec,
    event_topics,
    published_topics,
    schedule_topics,
    tau_applied,
)
from ros_fdsmc.sim.scenario import Scenario


def dds_env(opts: GraphOptions, domain_id: int, base: dict[str, str] | None = None
            ) -> dict[str, str]:
    """Environment of every process of the run: domain, discovery range, static peers, the
    project's Fast DDS profile (:func:`~ros_fdsmc.protocol.dds_profile.dds_defaults`)."""
    env = dict(os.environ if base is None else base)
    for key in ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY"):
        env.pop(key, None)  # only what the options say: LOCALHOST stays loopback-only
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE=DISCOVERY_RANGES[opts.discovery],
               ROS_DOMAIN_ID=str(domain_id), RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
               PYTHONUNBUFFERED="1")
    if opts.peers:
        env["ROS_STATIC_PEERS"] = ";".join(opts.peers)
    # the project's Fast DDS profile and synchronous publication (protocol/dds_profile.py)
    dds_defaults(env)
    return env


#: File (in the run's work directory) holding the ``--delay-*`` overrides of ``relay_slave``.
DELAY_PARAMS_FILE = "delay_params.yaml"


def write_delay_params(path: str | os.PathLike, delay: dict) -> Path:
    """Write the slave relay's delay overrides as a ROS 2 parameter file (JSON is YAML).

    ``delay`` maps ``delay_model``, ``delay_min``, ... (s) to values (``None``: not set). Every
    node reads it as the last of its ``param_files``, so all build the same scenario, and
    ``relay_slave`` declares the values as its parameters.
    """
    p = Path(path)
    values = {k: v for k, v in delay.items() if v is not None}
    p.write_text(json.dumps({"relay_slave": {"ros__parameters": values}}, indent=1))
    return p


def node_command(spec: NodeSpec, opts: GraphOptions, sc: Scenario, workdir: Path) -> list[str]:
    """The command line of one node: its module, its name, parameter files and options.

    ``opts.delay`` (the ``--delay-*`` flags) is written to :data:`DELAY_PARAMS_FILE` in
    ``workdir`` and given to the node as its last parameter file.
    """
    files = [config_dir() / "params" / "default.yaml"]
    if sc.name == "sync-uncertain":
        files.append(config_dir() / "params" / "uncertain.yaml")
    user = list(opts.params)
    if opts.delay:
        user.append(str(write_delay_params(workdir / DELAY_PARAMS_FILE, dict(opts.delay))))
    files += [Path(p) for p in user]
    cmd = [sys.executable, "-m", f"ros_fdsmc.nodes.{spec.module}", "--ros-args",
           "-r", f"__node:={spec.name}"]
    for f in files:
        cmd += ["--params-file", str(f)]
    p = {"scenario": opts.scenario, "controller": opts.controller,
         "delay_placement": opts.delay_placement, "duration": repr(float(sc.duration)),
         "L": repr(-1.0 if opts.L is None else float(opts.L)), "window": str(opts.window),
         "executor": opts.executor, "record_path": str(workdir / f"{spec.name}.npz"),
         # no graph node reads its clock (every stamp is k h): no TimeSource /clock
         # subscription, one delivery less per node and /clock
         "use_sim_time": "false", "clock_mode": opts.clock,
         "wall_inputs": opts.wall_inputs}
    if opts.controller_module:
        p["controller_module"] = sc.controller["module"]  # absolute, validated
    if user:
        p["param_files"] = json.dumps(user)
    if spec.name == "relay_master":
        # Node-qualified: rclpy applies a file's node block over a plain (``/**``) ``-p``.
        p[f"{spec.name}:dead_time"] = repr(sc.master.dead_time)
    if spec.name == "clock":
        p["progress_path"] = str(workdir / "progress")
        p["stride"] = str(opts.clock_stride)
        if opts.recorded:
            p["ack_topics"] = f"['{RECORDER_ACK}']"
    for k, v in p.items():
        cmd += ["-p", f"{k}:={v}"]
    return cmd


def run_config(opts: GraphOptions, sc: Scenario) -> dict:
    """The run's full parameter set, as stored in the bag.

    :meth:`Scenario.to_dict` (what ``simulate --out`` and the analysis read) plus the keys
    ``protocol_version`` (:data:`~ros_fdsmc.protocol.topology.PROTOCOL_VERSION`) and ``graph``:
    the :class:`GraphOptions`.
    """
    return {**sc.to_dict(), "protocol_version": PROTOCOL_VERSION,
            "graph": dataclasses.asdict(opts)}


def recorder_parameters(sc: Scenario, opts: GraphOptions, bag: str | Path, *,
                        status_path: str = "") -> dict:
    """ROS parameters of the recorder of ``sc``'s graph (bag ``bag``).

    Every data topic, TRANSIENT_LOCAL (a late-matched recorder still gets the history) and
    KEEP_ALL; ``index:h_ns`` stamps for the arrays; strict stamps (only the next sample of
    each stream is written, see ``strict_stamps`` of the recorder); the acknowledgement on
    :data:`RECORDER_ACK` covers every topic but ``/clock`` (``/clock`` waits for it) every
    ``window // 8`` samples' worth of messages (so ≥ 8 acknowledgements per window).
    """
    topics = [t for ts in published_topics(sc).values() for t in ts]
    events = event_topics(sc)  # e.g. the live gain changes: recorded, not lockstep
    wall = opts.clock == "wall"
    if wall:  # what each node took when: the schedule `simulate --replay` re-runs
        events = events + schedule_topics(sc)
    h_ns = period_ns(sc.control_period)
    arrays = [n for n, t in topics + events if t.endswith("Float64MultiArray")]
    return {
        "bag": str(bag), "force": bool(opts.force), "compression": opts.compression,
        "topics": [f"{n}:{t}" for n, t in topics + events],
        "optional_topics": [n for n, _ in events],
        "stamp_policy": [f"{n}=index:{h_ns}" for n in arrays],
        # the graph's streams are 0, h, 2h, ... (/clock: 0, then newer stamps that never
        # pass this recorder's acknowledgement; kept as the latest sample only, it may skip
        # some): anything else on them (a foreign publisher's garbage, stale or future
        # samples) is dropped and counted
        "strict_stamps": [f"{n}=acked" if n == "/clock" else f"{n}={h_ns}"
                          for n, _ in topics if not wall or _consecutive_in_wall_mode(n)],
        # and only what the graph's consumers accept (shape, finite values, whole indices)
        "validate": [_validator(n, t, sc, h_ns) for n, t in topics if n != "/clock"],
        "durability": "transient_local", "queue_depth": 0,
        "ack_topic": RECORDER_ACK,
        "ack_topics": [n for n, _ in topics if n != "/clock"],
        "progress_every": max(1, opts.window // 8) * len(topics),
        "run_config": json.dumps(run_config(opts, sc), sort_keys=True, default=str),
        "status_path": status_path,
        "realtime_priority": 10 if wall else 0,
    }


def _consecutive_in_wall_mode(topic: str) -> bool:
    """Whether a stream is still ``0, h, 2h, ...`` in the wall-clock mode: the samples and
    commands are (one per tick); the applied torques (a relay releases what arrived, lost or
    reordered ones too) and ``/clock`` (not acknowledged by the recorder) are not."""
    return topic != "/clock" and not topic.endswith("/tau_applied")


def _validator(name: str, msgtype: str, sc: Scenario, h_ns: int) -> str:
    """The recorder's ``validate`` entry of a graph stream (its consumers' reader)."""
    if msgtype.endswith("JointState"):
        return f"{name}=joint_state:{h_ns}"
    if name == tau_applied("slave"):
        cols = APPLIED_COLUMNS
    elif name == DIAGNOSTICS:
        from ros_fdsmc.sim.controllers import make_controller
        cols = ("k", *make_controller(sc).diagnostic_labels)
    else:
        cols = TORQUE_COLUMNS
    return f"{name}=array:{','.join(cols)}:{h_ns}"


def recorder_params_file(params: dict, workdir: Path) -> Path:
    """``<workdir>/recorder_params.yaml`` with the recorder's ``params`` (JSON is YAML)."""
    path = workdir / "recorder_params.yaml"
    path.write_text(json.dumps({RECORDER: {"ros__parameters": params}}, indent=1))
    return path


def recorder_command(params: dict, workdir: Path) -> list[str]:
    """Command line of the recorder; ``params`` go through a parameter file."""
    return [sys.executable, "-m", "ros_fdsmc.nodes.recorder", "--ros-args",
            "-r", f"__node:={RECORDER}", "--params-file",
            str(recorder_params_file(params, workdir))]


def probe_command(part: Part, sc: Scenario, workdir: Path) -> list[str]:
    """Command line of the peer probe of ``part`` (:func:`ros_fdsmc.nodes.probe.main`)."""
    cmd = [sys.executable, "-m", "ros_fdsmc.nodes.probe", "--peers", ",".join(part.remote),
           "--status", str(workdir / "peers.json")]
    if not part.has_clock:
        h_ns = period_ns(sc.control_period)
        cmd += ["--progress", str(workdir / "progress"), "--h-ns", str(h_ns),
                "--last-ns", str(sc.n_steps * h_ns)]
    return cmd


def check_bag_path(opts: GraphOptions) -> None:
    if opts.bag and not opts.force and Path(opts.bag).exists():
        raise BagError(f"bag {opts.bag} exists already; choose another --bag or pass --force "
                       "to overwrite it")
