"""``ros-fdsmc record``: record a graph the launcher did not start.

References: what a plain rclpy publisher in this test published (its serialized bytes and
header stamps), and a graph bag of ``ros-fdsmc run`` played with ``ros-fdsmc play --rate 0``
(message for message equal: same bytes per topic in the same order; same stamps on the
topics whose messages carry one). Nothing in between is mocked: real DDS on loopback, real
bags.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from ros_fdsmc.bag.reader import info, read_raw  # noqa: E402
from ros_fdsmc.bench.recording_speed import bench_env  # noqa: E402

pytestmark = pytest.mark.graph
N = 200


def by_topic(path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    for topic, _m, stamp, raw in read_raw(path):
        if topic != "/run_config":
            out.setdefault(topic, []).append((stamp, bytes(raw)))
    return out


def start_record(args: list[str], dom: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ros_fdsmc", "record", *args,
                             "--domain-id", str(dom)], env=bench_env(dom),
                            stderr=subprocess.PIPE, text=True)


def stop_record(proc: subprocess.Popen, sig: int = signal.SIGINT) -> str:
    """Signal the recorder and return its stderr; a recorder still running 30 s later fails
    the test with its Python stacks (SIGABRT: the EventsExecutor enables faulthandler)."""
    proc.send_signal(sig)
    try:
        _out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)
        _out, err = proc.communicate(timeout=30)
        raise AssertionError(f"record did not stop within 30 s of signal {sig}; its stacks "
                             f"at SIGABRT:\n{err[-6000:]}") from None
    return err


def wait_for(pred, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def test_plain_publisher_all(tmp_path, domain_id):
    """``--all``: a JointState topic (header stamps) and a String topic that appears later
    (receive stamps); SIGTERM closes the bag; every message, byte for byte, in order."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    bag = tmp_path / "bag"
    rec = start_record(["--all", "--bag", str(bag)], domain_id)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("plain_pub", context=ctx)
    # transient local: the recorder follows it and gets what was published before its reader
    # matched (a volatile writer can send before the reader side has matched: lost for good)
    qos = QoSProfile(depth=N, history=HistoryPolicy.KEEP_LAST,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    try:
        js_pub = node.create_publisher(JointState, "/plain/js", qos)
        wait_for(lambda: js_pub.get_subscription_count() > 0, 30, "the recorder on /plain/js")
        sent_js = []
        for k in range(N):
            m = JointState(name=["a"], position=[0.1 * k])
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(10**9 + k * 5_000_000, 10**9)
            js_pub.publish(m)
            sent_js.append(m)
        t_before = time.time_ns()
        s_pub = node.create_publisher(String, "/plain/late", qos)  # a topic that appears later
        wait_for(lambda: s_pub.get_subscription_count() > 0, 30, "the recorder on /plain/late")
        sent_s = []
        for k in range(N):
            m = String(data=f"msg {k}")
            s_pub.publish(m)
            sent_s.append(m)
        assert js_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
        assert s_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        err = stop_record(rec, signal.SIGTERM)
    # an acknowledgement means the sample is in the recorder's reader cache, not that its
    # executor has taken it: on a loaded machine (CI) the receive time can come after the last
    # ack, so the upper bound is the recorder's exit
    t_after = time.time_ns()
    assert rec.returncode == 0, err
    assert f"/plain/js: received {N} written {N} lost 0" in err
    assert f"/plain/late: received {N} written {N} lost 0" in err
    got = by_topic(bag)
    # messages compared deserialised: rclpy leaves CDR padding bytes uninitialised
    assert [deserialize_message(r, JointState) for _s, r in got["/plain/js"]] == sent_js
    assert [s for s, _r in got["/plain/js"]] == [10**9 + k * 5_000_000 for k in range(N)]
    assert [deserialize_message(r, String) for _s, r in got["/plain/late"]] == sent_s
    # receive time (wall clock of the recorder): between the publisher's creation and the
    # recorder's exit, non-decreasing in arrival order
    late = [s for s, _r in got["/plain/late"]]
    assert all(t_before <= s <= t_after for s in late), (t_before, late[:2], late[-2:], t_after)
    assert late == sorted(late)
    offered = {t.name: t.qos for t in info(bag).topics}["/plain/js"]
    assert offered and offered[0]["durability"] == "transient_local"
    assert offered[0]["reliability"] == "reliable"


def test_named_topic_only(tmp_path, domain_id):
    """``record TOPIC``: only the named topic lands in the bag; SIGINT closes it."""
    from std_msgs.msg import String

    bag = tmp_path / "bag"
    rec = start_record(["/wanted", "--bag", str(bag)], domain_id)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("plain_pub2", context=ctx)
    try:
        wanted = node.create_publisher(String, "/wanted", N)
        other = node.create_publisher(String, "/other", N)
        wait_for(lambda: wanted.get_subscription_count() > 0, 30, "the recorder on /wanted")
        for k in range(N):
            wanted.publish(String(data=str(k)))
            other.publish(String(data=str(k)))
        assert wanted.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
        time.sleep(0.5)  # two discovery scans: /other would have been subscribed by now
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        err = stop_record(rec)
    assert rec.returncode == 0, err
    got = by_topic(bag)
    assert set(got) == {"/wanted"}
    assert [deserialize_message(r, String) for _s, r in got["/wanted"]] == [
        String(data=str(k)) for k in range(N)]


def test_lost_messages_exit_1(tmp_path, domain_id):
    """A BEST_EFFORT flood (300 messages of 300 kB, back to back) outruns the recorder: Fast
    DDS reports the samples the reader never got (``message_lost``), the report line counts
    them, the summary says MESSAGES LOST and the exit status is 1. Reference: what was sent;
    received + lost <= sent (the last gap is reported only if a later sample arrives), and
    what was received was written. Measured here: 92 received, 207 lost of 300."""
    from rclpy.qos import ReliabilityPolicy
    from std_msgs.msg import UInt8MultiArray

    sent = 300
    bag = tmp_path / "bag"
    rec = start_record(["/flood", "--bag", str(bag)], domain_id)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("flood_pub", context=ctx)
    try:
        pub = node.create_publisher(UInt8MultiArray, "/flood",
                                    QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        wait_for(lambda: pub.get_subscription_count() > 0, 30, "the recorder on /flood")
        msg = UInt8MultiArray(data=bytes(300_000))
        for _ in range(sent):
            pub.publish(msg)
        time.sleep(1.0)  # the tail that did arrive is taken before the stop
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        err = stop_record(rec, signal.SIGINT)
    assert rec.returncode == 1, err
    line = next(ln for ln in err.splitlines() if ln.startswith("record: /flood: received"))
    received, written, lost = (int(line.split(f" {w} ")[1].split()[0])
                               for w in ("received", "written", "lost"))
    assert lost >= 1 and received + lost <= sent and written == received, line
    assert "MESSAGES LOST" in err
    assert len(by_topic(bag).get("/flood", [])) == written


def test_bad_input_exits_2(tmp_path):
    for args in (["--bag", str(tmp_path / "b")], ["--all", "/x", "--bag", str(tmp_path / "b")],
                 ["rel", "--bag", str(tmp_path / "b")],
                 ["--all", "--bag", str(tmp_path / "b"), "--domain-id", "300"]):
        p = subprocess.run([sys.executable, "-m", "ros_fdsmc", "record", *args],
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 2, (args, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1, p.stderr
        assert not (tmp_path / "b").exists()


def test_play_of_graph_bag(tmp_path, domain_id):
    """``play --rate 0`` of a ``ros-fdsmc run`` bag into ``record --all``: message for message
    equal (bytes, order, and stamps of the Header/Clock topics) and the same offered QoS."""
    src, copy = tmp_path / "src", tmp_path / "copy"
    run = subprocess.run(
        [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", "1.0",
         "--bag", str(src), "--domain-id", str(domain_id)],
        env=bench_env(domain_id), capture_output=True, text=True, timeout=180, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    rec = start_record(["--all", "--bag", str(copy)], domain_id)
    try:
        play = subprocess.run(
            [sys.executable, "-m", "ros_fdsmc", "play", str(src), "--rate", "0", "--quiet",
             "--domain-id", str(domain_id), "--wait-timeout", "60"],
            env=bench_env(domain_id), capture_output=True, text=True, timeout=180)
        assert play.returncode == 0, play.stderr
    finally:
        err = stop_record(rec)
    assert rec.returncode == 0, err
    want, got = by_topic(src), by_topic(copy)
    assert set(got) == set(want)
    for topic, rows in want.items():
        assert [r for _s, r in got[topic]] == [r for _s, r in rows], topic
        if topic.endswith("joint_states") or topic == "/clock":
            assert [s for s, _r in got[topic]] == [s for s, _r in rows], topic
    src_qos = {t.name: t.qos for t in info(src).topics}
    copy_qos = {t.name: t.qos for t in info(copy).topics}
    for topic in want:  # the player offers what the bag recorded; record stores the offer
        assert copy_qos[topic][0]["durability"] == src_qos[topic][0]["durability"], topic
        assert copy_qos[topic][0]["reliability"] == src_qos[topic][0]["reliability"], topic
