"""``ros-fdsmc run --delay-*``: the same flags as ``simulate``, checked before any
process starts."""

import subprocess
import sys

import pytest

from ros_fdsmc.cli import build_parser
from ros_fdsmc.cli.common import DELAY_FLAGS


def _sub(name):
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return sub.choices[name]


def _delay_actions(parser):
    return {a.dest: (a.option_strings, a.default, a.type, a.choices, a.help, a.metavar)
            for a in parser._actions if a.dest in DELAY_FLAGS}


def test_run_and_simulate_share_the_delay_flags():
    """Same names, defaults, types, choices and help (one definition, cli/common.py)."""
    run, sim = _delay_actions(_sub("run")), _delay_actions(_sub("simulate"))
    assert set(run) == set(DELAY_FLAGS) and run == sim
    assert run["delay_model"][3] == ("fixed", "uniform", "trace")


def test_flags_reach_the_graph_options():
    """The parsed flags become GraphOptions.delay (None = from the files) and the scenario."""
    from ros_fdsmc.launch import GraphOptions

    args = build_parser().parse_args(["run", "--delay-model", "uniform", "--delay-min", "0.01",
                                      "--delay-max", "0.02", "--delay-loss", "0.05"])
    opts = GraphOptions(delay=tuple((k, getattr(args, k)) for k in DELAY_FLAGS))
    assert dict(opts.delay) == {"delay_model": "uniform", "delay_min": 0.01,
                                "delay_max": 0.02, "delay_loss": 0.05}
    m = opts.build_scenario().slave_delay
    assert (m.kind, m.d_min, m.d_max, m.loss) == ("uniform", 10, 20, 0.05)


@pytest.mark.parametrize("args,needle", [
    (["--delay-model", "uniform", "--delay-min", "0.02", "--delay-max", "0.01"],
     "`relay_slave.delay_min` = 0.02 s must be <= `relay_slave.delay_max` = 0.01 s"),
    (["--delay-model", "uniform", "--delay-min", "0.0105", "--delay-max", "0.02"],
     "`relay_slave.delay_min` = 0.0105 s must be a whole number"),
    (["--delay-loss", "1.0"], "`relay_slave.delay_loss` = 1.0 must be a probability in [0, 1)"),
    (["--delay-model", "trace"], "`relay_slave.delay_trace` is required"),
    (["--delay-model", "trace", "--delay-trace", "/no/such.csv"], "cannot read"),
    (["--recorder-in-container", "--compose", "sides"],
     "`--recorder-in-container` needs `--compose all`"),
])
def test_bad_delay_flags_exit_2_before_anything_starts(args, needle, tmp_path):
    """Exit 2, one line naming the parameter; no log dir, no bag: nothing was started."""
    r = subprocess.run([sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration",
                        "0.05", "--log-dir", str(tmp_path / "logs"), "--bag",
                        str(tmp_path / "bag"), *args],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert not any(tmp_path.iterdir())
