"""``ros-fdsmc atlas``: engines give the same table, resume, show, bad input, unreachable
scheduler. Grids are tiny (a few 1-2 s runs) so the engines, not the physics, are tested."""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros_fdsmc.atlas.table import load_table
from ros_fdsmc.cli import main

GRID = ["--axis", "uncertainty=0:0.6:3", "--axis", "noise_dtheta=0,0.001", "--samples", "2",
        "--controllers", "fdsmc,smc-bl", "--duration", "1.5", "--quiet"]


def _atlas(tmp: Path, name: str, *extra: str) -> Path:
    out = tmp / name
    assert main(["atlas", *GRID, "--out", str(out), *extra]) == 0
    return out


@pytest.fixture(scope="module")
def local_table(tmp_path_factory) -> Path:
    """The grid on the default engine (local processes), chunks of 5."""
    return _atlas(tmp_path_factory.mktemp("atlas"), "local", "--chunk", "5", "--workers", "2")


def test_dask_local_cluster_gives_the_local_table(local_table, tmp_path):
    """A real dask.distributed LocalCluster (worker processes on 127.0.0.1), with another
    chunking (3 rows), writes the same table byte for byte."""
    out = _atlas(tmp_path, "dask", "--chunk", "3", "--scheduler", "local-dask", "--workers", "2")
    assert (out / "atlas.csv").read_bytes() == (local_table / "atlas.csv").read_bytes()
    assert (out / "map-fdsmc.png").is_file() and (out / "report.md").is_file()


def test_interrupted_atlas_resumes_to_the_same_table(local_table, tmp_path):
    """SIGINT (Ctrl-C) after the first chunk keeps the finished chunks and exits 130;
    ``--resume`` computes only the rest and gives the uninterrupted table."""
    out = tmp_path / "cut"
    cmd = [sys.executable, "-m", "ros_fdsmc", "atlas", *GRID, "--out", str(out),
           "--chunk", "1", "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 300
    while not list((out / "chunks").glob("*.csv")) and time.monotonic() < deadline:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    kept = len(list((out / "chunks").glob("*.csv")))
    assert 1 <= kept < 24 and "--resume" in err
    assert main(["atlas", "--resume", str(out), "--quiet"]) == 0
    rows = (out / "atlas.csv").read_text().splitlines()
    ref = (local_table / "atlas.csv").read_text().splitlines()
    assert rows == ref


def test_show_prints_the_command_that_reproduces_a_row(local_table, capsys):
    """For a noise-free and a noisy row, the printed command's --json gives the table's
    numbers (to the batched = loop tolerance, 1e-9 relative)."""
    table = load_table(local_table)
    picks = [r for r in table if r["controller"] == "fdsmc" and r["uncertainty"] == 0.6]
    picks = [next(r for r in picks if r["noise_dtheta"] == 0.0),
             next(r for r in picks if r["noise_dtheta"] > 0.0)]
    for r in picks:
        capsys.readouterr()
        assert main(["atlas", "show", str(local_table), str(r["row"])]) == 0
        line = capsys.readouterr().out.strip()
        assert "\n" not in line
        argv = shlex.split(line)
        assert argv[:2] == ["ros-fdsmc", "atlas" if r["noise_dtheta"] else "simulate"]
        assert main(argv[1:]) == 0
        m = json.loads(capsys.readouterr().out)
        ref = m["rmse"]["0.1-1.5"]["link2"]
        assert abs(r["rmse_link2_0.1_1.5"] - ref) <= 1e-9 * ref  # named by the run


@pytest.mark.parametrize("spec, words", [
    ("bogus=0:1:3", "unknown"),
    ("uncertainty=0:1:3", "outside"),
    ("uncertainty=0:0.5", "START:STOP:N"),
    ("lam=a,b", "numbers"),
    ("dead_time=0.0105", "whole number"),
    ("K_p=1:2:0", "N = 0"),
    ("delay_max=0.0105", "whole number"),
    ("delay_loss=0,1", "outside [0, 1)"),
])
def test_bad_axis_spec_exits_2_with_one_line(spec, words, capsys, tmp_path):
    """Every malformed or out-of-range --axis: exit 2, one stderr line naming the problem."""
    assert main(["atlas", "--axis", spec, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err


def test_unreachable_scheduler_is_one_line_within_15_s(capsys, tmp_path):
    """Nothing listens on 127.0.0.1:9: exit 2 within 15 s, one line naming the address."""
    t0 = time.monotonic()
    rc = main(["atlas", "--axis", "uncertainty=0", "--duration", "0.1", "--quiet",
               "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "x")])
    assert rc == 2 and time.monotonic() - t0 < 15.0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "tcp://127.0.0.1:9" in err, err


def test_reproduce_section_runs_the_demo_grid(tmp_path):
    """``atlas_section`` (what ``ros-fdsmc reproduce --demo`` embeds) writes the table and the
    map, and returns the report's pieces, with the nominal point tracking."""
    from ros_fdsmc.atlas.atlas_report import atlas_section

    res = atlas_section(tmp_path, True, lambda m: None)
    assert set(res) == {"summary", "ours", "figures", "sections"}
    assert (tmp_path / "atlas" / "atlas.csv").is_file()
    assert all((tmp_path / p).is_file() for _, p in res["figures"])
    nominal = [r for r in load_table(tmp_path / "atlas")
               if r["uncertainty"] == 0.0 and r["dead_time"] == 0.015]
    assert nominal and all(r["rmse_link2_5_6"] < 1e-3 for r in nominal)  # a 6 s demo
    assert all(r["class"] == "tracks" for r in nominal)


def test_out_dir_of_another_atlas_is_refused(local_table, capsys):
    """Writing a different grid into a finished atlas's directory would mix chunks: exit 2."""
    assert main(["atlas", "--axis", "uncertainty=0.1", "--out", str(local_table)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--resume" in err
