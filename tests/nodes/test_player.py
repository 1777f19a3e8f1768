"""``ros-fdsmc play``: a round trip through a second recorder, and bad inputs exiting 2.

Reference: the first bag itself — playing it at ``--rate 0`` into a recorder must give the
same messages (bytes and stamps) per topic.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402

from ros_fdsmc.bag.reader import read_raw  # noqa: E402
from ros_fdsmc.bench.recording_speed import bench_env, start_recorder  # noqa: E402
from ros_fdsmc.nodes.stream_clients import StreamPublisher, sample_stream  # noqa: E402

pytestmark = pytest.mark.graph


def by_topic(path):
    out: dict[str, list] = {}
    for topic, _m, stamp, raw in read_raw(path):
        if topic != "/run_config":
            out.setdefault(topic, []).append((stamp, bytes(raw)))
    return out


@pytest.fixture(scope="module")
def source_bag(tmp_path_factory, module_domain):
    bag = tmp_path_factory.mktemp("play") / "source"
    proc = start_recorder(bag, module_domain)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=module_domain)
    pub = StreamPublisher(ctx)
    stream = sample_stream(300)
    try:
        pub.wait_matched()
        pub.publish(stream, window=200)
        pub.wait_recorded(len(stream))
    finally:
        pub.destroy()
        rclpy.shutdown(context=ctx)
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:  # never leave a process behind
            proc.kill()
            proc.wait(10)
            raise
    return bag


def test_round_trip_rate0(source_bag, tmp_path, domain_id):
    """play --rate 0 into a second recorder: same bytes and stamps per topic."""
    dom = domain_id
    copy = tmp_path / "copy"
    rec = start_recorder(copy, dom)
    try:
        play = subprocess.run(
            [sys.executable, "-m", "ros_fdsmc", "play", str(source_bag), "--rate", "0",
             "--quiet", "--domain-id", str(dom)],
            env=bench_env(dom), capture_output=True, text=True, timeout=60)
        assert play.returncode == 0, play.stderr
        assert "900/900 messages published" in play.stderr
        # the player waited for acknowledgements: everything reached the recorder's queue
    finally:
        rec.terminate()
        try:
            rec.wait(15)
        except subprocess.TimeoutExpired:  # never leave a process behind
            rec.kill()
            rec.wait(10)
            raise
    assert rec.returncode == 0
    assert by_topic(copy) == by_topic(source_bag)


@pytest.mark.parametrize("case", ["file", "empty", "missing", "truncated", "bad-meta", "topic",
                                  "rate"])
def test_bad_input_exits_2(source_bag, tmp_path, case, capsys, domain_id):
    """Bad input: exit status 2 and one line on stderr, no traceback."""
    args = [str(source_bag)]
    if case == "file":
        (tmp_path / "x.txt").write_text("no bag")
        args = [str(tmp_path / "x.txt")]
    elif case == "empty":
        (tmp_path / "e").mkdir()
        args = [str(tmp_path / "e")]
    elif case == "missing":
        args = [str(tmp_path / "nope")]
    elif case == "truncated":
        (tmp_path / "t").mkdir()
        data = (source_bag / "source.mcap").read_bytes()
        (tmp_path / "t" / "t.mcap").write_bytes(data[:40])
        args = [str(tmp_path / "t")]
    elif case == "bad-meta":
        (tmp_path / "m").mkdir()
        (tmp_path / "m" / "metadata.yaml").write_text("{{ not yaml")
        (tmp_path / "m" / "m.mcap").write_bytes((source_bag / "source.mcap").read_bytes())
        args = [str(tmp_path / "m")]
    elif case == "topic":
        args += ["--topics", "/nope"]
    elif case == "rate":
        args += ["--rate", "-1"]
    from ros_fdsmc.cli import main

    status = main(["play", *args, "--quiet", "--wait-timeout", "1"])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2, err
    assert len(lines) == 1 and lines[0].startswith("ros-fdsmc play: error:"), err
