"""``ros-fdsmc atlas`` with the uncertain-delay axes: ``atlas show`` reproduces a jitter/loss
row with the loop reference, bad delay combinations exit 2 with one line."""

from __future__ import annotations

import json
import shlex

import pytest

from ros_fdsmc.atlas.delay_axes import DELAY_SEED_OFFSET
from ros_fdsmc.atlas.table import load_table
from ros_fdsmc.cli import main

GRID = ["--axis", "delay_min=0.01", "--axis", "delay_max=0.015,0.025", "--axis",
        "delay_loss=0.05", "--axis", "noise_dtheta=0,0.001", "--samples", "1", "--seed", "4",
        "--controllers", "fdsmc,smc-bl", "--duration", "6", "--quiet", "--workers", "1"]


@pytest.mark.parametrize("kind", ["fdsmc", "smc-bl"])
def test_show_reproduces_a_jitter_row(kind, tmp_path, capsys):
    """The printed command (``simulate``, or ``atlas replay`` for a noisy row) carries the
    row's ``--delay-*`` options and seed; its ``--json`` gives the table row's RMSEs, total
    variation and divergence flag (batched = loop tolerance, 1e-9 relative)."""
    out = tmp_path / "atlas"
    assert main(["atlas", *GRID, "--controllers", kind, "--out", str(out)]) == 0
    rows = [r for r in load_table(out) if r["delay_max"] == 0.025]
    assert len(rows) == 2  # without and with measurement noise
    for r in rows:
        capsys.readouterr()
        assert main(["atlas", "show", str(out), str(r["row"])]) == 0
        argv = shlex.split(capsys.readouterr().out.strip())
        assert argv[1] == ("atlas" if r["noise_dtheta"] else "simulate")
        i = argv.index("--delay-model")
        assert argv[i:i + 10] == ["--delay-model", "uniform", "--delay-min", "0.01",
                                  "--delay-max", "0.025", "--delay-loss", "0.05",
                                  "--delay-seed", str(r["seed"] + DELAY_SEED_OFFSET)], argv
        assert main(argv[1:]) == 0
        m = json.loads(capsys.readouterr().out)
        assert not r["diverged"] and m["diverged"] is False
        for col, key in (("5_6", "5-6"), ("0.1_6", "0.1-6")):  # named by the run
            for j in (1, 2):
                ref = m["rmse"][key][f"link{j}"]
                assert abs(r[f"rmse_link{j}_{col}"] - ref) <= 1e-9 * ref, (r, col, j)
        if "chattering" in m:
            tv = m["chattering"]["tv_per_s"]
            assert abs(r["tv_per_s"] - tv) <= 1e-9 * tv


@pytest.mark.parametrize("axes, words", [
    (["delay_min=0.02", "delay_max=0.01,0.03"], "delay_min <= delay_max"),
    (["delay_min=0.02:0.03:2"], "delay_min <= delay_max"),
    (["dead_time=0.01", "delay_min=0.01", "delay_max=0.02"], "drop one"),
    (["dead_time=0,0.01", "delay_loss=0.1"], "losses need a delay"),
    (["delay_min=-0.01"], "outside [0, 1] s"),
])
def test_bad_delay_axes_exit_2_with_one_line(axes, words, capsys, tmp_path):
    """Every invalid delay combination: exit 2 before any run, one stderr line naming it."""
    argv = ["atlas", "--out", str(tmp_path / "x")]
    for a in axes:
        argv += ["--axis", a]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not (tmp_path / "x").exists()
