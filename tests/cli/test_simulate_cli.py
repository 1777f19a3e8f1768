"""``ros-fdsmc simulate``: output, metrics and one-line errors with exit status 2."""

import json
import subprocess
import sys

import pytest


def cli(*args):
    return subprocess.run([sys.executable, "-m", "ros_fdsmc", *args], capture_output=True,
                          text=True, timeout=120)


def test_json_metrics_and_csv(tmp_path):
    """--json prints one object; --out writes the CSV with the documented header."""
    out = tmp_path / "r.csv"
    r = cli("simulate", "--scenario", "sync-nominal", "--controller", "pd", "--duration", "6",
            "--out", str(out), "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert set(m["rmse"]) == {"0.1-6", "5-6"}
    assert m["rmse"]["0.1-6"]["link2"] > 0
    assert out.read_text().startswith("t,master_theta1,master_theta2,master_dtheta1")


@pytest.mark.parametrize("args,needle", [
    (["--duration", "-1"], "`duration` = -1.0 must be a finite number > 0"),
    (["--duration", "nan"], "`duration` = nan must be a finite number"),
    (["--scenario", "chaos", "--L", "0.0155"], "`L` = 0.0155 s must be a whole number"),
    (["--params", "/no/such/file.yaml"], "parameter file '/no/such/file.yaml' does not exist"),
    (["--out", "x.txt", "--duration", "0.01"], "must end in .csv or .npz"),
])
def test_bad_input_exits_2_with_one_line(args, needle):
    """User errors: exit 2, one line on stderr naming the parameter, no traceback."""
    r = cli("simulate", "--quiet", *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
