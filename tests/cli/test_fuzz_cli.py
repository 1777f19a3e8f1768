"""Fuzzing the command line: any options, parameter file or delay trace ends in exit 0, or
exit 2 with exactly one line on stderr, never a traceback.

Reference: the CLI contract of the developers' guide ("bad input: one line, exit 2, naming
the parameter"). Hypothesis draws option values around and beyond their allowed ranges
(negative, zero, off-grid, NaN, huge, not numbers), YAML documents of random structure and
trace files of good and bad rows. Calls are in-process (``ros_fdsmc.cli.main``) with runs of at
most 20 control periods; ``derandomize`` keeps CI reproducible and the example counts keep the
module under a minute on a loaded machine.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from ros_fdsmc.cli import main  # noqa: E402

FUZZ = settings(max_examples=25, deadline=30_000, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])

NUMBERS = st.one_of(
    st.sampled_from(["-1", "0", "nan", "inf", "-inf", "1e9", "1e-12", "abc", "", "0.0105",
                     "1e308", "0x10"]),
    st.floats(min_value=-0.05, max_value=0.05).map(repr),
)
DURATIONS = st.one_of(st.sampled_from(["0.001", "0.005", "0.02", "-1", "0", "nan", "inf",
                                       "1e9", "0.0005", "x"]),
                      st.floats(min_value=0.0, max_value=0.02).map(repr))


def check(argv: list[str]) -> None:
    """``main(argv)`` returns 0, or 2 with one stderr line that is not a traceback."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: usage line(s) + one error line, status 2
            code = exc.code
            assert code == 2 and err.getvalue().strip().splitlines()[-1].startswith(
                "ros-fdsmc"), err.getvalue()
            return
    lines = err.getvalue().strip().splitlines()
    assert code in (0, 2), (argv, code, err.getvalue())
    if code == 2:
        assert len(lines) == 1 and "error:" in lines[0], (argv, lines)
    assert "Traceback" not in err.getvalue(), (argv, err.getvalue())


def mostly(valid, hostile):
    """A valid value 3 times in 4, else a hostile one (so most runs get past the parser)."""
    return st.one_of(valid, valid, valid, hostile)


@st.composite
def simulate_options(draw) -> list[str]:
    argv = ["simulate", "--quiet", "--duration",
            draw(mostly(st.sampled_from(["0.005", "0.01", "0.02"]), DURATIONS))]
    if draw(st.booleans()):
        argv += ["--scenario", draw(st.sampled_from(["chaos", "sync-nominal",
                                                     "sync-uncertain"]))]
    if draw(st.booleans()):
        argv += ["--controller", draw(st.sampled_from(["pd", "fdsmc", "smc"]))]
    delays = st.sampled_from(["0.005", "0.01", "0.015", "0.02"])
    for flag, valid in (("--L", delays), ("--delay-min", delays), ("--delay-max", delays),
                        ("--delay-loss", st.sampled_from(["0", "0.1", "0.5"]))):
        if draw(st.integers(0, 2)) == 0:
            argv += [flag, draw(mostly(valid, NUMBERS))]
    if draw(st.booleans()):
        argv += ["--delay-model", draw(st.sampled_from(["fixed", "uniform", "trace"]))]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--delay-seed", draw(st.sampled_from(["-1", "0", "3", "1.5", "x"]))]
    if draw(st.integers(0, 2)) == 0:
        argv += ["--out", draw(st.sampled_from(["/nonexistent/dir/x.csv", "x.txt",
                                                "{tmp}/r.csv", "{tmp}/r.npz", "{tmp}"]))]
    if draw(st.integers(0, 4)) == 0:
        argv += ["--loop", "continuous"]
    if draw(st.booleans()):
        argv += ["--json"]
    return argv


@settings(FUZZ, max_examples=40)
@given(simulate_options())
def test_simulate_options(argv):
    """Random simulate options (values in and out of range) never give a traceback."""
    with tempfile.TemporaryDirectory() as tmp:
        check([a.replace("{tmp}", tmp) for a in argv])


SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10, 10**10),
                    st.floats(allow_nan=True, allow_infinity=True),
                    st.text(max_size=8), st.sampled_from([0.001, 0.015, -1.0, 1e9]))
PARAMS = {
    "master": ["control_period", "substeps", "reference_amplitude", "reference_omega",
               "preset", "m1", "l1"],
    "slave": ["substeps", "preset", "m2", "I1"],
    "relay_slave": ["dead_time", "delay_model", "delay_min", "delay_max", "delay_loss",
                    "delay_seed", "delay_trace"],
    "relay_master": ["dead_time"],
    "master_pd": ["K_p", "K_d"],
    "controller": ["lam", "K_s", "phi", "alpha"],
}


@st.composite
def param_files(draw) -> str:
    if draw(st.integers(0, 5)) == 0:  # not a parameter file at all
        return draw(st.sampled_from(["", "[1, 2", "- a\n- b\n", "x: 1\n", "a: {b: 1}\n",
                                     "\t:\n", "master: {ros__parameters: 3}\n"]))
    import yaml

    doc = {}
    for node in draw(st.lists(st.sampled_from(sorted(PARAMS)), min_size=1, max_size=3,
                              unique=True)):
        keys = draw(st.lists(st.sampled_from(PARAMS[node]), min_size=1, max_size=3,
                             unique=True))
        doc[node] = {"ros__parameters": {k: draw(SCALARS) for k in keys}}
    return yaml.safe_dump(doc)


@FUZZ
@given(param_files(), st.sampled_from(["sync-nominal", "chaos"]))
def test_parameter_files(text, scenario):
    """Random parameter files merged over the defaults never give a traceback."""
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "p.yaml"
        f.write_text(text)
        check(["simulate", "--quiet", "--scenario", scenario, "--duration", "0.01",
               "--params", str(f)])


ROWS = st.one_of(st.sampled_from(["0.01", "0.015", "lost", "", "nan", "NaN", "-0.01", "abc",
                                  "0.0105", "1e-2", "inf", "0.01,x", '"0.01"', "  0.02 ",
                                  "1e400"]),
                 st.text(alphabet="0123456789.e-+nalost ,", max_size=6))


@FUZZ
@given(st.sampled_from(["delay_s", "delay", "", "delay_s,x"]),
       st.lists(ROWS, max_size=30), st.sampled_from(["\n", "\r\n"]), st.booleans())
def test_delay_traces(header, rows, newline, final):
    """Random trace files (good, lost and bad rows) never give a traceback."""
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "t.csv"
        f.write_bytes((newline.join([header, *rows]) + (newline if final else "")).encode())
        check(["simulate", "--quiet", "--duration", "0.01", "--delay-model", "trace",
               "--delay-trace", str(f)])


@FUZZ
@given(st.sampled_from([["atlas", "show"], ["atlas", "--resume"]]),
       st.binary(max_size=64), st.sampled_from(["0", "-1", "x", "99999"]))
def test_atlas_directories(cmd, blob, row):
    """``atlas show`` / ``--resume`` on a directory whose atlas.json is random bytes."""
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "atlas.json").write_bytes(blob)
        argv = [*cmd, tmp, row] if cmd[1] == "show" else [*cmd, tmp, "--quiet"]
        check(argv)
