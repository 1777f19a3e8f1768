"""``ros-fdsmc run``: the ROS 2 node graph, in processes or composed containers."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from ros_fdsmc.cli.bag_options import add_compression_option, compression_of
from ros_fdsmc.cli.choices import DEFAULT_CLOCK_STRIDE, DEFAULT_COMPOSE, DEFAULT_WINDOW, RECORDER
from ros_fdsmc.cli.common import (
    DELAY_FLAGS,
    ProgressLine,
    add_delay_options,
    add_scenario_options,
    check_before_run,
    scenario_from_args,
)
from ros_fdsmc.errors import GraphError, ParameterError

#: The choices of ``--compose`` (:data:`ros_fdsmc.launch.compose.COMPOSE_MODES`).
COMPOSE_MODES = ("none", "sides", "all")
#: Exit status of ``ros-fdsmc run`` when its peers never appeared.
EXIT_NO_PEERS = 3


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``run``."""
    p = sub.add_parser(
        "run", help="run the master-slave ROS 2 node graph (processes or composed containers)",
        description="Start the node graph (robot simulators, delay relays, master PD, slave "
                    "controller, sim clock) as separate rclpy processes on a private ROS domain "
                    "with DDS kept on loopback, run --duration sim seconds in lockstep and "
                    "exit 0 when every node finished. The graph computes exactly what "
                    "`ros-fdsmc simulate` computes. Every run is recorded into a rosbag2 "
                    "(MCAP) bag, by default bags/<scenario>-<controller>-<UTC time>/ under the "
                    "current directory: every data topic, every message, with the run's "
                    "parameters. Ctrl-C / SIGTERM stops all nodes (the bag is closed). "
                    "--only splits the graph over hosts: run one part per host, same "
                    "--domain-id, with --discovery subnet or --peers (docs/multihost.md).")
    add_scenario_options(p)
    add_delay_options(p)
    p.add_argument("--domain-id", type=int, default=None, metavar="ID",
                   help="ROS_DOMAIN_ID in 0..101 (default: the first id no other ros-fdsmc run "
                        "on this machine holds)")
    bag = p.add_mutually_exclusive_group()
    bag.add_argument("--bag", metavar="DIR",
                     help="bag directory to record into (default: bags/<scenario>-"
                          "<controller>-<UTC timestamp>/ in the current directory)")
    bag.add_argument("--no-bag", action="store_true",
                     help="do not record (no recorder process; the fastest run)")
    p.add_argument("--force", action="store_true",
                   help="overwrite the bag directory if it exists (default: refuse, exit 2)")
    add_compression_option(p)
    p.add_argument("--out", metavar="FILE.csv|FILE.npz",
                   help="write the graph's trajectories in the format of `simulate --out`")
    _add_process_options(p)
    _add_wall_options(p)
    p.add_argument("--window", type=int, default=DEFAULT_WINDOW, metavar="N",
                   help="back-pressure window: samples a simulator may run ahead of /clock "
                        "(default %(default)s)")
    p.add_argument("--clock-stride", type=int, default=DEFAULT_CLOCK_STRIDE, metavar="N",
                   help="publish /clock at every N-th sample (default %(default)s); every node "
                        "receives /clock, so a larger N saves CPU (10 vs 1: about a third) at "
                        "the price of a coarser sim time and acknowledgement (N <= --window)")
    p.add_argument("--log-dir", metavar="DIR",
                   help="keep every node's log, record and pid here (default: a temporary "
                        "directory, removed after a successful run)")
    p.add_argument("--stall-timeout", type=float, default=30.0, metavar="S",
                   help="wall seconds without progress (after the peers appeared) before the "
                        "run is stopped with an error (default %(default)g)")
    hosts = p.add_argument_group("split over hosts (docs/multihost.md)")
    hosts.add_argument("--only", metavar="NODE,...",
                       help="run only these nodes here: clock, master, relay-master, master-pd, "
                            "slave, relay-slave, controller, recorder; the others run in other "
                            "parts (same --domain-id and scenario options). Without `recorder` "
                            "another part records, unless every part has --no-bag. Default: "
                            "the whole graph")
    hosts.add_argument("--discovery", choices=("localhost", "subnet"), default="localhost",
                       help="ROS_AUTOMATIC_DISCOVERY_RANGE of every node: localhost (default, "
                            "DDS on loopback; other hosts only through --peers) or subnet "
                            "(multicast discovery on the local networks)")
    hosts.add_argument("--peers", metavar="ADDR,...",
                       help="ROS_STATIC_PEERS: addresses or host names of the other parts' "
                            "hosts (unicast discovery, no multicast needed)")
    hosts.add_argument("--peer-timeout", type=float, default=60.0, metavar="S",
                       help="wall seconds to wait for the other parts' nodes; then exit 3 "
                            "naming the missing ones (default %(default)g)")
    p.add_argument("--external", action="append", default=[], metavar="NODE",
                   help="do not start graph node NODE (e.g. controller; repeatable): wait for "
                        "a node of that name on the run's ROS domain (your own, "
                        "docs/protocol.md) for at most --peer-timeout s, then run and record "
                        "as usual; the bag labels it (node name, its `controller_name` "
                        "parameter)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--json", action="store_true",
                   help="print the end-of-run summary as one JSON object (link-2 RMSE, torque "
                        "TV, diverged, messages recorded, real-time factor, bag)")
    p.set_defaults(func=run)


def _add_process_options(p: argparse.ArgumentParser) -> None:
    """``--executor``, ``--compose``, ``--recorder-in-container``: how the nodes run."""
    p.add_argument("--executor", choices=("events", "single"), default="events",
                   help="rclpy executor of every node: events = rclpy.experimental."
                        "EventsExecutor (fast), single = SingleThreadedExecutor (fallback). "
                        "Default: %(default)s")
    p.add_argument("--compose", choices=COMPOSE_MODES, default=DEFAULT_COMPOSE,
                   help="which nodes share a process (one executor, separate rclpy nodes with "
                        "their own names, parameters and topics): none = one process per "
                        "node; sides = one container for clock, master, relay-master, "
                        "master-pd and one for slave, relay-slave, controller; all = one "
                        "container. The recorder keeps a process of its own. Default: "
                        "%(default)s (the fastest here, docs/graph.md)")
    p.add_argument("--recorder-in-container", action="store_true",
                   help="with --compose all and a bag: run the recorder inside the graph's "
                        "container, on its executor: one process fewer, but slower than the "
                        "recorder's own process on a second core (docs/graph.md), and if "
                        "that process is killed by a signal the bag is left unclosed "
                        "(ros-fdsmc bag info recovers what was flushed), where a recorder "
                        "process of its own would still close it")


def _sigterm(_signum, _frame) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    """Run the graph (or this host's part of it); 0 when every node finished, 1 when a node
    died (named, log shown) or the graph stalled, 3 when the peers never appeared."""
    from ros_fdsmc.errors import NodeDiedError, PeersMissingError
    from ros_fdsmc.launch import plan_part, run_graph

    sc = scenario_from_args(args)  # validate before starting anything
    check_before_run(sc, args, args.window)
    opts = options_from_args(args)
    part = plan_part(opts, sc)
    if args.out and any(r != RECORDER for r in part.remote):
        raise ParameterError("`--out` needs every graph node in this part; keep a split "
                             "part's records with --log-dir (ros_fdsmc.launch.read_records) or "
                             "record the run (--bag)")
    progress = ProgressLine("run", sc.control_period, enabled=not args.quiet)
    previous = signal.signal(signal.SIGTERM, _sigterm)
    try:
        graph = run_graph(opts, progress=progress)
    except NodeDiedError as exc:
        print(f"ros-fdsmc run: error: {exc}", file=sys.stderr)
        print(f"--- last lines of {exc.node}'s log ---\n{exc.log_tail}", file=sys.stderr)
        return 1
    except PeersMissingError as exc:
        print(f"ros-fdsmc run: error: {exc}", file=sys.stderr)
        return EXIT_NO_PEERS
    except GraphError as exc:  # stalled (e.g. a link down for longer than --stall-timeout)
        print(f"ros-fdsmc run: error: {exc}", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, previous)
    if args.out:
        print(f"wrote {graph.result.save(args.out)}", file=sys.stderr)
    from ros_fdsmc.cli.run_summary import format_summary, run_summary

    what = (f"graph {sc.name}" + (f" (external: {', '.join(opts.external)})"
                                   if opts.external else "")
            if not part.split or opts.external else
            f"part {','.join(n.replace('_', '-') for n in part.local) or '-'} of {sc.name}")
    summary = run_summary(graph, sc, what)
    if args.json:
        import json

        print(json.dumps(summary, indent=2))
    else:
        print(format_summary(summary))
    return 0


def options_from_args(args: argparse.Namespace):
    """The :class:`~ros_fdsmc.launch.GraphOptions` of ``ros-fdsmc run``'s flags (validated;
    nothing starts): what :func:`ros_fdsmc.launch.description.graph_description` turns into
    the processes of the run."""
    from ros_fdsmc.launch import GraphOptions

    only = _split_list(args.only, "--only")
    peers = _split_list(args.peers, "--peers")
    here = {n.replace("-", "_") for n in only}
    remote_recorder = bool(only) and RECORDER not in here and not args.no_bag
    if only and RECORDER not in here and args.bag:
        raise ParameterError("`--bag` records in this part only with `recorder` in `--only`")
    if only and RECORDER in here and args.no_bag:
        raise ParameterError("`--no-bag` contradicts `recorder` in `--only`")
    records_here = not args.no_bag and (not only or RECORDER in here)
    external = tuple(getattr(args, "external", ()) or ())
    label = "external" if "controller" in {e.replace("-", "_") for e in external} else \
        ("module" if args.controller_module else args.controller)
    bag = (args.bag or default_bag(args.scenario, label)) if records_here else None
    opts = GraphOptions(scenario=args.scenario, controller=args.controller,
                        delay_placement=args.delay_placement, duration=args.duration, L=args.L,
                        params=tuple(args.params), domain_id=args.domain_id,
                        executor=args.executor, window=args.window,
                        clock_stride=args.clock_stride, stall_timeout=args.stall_timeout,
                        log_dir=args.log_dir, bag=bag, force=args.force,
                        compression=compression_of(args), only=only,
                        discovery=args.discovery, peers=peers, peer_timeout=args.peer_timeout,
                        remote_recorder=remote_recorder, external=external,
                        controller_module=args.controller_module or "", compose=args.compose,
                        recorder_in_container=args.recorder_in_container,
                        delay=tuple((k, getattr(args, k)) for k in DELAY_FLAGS),
                        clock=args.clock, wall_inputs=args.wall_inputs)
    return opts


def _add_wall_options(p: argparse.ArgumentParser) -> None:
    """``--clock`` and ``--wall-inputs`` (docs/wallclock.md)."""
    p.add_argument("--clock", choices=("lockstep", "wall"), default="lockstep",
                   help="lockstep (default): every node waits for its inputs, so the run is "
                        "a function of its parameters and equals `simulate` bit for bit. "
                        "wall: every node ticks on the wall clock at the control period and "
                        "nothing waits; the relays add their configured delay to the real "
                        "transport delay, late ticks are counted as deadline misses, and the "
                        "bag records each node's schedule, which `simulate --replay BAG` "
                        "re-runs bit for bit (docs/wallclock.md)")
    p.add_argument("--wall-inputs", choices=("reliable", "best-effort"), default="reliable",
                   help="with --clock wall: the nodes' inputs reliable (default: every sample, "
                        "in order) or best-effort (what arrives, as it arrives; use it on a "
                        "lossy link, where a reliable reader waits for every repair; the "
                        "recorder stays reliable)")


def _split_list(text: str | None, option: str) -> tuple[str, ...]:
    """``"a,b"`` -> ``("a", "b")``; an empty item is a usage error."""
    if text is None:
        return ()
    items = tuple(x.strip() for x in text.split(","))
    if not all(items):
        raise ParameterError(f"`{option}` = {text!r} must be a comma-separated list without "
                             "empty items")
    return items


def default_bag(scenario: str, controller: str, now: float | None = None) -> str:
    """``bags/<scenario>-<controller>-<UTC timestamp>`` (relative to the current directory)."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(now))
    return str(Path("bags") / f"{scenario}-{controller}-{stamp}")
