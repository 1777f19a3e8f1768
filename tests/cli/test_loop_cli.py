"""``--loop continuous`` on ``simulate`` and ``bifurcation`` (the DDE; docs/semantics.md)."""

import json

import numpy as np

from ros_fdsmc.cli import main
from ros_fdsmc.sim import build_scenario
from ros_fdsmc.sim.continuous import simulate_continuous


def test_simulate_continuous_writes_the_dde_run(tmp_path, capsys):
    """``simulate --loop continuous`` writes exactly what simulate_continuous computes (npz read
    back bit for bit) and says which loop ran; the digital default differs from it (the hold)."""
    out = tmp_path / "c.npz"
    assert main(["simulate", "--scenario", "chaos", "--L", "0.005", "--duration", "1",
                 "--loop", "continuous", "--out", str(out), "--json", "--quiet"]) == 0
    m = json.loads(capsys.readouterr().out)
    assert m["loop"] == "continuous"
    ref = simulate_continuous(build_scenario("chaos", duration=1.0, L=0.005))
    data = np.load(out)
    key = "master_theta2"
    col = data[key]
    np.testing.assert_array_equal(col, ref.master.theta[:, 1])
    assert main(["simulate", "--scenario", "chaos", "--L", "0.005", "--duration", "1",
                 "--out", str(tmp_path / "d.npz"), "--quiet"]) == 0
    dig = np.load(tmp_path / "d.npz")[key]
    assert 1e-6 < np.abs(dig - col).max() < 1e-2


def test_bifurcation_continuous_json(tmp_path, capsys):
    """``bifurcation --loop continuous``: 5 ms is period-1, two maxima over 8 s (4 s reference
    period) after 15 s (within e^−14 of the cycle) with one distinct value; the loop is recorded
    in the JSON and the npz."""
    assert main(["bifurcation", "--L-min", "0.005", "--L-max", "0.005", "--n", "1",
                 "--duration", "23", "--transient", "15", "--workers", "1", "--loop",
                 "continuous", "--out", str(tmp_path), "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["loop"] == "continuous"
    assert out["L"][0]["n_maxima"] == 2 and out["L"][0]["n_distinct"] == 1
    assert str(np.load(tmp_path / "bifurcation.npz")["loop"]) == "continuous"
