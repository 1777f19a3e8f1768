"""The recorder node: every message recorded raw, stamped as documented, closed on signals.

Reference: the published byte strings themselves (raw CDR in = raw CDR out), and the stamp
policy of ``ros_fdsmc.nodes.recorder`` (header stamp, ``data[0] * h`` for the index policy,
Clock's own time): sample ``k`` has stamp ``k * H_NS`` on every topic.
"""

from __future__ import annotations

import signal
import time
import warnings
from collections import defaultdict

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from ros_fdsmc.bag.reader import BagRecoveryWarning, info, read_raw  # noqa: E402
from ros_fdsmc.bag.stamps import stamp_from_data0  # noqa: E402
from ros_fdsmc.bench.recording_speed import STREAM_STAMP_POLICY, start_recorder  # noqa: E402
from ros_fdsmc.errors import BagError  # noqa: E402
from ros_fdsmc.nodes.recorder import Recorder  # noqa: E402
from ros_fdsmc.nodes.spin import make_executor  # noqa: E402
from ros_fdsmc.nodes.stream_clients import (  # noqa: E402
    STREAM_TOPICS,
    StreamPublisher,
    sample_stream,
)

pytestmark = pytest.mark.graph


def by_topic(rows):
    out = defaultdict(list)
    for topic, stamp, raw in rows:
        out[topic].append((stamp, bytes(raw)))
    return dict(out)


def bag_by_topic(path):
    return by_topic((t, s, raw) for t, _m, s, raw in read_raw(path) if t != "/run_config")


def test_data0_stamp_parses_cdr():
    """data[0] of a Float64MultiArray with a labelled dim is read from the CDR bytes."""
    (_, _, raw), = [r for r in sample_stream(4) if r[0] == "/torque"][3:4]
    assert stamp_from_data0(raw) == 3_000_000_000


def test_in_process_records_everything(tmp_path, domain_id):
    """N samples of three topics: counts, bytes and stamps k*h equal what was published."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    rec = Recorder(context=ctx, parameter_overrides=[
        Parameter("bag", value=str(tmp_path / "bag")),
        Parameter("topics", value=[f"{n}:{t}" for n, t in STREAM_TOPICS]),
        Parameter("stamp_policy", value=list(STREAM_STAMP_POLICY)),
        Parameter("run_config", value='{"h": 0.001}'),
        Parameter("compression", value="zstd"),
    ])
    pub = StreamPublisher(ctx)
    executor = make_executor("events", ctx)
    executor.add_node(rec)
    stream = sample_stream(300)
    try:
        deadline = time.monotonic() + 15
        while any(p.get_subscription_count() == 0 for p in pub.pubs.values()) or any(
            sub.get_publisher_count() == 0 for sub in rec._subs.values()
        ):
            assert time.monotonic() < deadline, "recorder never subscribed"
            executor.spin_once(timeout_sec=0.02)
        for i, (topic, _t, raw) in enumerate(stream):
            pub.pubs[topic].publish(raw)
            if i % 50 == 49:  # bounded window: let the recorder catch up
                while sum(rec.counts.values()) < i + 1:
                    assert time.monotonic() < deadline + 30, rec.counts
                    executor.spin_once(timeout_sec=0.02)
        while sum(rec.counts.values()) < len(stream):
            assert time.monotonic() < deadline + 30, rec.counts
            executor.spin_once(timeout_sec=0.02)
    finally:
        executor.shutdown()
        pub.destroy()
        rec.destroy_node()
        rclpy.shutdown(context=ctx)
    assert bag_by_topic(tmp_path / "bag") == by_topic(stream)
    summary = info(tmp_path / "bag")
    assert not summary.recovered
    assert summary.run_config == {"h": 0.001}
    assert summary.compression.startswith("zstd")
    js = next(t for t in summary.topics if t.name == "/js")
    assert js.qos and js.qos[0]["reliability"] == "reliable"


def test_acked_strict_clock_tolerates_skipped_samples(tmp_path, domain_id):
    """``/clock=acked`` (the launcher's rule for the latest-only ``/clock``): 0 first, then any
    newer stamp up to the recorder's own acknowledgement. A skipped sample (10 ms missing) does
    not make every later one a reject; stale, repeated and beyond-the-acknowledgement stamps
    are rejected and counted."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    def clock(ns):
        m = Clock()
        m.clock.sec, m.clock.nanosec = divmod(ns, 1_000_000_000)
        return serialize_message(m)

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    rec = Recorder(context=ctx, parameter_overrides=[
        Parameter("bag", value=str(tmp_path / "bag")),
        Parameter("topics", value=["/clock:rosgraph_msgs/msg/Clock"]),
        Parameter("strict_stamps", value=["/clock=acked"]),
    ])
    try:
        if "/clock" not in rec._subs:  # as its discovery timer would
            rec._subscribe("/clock", "rosgraph_msgs/msg/Clock", ReliabilityPolicy.RELIABLE,
                           DurabilityPolicy.VOLATILE)
        cb = rec._subs["/clock"].callback  # the recorder's own callback, fed directly
        ms = 1_000_000
        rec._ack.acked = 40 * ms
        for t in (0, 10, 30, 30, 20, 50, 40):  # 20 skipped; 30 repeated, 20 stale, 50 unacked
            cb(clock(t * ms))
        assert rec.counts["/clock"] == 4 and rec.newest["/clock"] == 40 * ms
        assert rec.rejected == {"/clock": 3}
    finally:
        rec.destroy_node()
        rclpy.shutdown(context=ctx)


def test_stamp_outside_a_bag_is_rejected_not_fatal(tmp_path, domain_id):
    """A stamp function (here a caller's own, ``stamp_functions=``) that gives a stamp outside
    [0, 2**63) ns (no MCAP log time): the message is rejected and counted, the callback does
    not raise, and the next message is written; once the bag is closed a late message is
    counted too, not written into a closed bag."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    def sample(t_s):
        return serialize_message(Float64MultiArray(data=[t_s, 0.5]))

    topic = "/samples:std_msgs/msg/Float64MultiArray"
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    rec = Recorder(context=ctx, parameter_overrides=[
        Parameter("bag", value=str(tmp_path / "bag")),
        Parameter("topics", value=[topic]),
    ], stamp_functions={"/samples": lambda raw: round(stamp_from_data0(raw) * 2 - 2e9)})
    try:
        if "/samples" not in rec._subs:
            rec._subscribe("/samples", topic.split(":")[1], ReliabilityPolicy.RELIABLE,
                           DurabilityPolicy.VOLATILE)
        cb = rec._subs["/samples"].callback
        cb(sample(0.5))  # stamp -1 s
        cb(sample(2.5))  # stamp 3 s
        assert rec.counts["/samples"] == 1 and rec.rejected == {"/samples": 1}
        rec.close()
        cb(sample(3.0))
        assert rec.counts["/samples"] == 1 and rec.rejected == {"/samples": 2}
    finally:
        rec.destroy_node()
        rclpy.shutdown(context=ctx)
    assert [r[2] for r in read_raw(tmp_path / "bag")] == [3_000_000_000]


def _stream_into_subprocess(bag, n_samples, end_signal, dom):
    proc = start_recorder(bag, dom, ["-p", "flush_period:=0.2"])
    ctx = Context()
    rclpy.init(context=ctx, domain_id=dom)
    pub = StreamPublisher(ctx)
    stream = sample_stream(n_samples)
    try:
        pub.wait_matched()
        pub.publish(stream, window=200)
        pub.wait_recorded(len(stream))
        if end_signal == signal.SIGKILL:  # wait until the last chunk is flushed (0.2 s timer)
            deadline = time.monotonic() + 10
            while True:
                with warnings.catch_warnings():  # polling a bag still open: recovery expected
                    warnings.simplefilter("ignore", BagRecoveryWarning)
                    try:
                        got = sum(1 for r in read_raw(bag) if r[0] != "/run_config")
                    except BagError:  # no chunk complete yet
                        got = 0
                if got == len(stream):
                    break
                assert time.monotonic() < deadline, f"only {got} messages flushed"
                time.sleep(0.05)
        proc.send_signal(end_signal)
        proc.wait(15)
    finally:
        pub.destroy()
        rclpy.shutdown(context=ctx)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return stream, proc


@pytest.mark.parametrize("end_signal", [signal.SIGINT, signal.SIGTERM])
def test_subprocess_closes_bag_on_signal(tmp_path, end_signal, domain_id):
    """A recorder subprocess stopped by SIGINT/SIGTERM writes metadata.yaml; nothing lost."""
    bag = tmp_path / "bag"
    stream, proc = _stream_into_subprocess(bag, 400, end_signal, domain_id)
    assert proc.returncode == 0
    assert (bag / "metadata.yaml").is_file()
    summary = info(bag)
    assert not summary.recovered and not summary.warnings
    assert bag_by_topic(bag) == by_topic(stream)


def test_sigkill_is_recovered(tmp_path, domain_id):
    """SIGKILL after the last flush: no metadata, info recovers every message with a warning."""
    bag = tmp_path / "bag"
    stream, proc = _stream_into_subprocess(bag, 200, signal.SIGKILL, domain_id)
    assert proc.returncode == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()
    summary = info(bag)
    assert summary.recovered and summary.warnings
    assert {t.name: t.count for t in summary.topics if t.name != "/run_config"} == {
        n: 200 for n, _ in STREAM_TOPICS}


def test_refuses_to_overwrite(tmp_path, domain_id):
    """An existing bag makes the recorder exit 2 with one line, and is left alone."""
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "keep.mcap").write_bytes(b"x")
    proc = start_recorder(tmp_path / "bag", domain_id)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "exists already" in lines[0] and str(tmp_path / "bag") in lines[0]
    assert (tmp_path / "bag" / "keep.mcap").read_bytes() == b"x"
