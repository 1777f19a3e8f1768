"""The command line starts at once: lazy sub-command registration, and a closed stdout is no
error.

References: what a process has imported is read from its ``sys.modules`` (a fresh
interpreter per check); the one-line helps of :data:`ros_fdsmc.cli.COMMANDS` are compared with
the ones the modules' ``add_parser`` register (equal strings); a pipe whose reader is closed
before the command starts makes every write fail with EPIPE (POSIX ``write(2)``), whatever the
size of the output.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from ros_fdsmc.cli import COMMANDS, build_parser

#: What ``play`` and ``record`` must not load on their way to the first publish / subscribe.
HEAVY = ("numba", "scipy.signal", "scipy.stats", "ros_fdsmc.atlas", "matplotlib", "dask")


def _loaded(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; return ``{"cli": [...], "heavy": [...]}`` loaded."""
    probe = (f"{code}\nimport json, sys\n"
             "print(json.dumps({'cli': sorted(m for m in sys.modules "
             "if m.startswith('ros_fdsmc.cli.')), "
             f"'heavy': [m for m in {HEAVY!r} if m in sys.modules]}}))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.splitlines()[-1])


def test_top_level_help_imports_no_sub_command():
    """``ros-fdsmc --help`` builds its parser without importing any sub-command module."""
    got = _loaded("from ros_fdsmc.cli import build_parser; build_parser(['--help'])")
    assert got == {"cli": [], "heavy": []}


@pytest.mark.parametrize("command", ["play", "record"])
def test_play_and_record_load_nothing_heavy(command):
    """``play``/``record``: the parser, then every module their run imports before the first
    publish / subscribe (rclpy, the bag reader, the player / recorder node), load no numba,
    scipy.signal, scipy.stats, atlas, matplotlib or dask."""
    code = (
        f"from ros_fdsmc.cli import build_parser; build_parser([{command!r}, '--help'])\n"
        "import rclpy, rclpy.signals, rclpy.task\n"
        "import ros_fdsmc.launch.options, ros_fdsmc.protocol.dds_profile, ros_fdsmc.nodes.spin\n"
        + ("import ros_fdsmc.bag.reader, ros_fdsmc.nodes.player" if command == "play" else
           "import ros_fdsmc.nodes.discovery_recorder"))
    got = _loaded(code)
    assert set(got["cli"]) <= {f"ros_fdsmc.cli.{command}", "ros_fdsmc.cli.bag_options"}
    assert got["heavy"] == []


def test_listed_help_is_the_modules_help():
    """The one-line helps ``--help`` lists without importing are those of the modules."""
    sub = next(a for a in build_parser()._actions if a.dest == "command")  # all in full
    full = {a.dest: a.help for a in sub._choices_actions}
    assert full == COMMANDS


def test_a_stub_command_still_parses_in_full():
    """``ros-fdsmc run --duration 1`` registers ``run`` in full (its options parse)."""
    args = build_parser(["run", "--duration", "1"]).parse_args(["run", "--duration", "1"])
    assert args.command == "run" and args.duration == 1.0


@pytest.mark.parametrize("argv", [["--help"], ["simulate", "--help"],
                                  ["simulate", "--duration", "0.05", "--json"]])
def test_closed_stdout_is_no_traceback(argv):
    """stdout's reader gone before the first write: no traceback; exit 141 (128 + SIGPIPE),
    or 0 for ``--help`` (argparse itself ignores a failed write of the help text)."""
    r, w = os.pipe()
    os.close(r)
    try:
        out = subprocess.run([sys.executable, "-m", "ros_fdsmc", *argv], stdout=w,
                             stderr=subprocess.PIPE, text=True, timeout=300)
    finally:
        os.close(w)
    assert "Traceback" not in out.stderr and "BrokenPipe" not in out.stderr, out.stderr
    assert out.returncode in ((0, 141) if "--help" in argv else (141,))


@pytest.mark.parametrize("command", ["simulate", "run", "bag", "param", "play", "record",
                                     "atlas", "bench"])
def test_help_loads_no_numpy(command):
    """``ros-fdsmc COMMAND --help`` for these commands loads neither numpy nor the simulation
    (their choices are literals, checked against the cores below)."""
    code = (f"from ros_fdsmc.cli import build_parser; build_parser([{command!r}, '--help'])\n"
            "import sys; assert 'numpy' not in sys.modules and 'ros_fdsmc.sim' not in "
            "sys.modules, sorted(m for m in sys.modules if m.startswith('ros_fdsmc'))")
    assert _loaded(code)["heavy"] == []


def test_literal_choices_are_the_cores():
    """:mod:`ros_fdsmc.cli.choices` equals the tuples and defaults of the cores it mirrors."""
    from ros_fdsmc.cli import choices
    from ros_fdsmc.core.delay_model import DELAY_MODELS
    from ros_fdsmc.launch.options import DEFAULT_COMPOSE
    from ros_fdsmc.protocol.topology import DEFAULT_CLOCK_STRIDE, DEFAULT_WINDOW, RECORDER
    from ros_fdsmc.sim.controllers import CONTROLLERS
    from ros_fdsmc.sim.scenario import DELAY_PLACEMENTS, SCENARIOS

    assert (choices.SCENARIOS, choices.CONTROLLERS, choices.DELAY_PLACEMENTS,
            choices.DELAY_MODELS) == (SCENARIOS, CONTROLLERS, DELAY_PLACEMENTS, DELAY_MODELS)
    from ros_fdsmc.atlas.axes import AXES
    from ros_fdsmc.atlas.spec import ATLAS_CONTROLLERS

    assert (choices.ATLAS_CONTROLLERS, choices.ATLAS_AXES) == (ATLAS_CONTROLLERS, tuple(AXES))
    assert (choices.DEFAULT_COMPOSE, choices.DEFAULT_WINDOW, choices.DEFAULT_CLOCK_STRIDE,
            choices.RECORDER) == (DEFAULT_COMPOSE, DEFAULT_WINDOW, DEFAULT_CLOCK_STRIDE,
                                  RECORDER)
