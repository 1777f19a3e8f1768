"""``ros-fdsmc param``: list, get, set or dump the parameters of any running ROS 2 node.

The same contract as ``ros2 param`` (the standard ``rcl_interfaces`` parameter services of
the node), for a machine without the ROS 2 command line::

    ros-fdsmc param list /controller
    ros-fdsmc param get /controller lam
    ros-fdsmc param set /controller lam 0.3     # VALUE typed as YAML, as ros2 param set does
    ros-fdsmc param dump /controller > controller.yaml   # a --params-file

The node is found on ``--domain-id`` (default: ``ROS_DOMAIN_ID`` of the environment), DDS on
this machine unless ``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise. A node that is not
there within ``--timeout`` is an error (exit 2); a set the node rejects exits 1 with its
reason.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from ros_fdsmc.errors import ParameterError

#: Exit status of a ``set`` the node rejected.
EXIT_REJECTED = 1


def add_parser(subparsers: Any) -> None:
    """Register ``param``."""
    p = subparsers.add_parser(
        "param",
        help="list, get, set or dump the parameters of any running ROS 2 node",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("action", choices=("list", "get", "set", "dump"), metavar="ACTION",
                   help="list | get | set | dump")
    p.add_argument("node", metavar="NODE", help="the node, e.g. /controller")
    p.add_argument("name", nargs="?", default=None, metavar="NAME",
                   help="parameter name (get, set)")
    p.add_argument("value", nargs="?", default=None, metavar="VALUE",
                   help="new value (set), YAML: 0.3, 3, true, [1.0, 2.0], text")
    p.add_argument("--domain-id", type=int, default=None, metavar="N",
                   help="ROS_DOMAIN_ID of the node, 0..101 (default: the environment's)")
    p.add_argument("--timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for the node and each answer (default %(default)s)")
    p.set_defaults(func=run)


def _check(args: argparse.Namespace) -> None:
    from ros_fdsmc.launch.options import MAX_DOMAIN_ID

    need_name = args.action in ("get", "set")
    if need_name and args.name is None:
        raise ParameterError(f"`param {args.action}` needs NAME")
    if args.action == "set" and args.value is None:
        raise ParameterError("`param set` needs NAME and VALUE")
    if not need_name and args.name is not None:
        raise ParameterError(f"`param {args.action}` takes no NAME (got {args.name!r})")
    if args.action != "set" and args.value is not None:
        raise ParameterError(f"`param {args.action}` takes no VALUE (got {args.value!r})")
    if args.domain_id is not None and not 0 <= args.domain_id <= MAX_DOMAIN_ID:
        raise ParameterError(f"`--domain-id` = {args.domain_id}; allowed: 0..{MAX_DOMAIN_ID}")
    if not args.timeout > 0:
        raise ParameterError(f"`--timeout` = {args.timeout}; allowed: > 0 (s)")


def run(args: argparse.Namespace) -> int:
    """Run ``ros-fdsmc param ACTION NODE ...``; returns the exit status."""
    _check(args)
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from ros_fdsmc.protocol.dds_profile import dds_defaults

    dds_defaults()
    from ros_fdsmc.nodes.param_client import with_param_client

    return with_param_client(args.node, args.timeout, lambda client: _act(client, args))


def _act(client: Any, args: argparse.Namespace) -> int:
    """Do ``args.action`` with ``client``; print what ``ros2 param`` prints."""
    from ros_fdsmc.nodes.param_client import TYPE_WORDS

    if args.action == "list":
        for name in client.list():
            print(f"  {name}")
    elif args.action == "get":
        kind, value = client.get([args.name])[args.name]
        print(f"{TYPE_WORDS.get(kind, 'Value')} value is: {value}")
    elif args.action == "set":
        result = client.set(args.name, args.value)
        if not result.successful:
            why = f": {result.reason}" if result.reason else ""
            print(f"Setting parameter failed{why}", file=sys.stderr)
            return EXIT_REJECTED
        print("Set parameter successful")
    else:
        import yaml

        print(yaml.safe_dump(client.dump(), sort_keys=True, default_flow_style=None), end="")
    return 0
