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
    """The table has ``ros2 bag info``'s lines and words (rosbag2 Jazzy's layout: Files, Bag
    size, Storage id, ROS Distro, Duration, Start, End, Messages, Topic information with Type,
    Count, Serialization Format), the offered QoS in rosbag2's words, and the run parameters."""
    assert main(["bag", "info", str(bag)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "Files:             run.mcap"
    assert lines[1].startswith("Bag size:          ") and lines[1].endswith(" KiB")
    assert lines[2:8] == [
        "Storage id:        mcap",
        "ROS Distro:        jazzy",
        "Duration:          0.010000000s",
        "Start:             Jan  1 1970 00:00:00.000000000 (0.000000000)",
        "End:               Jan  1 1970 00:00:00.010000000 (0.010000000)",
        "Messages:          31",
    ]
    assert lines[9] == ("                   Topic: /joint_states | Type: sensor_msgs/msg/JointState"
                        "     | Count: 10 | Serialization Format: cdr")
    assert lines[8].startswith("Topic information: Topic: /clock ")
    assert "  /joint_states  keep_last 5, best_effort, volatile, liveliness automatic" in lines
    assert "  plant.L   = 0.015" in lines
    assert "Recovered:         no" in lines


def test_qos_words_of_an_infinite_deadline():
    """Fast DDS reports an infinite duration as 2147483647.999999999 s, rosbag2 writes
    RMW_DURATION_INFINITE (9223372036.854775807 s): both print as ``infinite``."""
    from ros_fdsmc.cli.bag import qos_words

    inf_dds, inf_rmw = {"sec": 2147483647, "nsec": 4294967295}, {"sec": 9223372036,
                                                                 "nsec": 854775807}
    q = {"history": "unknown", "depth": 0, "reliability": "reliable",
         "durability": "transient_local", "deadline": inf_dds, "lifespan": inf_rmw,
         "liveliness": "automatic", "liveliness_lease_duration": {"sec": 0, "nsec": 500}}
    assert qos_words(q) == ("history unknown, reliable, transient_local, deadline infinite, "
                            "lifespan infinite, liveliness automatic (lease 5e-07s)")


def test_closed_stdout_is_no_traceback(bag):
    """``bag info BAG | head -1``: the reader gone, exit 141 and no traceback."""
    import os

    r, w = os.pipe()
    os.close(r)
    try:
        out = subprocess.run([sys.executable, "-m", "ros_fdsmc", "bag", "info", str(bag)],
                             stdout=w, stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(w)
    assert (out.returncode, out.stderr) == (141, "")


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


def test_ros_distro_is_jazzy_in_both_metadata_copies(bag, tmp_path):
    """``ros_distro: jazzy`` in ``metadata.yaml`` and in the MCAP file's rosbag2 record (read
    alone, without ``metadata.yaml``, as recovery does)."""
    import shutil

    from ros_fdsmc.bag.info import info

    assert "  ros_distro: jazzy\n" in (bag / "metadata.yaml").read_text()
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(bag / "run.mcap", alone / "run.mcap")
    assert info(alone).ros_distro == "jazzy"
