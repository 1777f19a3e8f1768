"""The ``ros-fdsmc`` command line.

Each sub-command lives in its own module of this package, which defines
``add_parser(subparsers)``; that function registers the sub-command and sets ``func`` to a
callable taking the parsed namespace and returning an exit status.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading

from ros_fdsmc.errors import FdsmcError

#: Sub-command modules, in the order ``--help`` lists them. A module that fails to import
#: (e.g. one that needs rclpy on a machine without it) is skipped with a note in ``--help``.
COMMAND_MODULES = (
    "simulate",
    "run",
    "play",
    "record",
    "bag",
    "analyze",
    "reproduce",
    "bifurcation",
    "lyapunov",
    "atlas",
    "bench",
)


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level parser with every available sub-command."""
    parser = argparse.ArgumentParser(
        prog="ros-fdsmc",
        description=(
            "Fractional dynamic sliding mode control (FDSMC) of delay-chaotic two-link "
            "pneumatic robots: reference simulation, ROS 2 node graph, bags and analysis."
        ),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"ros_fdsmc.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"ros_fdsmc.cli.{name}":
                continue  # not built yet
            raise
        module.add_parser(sub)
    return parser


def _interruptible() -> None:
    """Make SIGINT raise KeyboardInterrupt even if this process inherited it ignored.

    A command started in the background by a non-interactive shell (``cmd &`` in a script, a
    CI step) inherits SIGINT ignored, and Python then leaves it so: ``kill -INT`` would be
    silently dropped, against what every command documents (Ctrl-C / SIGINT stops, the bag is
    closed). The commands' children are exec'd with the default disposition again.
    """
    if threading.current_thread() is threading.main_thread():
        if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
            signal.signal(signal.SIGINT, signal.default_int_handler)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros-fdsmc``; returns the exit status."""
    _interruptible()
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except FdsmcError as exc:
        print(f"ros-fdsmc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ros-fdsmc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
