"""The ``ros-fdsmc`` command line.

Each sub-command lives in its own module of this package, which defines
``add_parser(subparsers)``; that function registers the sub-command and sets ``func`` to a
callable taking the parsed namespace and returning an exit status.

Registration is lazy: :data:`COMMANDS` holds every sub-command's one-line help, so
``ros-fdsmc --help`` imports no sub-command module, and ``ros-fdsmc COMMAND ...`` imports only
``COMMAND``'s module (the others are listed by name and help). A sub-command module keeps its
heavy imports (numpy, scipy, numba, rclpy, the atlas) inside the functions that run it.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import signal
import sys
import threading
from collections.abc import Sequence

from ros_fdsmc.errors import FdsmcError

__all__ = ["COMMANDS", "COMMAND_MODULES", "build_parser", "main"]

#: Sub-commands in the order ``--help`` lists them: name -> one-line help (the same text as the
#: module's ``add_parser`` gives; ``tests/cli/test_cli_startup.py`` checks that they agree).
COMMANDS: dict[str, str] = {
    "simulate": "run the in-process reference simulation (no ROS)",
    "run": "run the master-slave ROS 2 node graph (processes or composed containers)",
    "play": "republish a recorded bag (raw messages, /clock from the stamps)",
    "record": "record topics of any running ROS 2 graph into a bag (MCAP)",
    "bag": "inspect recorded rosbag2 (MCAP) bags",
    "param": "list, get, set or dump the parameters of any running ROS 2 node",
    "analyze": "analyse a recorded bag: metrics.json, PNG figures, report.md",
    "reproduce": "run the whole reproduction of the paper and write report.md",
    "bifurcation": "bifurcation diagram: local maxima of theta2 against dead time L",
    "lyapunov": "largest Lyapunov exponent of the robot under delayed PD",
    "atlas": "robustness atlas: maps of RMSE and divergence over uncertainty, delay, noise "
             "and gains (batched; local or Dask)",
    "bench": "measure the speed figures (one JSON object with --json)",
}
#: The sub-command modules (``ros_fdsmc.cli.<name>``), in ``--help`` order.
COMMAND_MODULES = tuple(COMMANDS)


def _command_of(argv: Sequence[str]) -> str | None:
    """The sub-command ``argv`` names (its first word; the top level has only ``-h``)."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """Return the top-level parser.

    Parameters
    ----------
    argv : sequence of str, optional
        The command line to be parsed. Only the sub-command it names is registered in full
        (its module imported); the others are listed by name and help. ``None``: every
        sub-command in full (what tests and documentation tools inspect).
    """
    parser = argparse.ArgumentParser(
        prog="ros-fdsmc",
        description=(
            "Fractional dynamic sliding mode control (FDSMC) of delay-chaotic two-link "
            "pneumatic robots: reference simulation, ROS 2 node graph, bags and analysis."
        ),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = None if argv is None else _command_of(argv)
    for name, text in COMMANDS.items():
        if argv is not None and name != wanted:
            sub.add_parser(name, help=text, add_help=False)
            continue
        try:
            module = importlib.import_module(f"ros_fdsmc.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"ros_fdsmc.cli.{name}":
                continue  # not built yet
            raise
        module.add_parser(sub)
    return parser


def _stdout_closed() -> int:
    """Stdout's reader went away (``ros-fdsmc ... | head -1``): no traceback, exit 141.

    The Python documentation's recipe (``signal`` module, *Note on SIGPIPE*): point stdout at
    ``/dev/null`` so that the interpreter's final flush cannot fail again. 141 = 128 + SIGPIPE,
    what a shell reports for a command that a closed pipe stopped.
    """
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 128 + signal.SIGPIPE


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
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    try:
        try:
            args = parser.parse_args(argv)
        finally:  # --help exits: its text must reach a closed pipe here, not at shutdown
            sys.stdout.flush()
    except BrokenPipeError:  # e.g. `ros-fdsmc --help | head -1`
        return _stdout_closed()
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        try:
            return int(args.func(args) or 0)
        finally:
            sys.stdout.flush()
    except BrokenPipeError:
        return _stdout_closed()
    except OSError as exc:
        if exc.errno != errno.EPIPE:
            raise
        return _stdout_closed()
    except FdsmcError as exc:
        print(f"ros-fdsmc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ros-fdsmc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
