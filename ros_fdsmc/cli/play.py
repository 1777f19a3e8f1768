"""``ros-fdsmc play BAG``: republish a recorded bag into the ROS 2 graph.

Raw CDR bytes on the recorded QoS, ``/clock`` driven by the bag's stamps, paced by the
recorded sim time times ``--rate`` (0 = as fast as possible, still without loss: the player
waits for subscribers and for their acknowledgements). Bad input (not a bag, corrupt or
truncated beyond recovery, an unknown topic) exits with status 2 and one line.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from ros_fdsmc.errors import ParameterError

#: :data:`ros_fdsmc.nodes.player.SETTLE_S` (no rclpy import for ``--help``).
SETTLE_S = 0.3


def add_parser(subparsers: Any) -> None:
    """Register ``play``."""
    p = subparsers.add_parser(
        "play",
        help="republish a recorded bag (raw messages, /clock from the stamps)",
        description=(
            "Republish the messages of a rosbag2 (MCAP) bag as recorded: serialized bytes on "
            "the recorded QoS, in stamp order, with /clock driven from the stamps (unless the "
            "bag's own /clock is played), paced by the recorded sim time times --rate."
        ),
    )
    p.add_argument("bag", metavar="BAG", help="bag directory (or one .mcap file)")
    p.add_argument("--rate", type=float, default=1.0, metavar="R",
                   help="playback speed relative to the recorded sim time, scheduled against "
                        "a monotonic start time (default %(default)s); 0 = as fast as "
                        "possible: a RELIABLE subscriber with KEEP_ALL history, or a KEEP_LAST "
                        "depth at least the bag's message count on its topic, gets every "
                        "message; a KEEP_LAST subscriber with a shorter queue can lose "
                        "messages at full speed when it falls behind (its queue keeps only "
                        "the newest DEPTH), as with `ros2 bag play`")
    p.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="play only these topics (default: all but /run_config)")
    p.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                   help="skip the first S seconds of the bag (default %(default)s)")
    p.add_argument("--domain-id", type=int, default=None, metavar="N",
                   help="ROS_DOMAIN_ID to publish on, 0..101 (default: the environment's)")
    p.add_argument("--wait-subscribers", type=int, default=None, metavar="N",
                   help="strict form: wait until every topic has N matched subscribers "
                        "before starting; 0 = do not wait. Default: wait until the "
                        "subscribers that exist in the graph (at least one, on any of the "
                        "bag's topics) are matched and their number has been stable for "
                        f"{SETTLE_S:g} s")
    p.add_argument("--wait-timeout", type=float, default=10.0, metavar="S",
                   help="give up (exit 2) if no subscriber (or, with --wait-subscribers, "
                        "not N on every topic) is there after S wall seconds; subscribers "
                        "that exist but never match (incompatible QoS) are only warned "
                        "about (default %(default)s)")
    p.add_argument("--window", type=int, default=100, metavar="N",
                   help="messages published between two waits for the subscribers' "
                        "acknowledgements (default %(default)s)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress lines (the final summary line is still printed)")
    p.add_argument("--allow-corrupt", action="store_true",
                   help="play a bag that fails its CRC check (`bag info --verify`): only its "
                        "intact chunks, saying what was skipped (default: refuse, exit 2)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Play the bag; returns the exit status."""
    if args.domain_id is not None:
        from ros_fdsmc.launch.options import MAX_DOMAIN_ID

        if not 0 <= args.domain_id <= MAX_DOMAIN_ID:
            raise ParameterError(f"`--domain-id` = {args.domain_id}; allowed: "
                                 f"0..{MAX_DOMAIN_ID}")
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    if (args.wait_subscribers or 0) < 0 or not args.wait_timeout > 0:
        raise ParameterError(
            f"`--wait-subscribers` = {args.wait_subscribers}, `--wait-timeout` = "
            f"{args.wait_timeout}; allowed: >= 0 and > 0"
        )
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    # the graph's Fast DDS profile; publish from this thread, as the graph's nodes do
    from ros_fdsmc.protocol.dds_profile import dds_defaults

    dds_defaults()

    from ros_fdsmc.bag.reader import open_bag
    from ros_fdsmc.bag.verify import check_intact

    open_bag(args.bag)  # a BagError before rclpy starts, for the plainest failures
    skipped = check_intact(args.bag, getattr(args, "allow_corrupt", False))
    for note in skipped:
        print(f"ros-fdsmc play: warning: --allow-corrupt: {note}", file=sys.stderr)

    from ros_fdsmc.nodes.player import play_session

    return play_session(args.bag, rate=args.rate, topics=args.topics,
                        start_offset=args.start_offset, window=args.window,
                        skip_corrupt=bool(skipped), wait_subscribers=args.wait_subscribers,
                        wait_timeout=args.wait_timeout, quiet=args.quiet)
