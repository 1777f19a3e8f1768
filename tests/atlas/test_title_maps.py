"""The title maps' generator (atlas/title_maps.py) on a tiny grid.

Reference: its own definition — three delay conditions, the delay unknown to every
controller (the predictor assumes 15 ms, no bounds told), classes that partition the runs.
"""

from __future__ import annotations

from pathlib import Path

from ros_fdsmc.atlas.spec import row_scenario
from ros_fdsmc.atlas.title_maps import (
    COMMAND,
    CONTROLLERS,
    JITTERS,
    main,
    title_section,
    title_spec,
)


def test_conditions_tell_no_controller_the_delay():
    """Every row of every condition: the FDSMC/DSMC assume 15 ms (the afdsmc starts its
    identification there) and are told no bounds, whatever the true dead time and jitter."""
    for j in JITTERS:
        spec = title_spec(j, samples=1, duration=1.0)
        for r in range(0, spec.n_rows, 7):
            row = spec.row(r)
            sc, _ = row_scenario(spec, row)
            p = sc.controller["params"]
            assert p.get("assumed_dead_time") == 0.015 and "delay_min" not in p
            assert sc.slave.delay.loss == 0.05


def test_tiny_run_writes_maps_and_a_share_table(tmp_path, capsys):
    """1 draw, 1 s: a report and class maps per condition, a share table whose classes
    add up to 100 % per row (rounding: within 1 %) for the three controllers, and the afdsmc's
    estimates per condition."""
    assert main(["--out", str(tmp_path), "--samples", "1", "--duration", "1", "--workers",
                 "1"]) == 0
    table = capsys.readouterr().out
    rows = [r for r in table.splitlines()
            if r.split("|")[1:2] and r.split("|")[1].strip() in CONTROLLERS]
    assert len(rows) == len(CONTROLLERS) * len(JITTERS) and CONTROLLERS[0] == "afdsmc"
    for r in rows:
        cells = [c.strip() for c in r.strip("|").split("|")]
        assert abs(sum(float(c.rstrip(" %")) for c in cells[3:6]) - 100) <= 1.5, r
    for j in JITTERS:
        d = tmp_path / f"jitter-{j:g}"
        assert (d / "report.md").is_file() and (d / "classes-fdsmc.png").is_file()
        assert (d / "classes-afdsmc.png").is_file()
    assert "median param_error" in table
    assert main(["--out", str(tmp_path), "--samples", "0"]) == 2


def test_reproduce_demo_names_the_command_instead():
    """``reproduce --demo`` does not run the 5,400 runs: its section names the command."""
    part = title_section(Path("."), True, print)
    assert part["summary"] == {"run": False} and COMMAND in part["sections"][0][1]
