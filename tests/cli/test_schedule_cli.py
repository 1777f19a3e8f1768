"""``ros-fdsmc simulate --schedule``: CSV and YAML, by sample or time; one-line errors, exit 2."""

import json
import subprocess
import sys

import numpy as np
import pytest


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ros_fdsmc", *args], capture_output=True,
                          text=True, timeout=120, cwd=cwd)


def test_csv_by_sample_equals_yaml_by_time(tmp_path):
    """The same two changes as k (CSV) and as t = k h (YAML) give the same run, == 0.0
    (reference: the in-process simulate with that Schedule), and --json lists them."""
    from ros_fdsmc.sim import build_scenario, simulate
    from ros_fdsmc.sim.schedule import Change, Schedule

    (tmp_path / "s.csv").write_text("k,param,value\n250,lam,0.3\n100,K_p,45.0\n")
    (tmp_path / "s.yaml").write_text("changes:\n  - {t: 0.25, param: lam, value: 0.3}\n"
                                     "  - {t: 0.1, param: K_p, value: 45}\n")
    outs = []
    for f in ("s.csv", "s.yaml"):
        r = cli("simulate", "--duration", "0.5", "--schedule", str(tmp_path / f), "--json",
                "--quiet", "--out", str(tmp_path / f"{f}.npz"))
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["param_changes"] == [[100, "K_p", 45.0], [250, "lam", 0.3]]
        outs.append(np.load(tmp_path / f"{f}.npz"))
    sc = build_scenario("sync-nominal", duration=0.5,
                        controller={"type": "fdsmc", "delay_placement": "through-relay"})
    ref = simulate(sc, schedule=Schedule((Change(100, "K_p", 45.0), Change(250, "lam", 0.3))))
    for z in outs:
        assert np.abs(z["slave_theta2"] - ref.slave.theta[:, 1]).max() == 0.0


@pytest.mark.parametrize(("text", "name", "needle"), [
    ("k,param,value\n10,lam,1.5\n", "a.csv", "`lam` = 1.5"),
    ("k,param,value\n10,zeta,1\n", "b.csv", "`zeta` cannot change"),
    ("k,param,value\n99999,lam,0.2\n", "c.csv", "`k` = 99999; allowed: 0 .. 500"),
    ("t,param,value\n0.0005,lam,0.2\n", "d.csv", "`t` = 0.0005 s must be a whole number"),
    ("when,param,value\n1,lam,0.2\n", "e.csv", "allowed: k,param,value or t,param,value"),
    ("changes: 3\n", "f.yaml", "expected a list `changes:`"),
    ("- {k: 1, t: 0.1, param: lam, value: 0.2}\n", "g.yaml", "exactly one of `k`"),
])
def test_bad_schedule_one_line_exit_2(tmp_path, text, name, needle):
    """Each malformed schedule: status 2, one stderr line naming the file and the problem."""
    (tmp_path / name).write_text(text)
    r = cli("simulate", "--duration", "0.5", "--schedule", str(tmp_path / name), "--quiet")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and name in lines[0], r.stderr
