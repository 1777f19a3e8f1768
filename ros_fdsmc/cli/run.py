"""``ros-fdsmc run``: the ROS 2 node graph, every node its own process."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from ros_fdsmc.cli.common import ProgressLine, add_scenario_options, scenario_from_args


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``run``."""
    p = sub.add_parser(
        "run", help="run the master-slave ROS 2 node graph (one process per node)",
        description="Start the node graph (robot simulators, delay relays, master PD, slave "
                    "controller, sim clock) as separate rclpy processes on a private ROS domain "
                    "with DDS kept on loopback, run --duration sim seconds in lockstep and "
                    "exit 0 when every node finished. The graph computes exactly what "
                    "`ros-fdsmc simulate` computes. Every run is recorded into a rosbag2 "
                    "(MCAP) bag, by default bags/<scenario>-<controller>-<UTC time>/ under the "
                    "current directory: every data topic, every message, with the run's "
                    "parameters. Ctrl-C / SIGTERM stops all nodes (the bag is closed).")
    add_scenario_options(p)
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
    p.add_argument("--compression", choices=("zstd",), default=None,
                   help="compress the bag's MCAP chunks with zstd (default: uncompressed)")
    p.add_argument("--out", metavar="FILE.csv|FILE.npz",
                   help="write the graph's trajectories in the format of `simulate --out`")
    p.add_argument("--executor", choices=("events", "single"), default="events",
                   help="rclpy executor of every node: events = rclpy.experimental."
                        "EventsExecutor (fast), single = SingleThreadedExecutor (fallback). "
                        "Default: %(default)s")
    p.add_argument("--window", type=int, default=64, metavar="N",
                   help="back-pressure window: samples a simulator may run ahead of /clock "
                        "(default %(default)s)")
    p.add_argument("--clock-stride", type=int, default=1, metavar="N",
                   help="publish /clock every N samples (default %(default)s: every sample); "
                        "every node receives /clock, so N = 10 saves ~15 %% of the graph's CPU "
                        "at the price of a coarser sim time and acknowledgement")
    p.add_argument("--log-dir", metavar="DIR",
                   help="keep every node's log, record and pid here (default: a temporary "
                        "directory, removed after a successful run)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def _sigterm(_signum, _frame) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    """Run the graph; 0 when every node finished, 1 when a node died (named, log shown)."""
    from ros_fdsmc.nodes.launch import GraphOptions, NodeDiedError, run_graph

    sc = scenario_from_args(args)  # validate before starting anything
    bag = None if args.no_bag else (args.bag or default_bag(args.scenario, args.controller))
    opts = GraphOptions(scenario=args.scenario, controller=args.controller,
                        delay_placement=args.delay_placement, duration=args.duration, L=args.L,
                        params=tuple(args.params), domain_id=args.domain_id,
                        executor=args.executor, window=args.window,
                        clock_stride=args.clock_stride, log_dir=args.log_dir, bag=bag,
                        force=args.force, compression=args.compression or "")
    progress = ProgressLine("run", sc.control_period, enabled=not args.quiet)
    previous = signal.signal(signal.SIGTERM, _sigterm)
    try:
        graph = run_graph(opts, progress=progress)
    except NodeDiedError as exc:
        print(f"ros-fdsmc run: error: {exc}", file=sys.stderr)
        print(f"--- last lines of {exc.node}'s log ---\n{exc.log_tail}", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, previous)
    res = graph.result
    if args.out:
        print(f"wrote {res.save(args.out)}", file=sys.stderr)
    rejected = sum(graph.rejected.values())
    print(f"graph {sc.name}: {sc.duration:g} s simulated in {graph.step_wall_s:.2f} s of "
          f"stepping (real-time factor {graph.rtf:.2f}), {graph.messages} messages, "
          f"{rejected} rejected, ROS domain {graph.domain_id}")
    if graph.bag is not None:
        print(f"recorded {sum(graph.bag_counts.values())} messages on "
              f"{len(graph.bag_counts)} topics (all published) into {graph.bag}")
    return 0


def default_bag(scenario: str, controller: str, now: float | None = None) -> str:
    """``bags/<scenario>-<controller>-<UTC timestamp>`` (relative to the current directory)."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(now))
    return str(Path("bags") / f"{scenario}-{controller}-{stamp}")
