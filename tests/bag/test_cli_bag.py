"""``ros-fdsmc bag info``: exit status 0 with a table or JSON, 2 with one error line."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from bag_samples import write_sample

from ros_fdsmc.cli import main


@pytest.fixture(scope="module")
def bag(tmp_path_factory, store):
    path = tmp_path_factory.mktemp("cli") / "run"
    write_sample(store, path, n=10)
    return path


def test_info_table(bag, capsys):
    """The table lists every topic with type, count and QoS, and the run parameters."""
    assert main(["bag", "info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "/joint_states  sensor_msgs/msg/JointState" in out
    assert "keep_last(5) best_effort volatile" in out
    assert "Messages:     31" in out
    assert "Duration:     0.010000 s" in out
    assert "plant.L   = 0.015" in out
    assert "Recovered:    no" in out


def test_info_json(bag, capsys):
    """--json prints the BagInfo as JSON."""
    assert main(["bag", "info", str(bag), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["message_count"] == 31
    assert {t["name"]: t["count"] for t in doc["topics"]}["/slave/torque"] == 10
    assert doc["run_config"]["gains"]["lam"] == 0.7
    assert doc["recovered"] is False


@pytest.mark.parametrize("kind", ["missing", "corrupt_meta", "cut_beyond_recovery", "not_bag"])
def test_bad_input_exits_2_with_one_line(bag, tmp_path, capsys, kind):
    """Bad bags: status 2, one stderr line naming the problem, nothing on stdout."""
    target = tmp_path / "b"
    if kind == "corrupt_meta":
        target.mkdir()
        (target / "metadata.yaml").write_text("{{{ not yaml")
    elif kind == "cut_beyond_recovery":
        target.mkdir()
        (target / "b.mcap").write_bytes((bag / "run.mcap").read_bytes()[:60])
    elif kind == "not_bag":
        target.mkdir()
        (target / "notes.txt").write_text("x")
    assert main(["bag", "info", str(target)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ros-fdsmc bag: error: ")


def test_subprocess_exit_codes(bag, tmp_path):
    """The installed entry point behaves the same (no traceback)."""
    ok = subprocess.run([sys.executable, "-m", "ros_fdsmc", "bag", "info", str(bag), "--json"],
                        capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["message_count"] == 31
    bad = subprocess.run([sys.executable, "-m", "ros_fdsmc", "bag", "info",
                          str(tmp_path / "nope")], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0 and "does not exist" in bad.stderr
