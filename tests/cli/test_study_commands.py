"""``ros-fdsmc lyapunov`` and ``ros-fdsmc reproduce --demo``: the success paths."""

import json
import math
import subprocess
import sys

import pytest


def _cli(*args: str, cwd=None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ros_fdsmc", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


@pytest.mark.slow
def test_lyapunov_cli_equals_the_library(tmp_path):
    """Reference: ``max_lyapunov_delay`` with the same settings in this process (seeded, so
    the same floats): --json prints one list with one object per L whose exponent, standard
    error and per-seed exponents are equal, per_sample = exponent × 0.05 s, and the signs are
    the chaos study's (negative at 5 ms, period 1; positive at 15 ms, chaotic). The text form
    prints one line per L. Short runs (2 s after a 1 s transient, 2 seeds, no alignment phase
    discarded, one block): values differ from the long-run ones, which the chaos-study tests
    pin."""
    from ros_fdsmc.analysis.delay_lyapunov import max_lyapunov_delay

    args = ("--L", "0.005", "0.015", "--duration", "2", "--transient", "1", "--seeds", "2",
            "--align", "0", "--blocks", "1", "--quiet")
    r = _cli("lyapunov", *args, "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert [row["L"] for row in rows] == [0.005, 0.015]
    for row in rows:
        ref = max_lyapunov_delay(row["L"], duration=2.0, transient=1.0, seeds=2, align=0.0,
                                 blocks=1)
        assert row["exponent_per_s"] == ref.exponent
        assert row["stderr_per_s"] == ref.stderr
        assert row["exponents_per_s"] == list(ref.exponents)
        assert row["per_sample"] == pytest.approx(ref.exponent * 0.05, rel=1e-15)
        assert (row["duration"], row["transient"], row["seeds"]) == (2.0, 1.0, 2)
        assert math.isfinite(row["exponent_per_s"])
    assert rows[0]["exponent_per_s"] < 0 < rows[1]["exponent_per_s"]
    text = _cli("lyapunov", *args, cwd=tmp_path)
    assert text.returncode == 0, text.stderr
    lines = text.stdout.strip().splitlines()
    assert len(lines) == 2, text.stdout
    for line, row, ms in zip(lines, rows, (5, 15), strict=True):
        assert line.startswith(f"digital L = {ms} ms: lambda = {row['exponent_per_s']:+.4f} "
                               f"+- {row['stderr_per_s']:.4f} 1/s "
                               "(tangent; 2 seeds x 1 blocks, 2 s)"
                               ), line
        assert line.endswith(f"per 0.05 s sample: {row['per_sample']:+.4f}"), line
    assert not any(tmp_path.iterdir())  # it writes nothing


@pytest.mark.slow
@pytest.mark.graph
def test_reproduce_demo_writes_the_report(tmp_path):
    """``reproduce --demo`` (about 90 s on an idle 2-core machine; minutes under load): the
    report and metrics.json hold every entry, with values checked against references:

    * the master-slave runs come from the node graph, and since the graph ≡ the reference bit
      for bit, their RMSEs equal ``sync_metrics(simulate(...))`` of the same 20 s scenario
      exactly (JSON keeps every digit of a float), nominal link 2 over 5–20 s at or below the
      paper's 7.089e-5 rad (Sec. 5);
    * Benettin's exponent is positive at L = 15 ms and negative at 5 ms (chaos study, Figs.
      2–4), and the bifurcation scan (22 values of L, 1–22 ms) finds the onset of irregular
      motion at 9–11 ms (prototype: abrupt near 9.5–10 ms, docs/paper-reading);
    * report.md prints the paper's four numbers and links only figures that exist."""
    from ros_fdsmc.analysis.sync_metrics import sync_metrics
    from ros_fdsmc.sim import build_scenario, simulate

    out = tmp_path / "out"
    r = _cli("reproduce", "--demo", "--out", str(out), cwd=tmp_path, timeout=1500)
    assert r.returncode == 0, r.stderr[-3000:]
    m = json.loads((out / "metrics.json").read_text())
    assert m["demo"] is True
    assert {"chaos-L15ms", "chaos-L5ms", "bifurcation", "lyapunov_benettin", "sync-nominal",
            "sync-uncertain", "wall_s"} <= set(m)
    for scen in ("sync-nominal", "sync-uncertain"):
        failed = [ln for ln in r.stderr.splitlines() if "graph run failed" in ln]
        assert "graph" in m[scen]["source"], (m[scen]["source"], failed or r.stderr[-3000:])
        ref = simulate(build_scenario(scen, duration=20.0, controller={
            "type": "fdsmc", "delay_placement": "through-relay"}))
        assert m[scen]["rmse"] == sync_metrics(ref)["rmse"], scen
        assert m[scen]["diverged"] is False
    assert m["sync-nominal"]["rmse"]["5-20"]["link2"] <= 7.089e-5
    ben = m["lyapunov_benettin"]
    assert ben["L15ms"]["exponent_per_s"] > 0 > ben["L5ms"]["exponent_per_s"]
    bif = m["bifurcation"]
    assert (bif["n"], bif["L_min"], bif["L_max"]) == (22, 0.001, 0.022)
    assert 0.009 <= bif["onset_L_s"] <= 0.011
    report = (out / "report.md").read_text()
    for printed in ("0.041", "0.0032", "7.089e-5", "1.675e-2"):
        assert printed in report
    links = [part.split(")", 1)[0] for part in report.split("](")[1:]]
    assert len(links) >= 10
    for link in links:
        assert (out / link).is_file(), link
    table = (out / "controllers.md").read_text()
    assert all(name in table for name in ("pd", "paper", "fdsmc", "smc"))
    for sub in ("chaos-L15ms", "chaos-L5ms", "sync-nominal", "sync-uncertain"):
        assert (out / sub / "report.md").is_file() and (out / sub / "metrics.json").is_file()
