"""``ros-fdsmc simulate``: output, metrics and one-line errors with exit status 2."""

import json
import subprocess
import sys

import pytest


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ros_fdsmc", *args], capture_output=True,
                          text=True, timeout=120, cwd=cwd)


def test_json_metrics_and_csv(tmp_path):
    """--json prints one object; --out writes the CSV with the documented header.

    Reference: ``sync_metrics(simulate(...))`` of the same scenario in this process. JSON
    writes floats with repr(), so every metric must come back equal, not approximately; the
    CSV's columns likewise (repr-formatted doubles)."""
    import csv

    import numpy as np

    from ros_fdsmc.analysis.sync_metrics import sync_metrics
    from ros_fdsmc.sim import build_scenario, simulate

    out = tmp_path / "r.csv"
    r = cli("simulate", "--scenario", "sync-nominal", "--controller", "pd", "--duration", "6",
            "--out", str(out), "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert set(m["rmse"]) == {"0.1-6", "5-6"}
    assert m["rmse"]["0.1-6"]["link2"] > 0
    assert out.read_text().startswith("t,master_theta1,master_theta2,master_dtheta1")
    ref = simulate(build_scenario("sync-nominal", duration=6.0,
                                  controller={"type": "pd", "delay_placement": "through-relay"}))
    want = sync_metrics(ref)
    for key in ("rmse", "chattering", "max_abs_error", "diverged"):
        assert m[key] == want[key], key
    with out.open() as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    cols = ref.columns()
    for name, values in cols.items():
        assert np.array_equal(body[:, header.index(name)], values), name


@pytest.mark.parametrize("extra", [
    ["--duration", "3"],  # FDSMC: diagnostics and the spectrum of a smooth torque
    ["--controller", "pd", "--scenario", "sync-uncertain", "--duration", "2",
     "--params", "DIVERGE"],  # 60 ms slave dead time: diverges, chattering null
])
def test_json_metrics_equal_sync_metrics(tmp_path, extra):
    """Reference: ``sync_metrics(simulate(sc))`` in this process for the scenario the same
    options build. ``simulate`` frees the run's arrays before the analysis and lets the
    spectrum work in its copy of the torque: every printed metric must still be equal (JSON
    floats are repr(), so equal means the same doubles), diverged runs included."""
    import argparse

    from ros_fdsmc.analysis.sync_metrics import sync_metrics
    from ros_fdsmc.cli.common import add_delay_options, add_scenario_options, scenario_from_args
    from ros_fdsmc.sim import simulate

    f = tmp_path / "diverge.yaml"
    f.write_text("relay_slave:\n  ros__parameters:\n    dead_time: 0.06\n")
    extra = [str(f) if a == "DIVERGE" else a for a in extra]
    r = cli("simulate", *extra, "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    p = argparse.ArgumentParser()
    add_scenario_options(p)
    add_delay_options(p)
    want = sync_metrics(simulate(scenario_from_args(p.parse_args(extra))))
    assert m["diverged"] == ("--params" in extra)
    for key in ("rmse", "diverged", "diverged_at_s", "chattering", "max_abs_error"):
        assert m[key] == want[key], key
    keys = list(m)
    assert keys[keys.index("rmse"):keys.index("events")] == list(want)


@pytest.mark.parametrize("args,needle", [
    (["--duration", "-1"], "`duration` = -1.0 must be a finite number > 0"),
    (["--duration", "nan"], "`duration` = nan must be a finite number"),
    (["--scenario", "chaos", "--L", "0.0155"], "`L` = 0.0155 s must be a whole number"),
    (["--params", "/no/such/file.yaml"], "parameter file '/no/such/file.yaml' does not exist"),
    (["--out", "x.txt", "--duration", "0.01"], "must end in .csv or .npz"),
])
def test_bad_input_exits_2_with_one_line(args, needle, tmp_path):
    """User errors: exit 2, one line on stderr naming the parameter, no traceback (run in
    tmp_path: nothing lands in the working directory, e.g. the `x.txt` case)."""
    r = cli("simulate", "--quiet", *args, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("args,needle", [
    (["--delay-model", "uniform", "--delay-min", "0.02", "--delay-max", "0.01"],
     "`relay_slave.delay_min` = 0.02 s must be <= `relay_slave.delay_max` = 0.01 s"),
    (["--delay-model", "uniform", "--delay-min", "0.0105", "--delay-max", "0.02"],
     "`relay_slave.delay_min` = 0.0105 s must be a whole number"),
    (["--delay-loss", "1.0"], "`relay_slave.delay_loss` = 1.0 must be a probability in [0, 1)"),
    (["--delay-loss", "-0.1"], "`relay_slave.delay_loss` = -0.1 must be a probability"),
    (["--delay-model", "trace"], "`relay_slave.delay_trace` is required"),
    (["--delay-model", "trace", "--delay-trace", "/no/such.csv"], "cannot read"),
    (["--delay-model", "fixed", "--delay-max", "0.02"], "the fixed model's delay is"),
    (["--delay-seed", "-1"], "`relay_slave.delay_seed` = -1 must be a whole number >= 0"),
])
def test_bad_delay_model_exits_2_with_one_line(args, needle):
    """Bad delay-model parameters: exit 2, one line naming the parameter."""
    r = cli("simulate", "--quiet", "--duration", "0.05", *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr


@pytest.mark.parametrize("body,needle", [
    ("delay\n0.01\n", "first line must be the header 'delay_s'"),
    ("delay_s\n0.01\nabc\n", "line 3: 'abc' is not a delay"),
    ("delay_s\n0.0105\n", "line 2"),
    ("delay_s\n-0.01\n", "must be >= 0 s"),
    ("delay_s\n", "no rows after the header"),
])
def test_malformed_trace_exits_2(tmp_path, body, needle):
    """A malformed trace file: exit 2, one line naming the file and the line."""
    f = tmp_path / "t.csv"
    f.write_text(body)
    r = cli("simulate", "--quiet", "--duration", "0.05", "--delay-model", "trace",
            "--delay-trace", str(f))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "delay_trace" in lines[0], r.stderr


def test_delay_flags_reach_the_run(tmp_path):
    """--delay-* set the slave relay's model: the JSON reports it, and a uniform run differs
    from the fixed one (seeded: two identical invocations print identical RMSEs)."""
    base = ["simulate", "--quiet", "--json", "--duration", "1", "--controller", "pd"]
    jit = ["--delay-model", "uniform", "--delay-min", "0.010", "--delay-max", "0.020",
           "--delay-loss", "0.05", "--delay-seed", "3"]
    a, b, f = (json.loads(cli(*base, *x).stdout) for x in (jit, jit, []))
    assert a["slave_delay"] == {"delay_model": "uniform", "delay_min": 0.01, "delay_max": 0.02,
                                "delay_loss": 0.05, "delay_seed": 3, "delay_trace": ""}
    assert a["rmse"] == b["rmse"] and a["rmse"] != f["rmse"]
    assert f["slave_delay"]["delay_model"] == "fixed"
