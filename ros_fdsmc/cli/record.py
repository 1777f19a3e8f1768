"""``ros-fdsmc record``: record topics of any running ROS 2 graph into a bag.

``ros-fdsmc record --all --bag DIR [--domain-id N]`` records every discovered topic (new ones
as they appear); ``ros-fdsmc record TOPIC... --bag DIR`` only the named ones. The bag has the
layout of the graph's bags (rosbag2 MCAP, ``metadata.yaml``), the publishers' QoS, stamps from
``header.stamp`` (or ``clock``) where a message carries one and the receive time otherwise
(:mod:`ros_fdsmc.nodes.discovery_recorder`). SIGINT/SIGTERM (or ``--duration``) close the bag;
the command prints per topic the messages received, written and lost, and exits 1 if any was
lost, 0 otherwise, 2 for bad input.

A VOLATILE publisher can send before the recorder's reader has matched it. Those messages
never reach the recorder, so they count neither as received nor as lost. A TRANSIENT_LOCAL
publisher's history covers them, as with ``ros2 bag record``.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from ros_fdsmc.cli.bag_options import add_compression_option, compression_of
from ros_fdsmc.errors import ParameterError

#: Exit status when a message was lost.
EXIT_LOST = 1


def add_parser(subparsers: Any) -> None:
    """Register ``record``."""
    p = subparsers.add_parser(
        "record",
        help="record topics of any running ROS 2 graph into a bag (MCAP)",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    p.add_argument("--all", action="store_true",
                   help="record every discovered topic, new ones as they appear")
    p.add_argument("--bag", required=True, metavar="DIR", help="bag directory to create")
    p.add_argument("--force", action="store_true", help="overwrite an existing bag")
    add_compression_option(p)
    p.add_argument("--domain-id", type=int, default=None, metavar="N",
                   help="ROS_DOMAIN_ID to record from, 0..101 (default: the environment's)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S wall seconds (default: until SIGINT/SIGTERM)")
    p.set_defaults(func=run)


def _check(args: argparse.Namespace) -> None:
    from ros_fdsmc.launch.options import MAX_DOMAIN_ID

    if bool(args.all) == bool(args.topics):
        raise ParameterError("give either `--all` or one or more TOPIC names, not both")
    bad = [t for t in args.topics if not t.startswith("/")]
    if bad:
        raise ParameterError(f"TOPIC {bad[0]!r}; allowed: an absolute name such as /chatter")
    if args.domain_id is not None and not 0 <= args.domain_id <= MAX_DOMAIN_ID:
        raise ParameterError(f"`--domain-id` = {args.domain_id}; allowed: 0..{MAX_DOMAIN_ID}")
    if args.duration is not None and not args.duration > 0:
        raise ParameterError(f"`--duration` = {args.duration}; allowed: > 0 (s)")


def run(args: argparse.Namespace) -> int:
    """Record until a signal (or ``--duration``); returns the exit status."""
    _check(args)
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    from ros_fdsmc.protocol.dds_profile import dds_defaults

    dds_defaults()  # the graph's Fast DDS profile
    from ros_fdsmc.nodes.discovery_recorder import record_session

    def started(node: Any) -> None:
        print(f"record: recording {'every topic' if args.all else ' '.join(args.topics)} "
              f"into {node.writer.path}", file=sys.stderr, flush=True)

    node = record_session(args.bag, args.topics or None, force=args.force,
                          compression=compression_of(args), duration=args.duration,
                          started=started)
    if node.error is not None:
        print(f"record: error: {node.error}", file=sys.stderr)
        return 1
    return _report(node)


def _report(node: Any) -> int:
    for line in node.report():
        print(f"record: {line}", file=sys.stderr)
    for name in node.missing():
        print(f"record: {name}: never published", file=sys.stderr)
    lost = node.lost_any()
    total = sum(node.counts.values())
    print(f"record: closed {node.writer.path}: {total} messages on {len(node.counts)} topics"
          + ("; MESSAGES LOST" if lost else ""), file=sys.stderr)
    return EXIT_LOST if lost else 0
