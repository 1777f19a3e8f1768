"""Fuzzed inputs from a foreign publisher into a running, recorded graph.

A plain rclpy node in this test (outside the project's node code) publishes raw bytes on every
input topic of every node of ``ros-fdsmc run``: garbage CDR, truncated messages, wrong
lengths, NaN/inf, wrong joint names, off-grid, stale and future sample indices, on the
joint states, commanded and applied torques, ``/clock`` and the recorder's acknowledgement.

What it shows: no node crashes (the run exits 0), every bad message is counted by every node
that subscribes to its topic (the per-node totals in the nodes' records equal the counts this
test expects), the run stays exact (``--out`` ≡ the reference, 0.0) and the bag holds only
the graph's data (``load_run(bag)`` ≡ the reference, per topic exactly what the nodes
published; the recorder drops and counts everything off the stream's sample sequence).

The limit, by design: a forged message carrying exactly the next sample index with valid
values is indistinguishable from the graph's own (there is no authentication on a ROS topic),
so the fuzzer's stale indices are samples every consumer has passed (sample 0 once /clock is
past 200) and its future ones lie past the end of the run.
"""

import ast
import math
import random
import subprocess
import sys
import time

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]

DURATION = 12.0
H_NS = 1_000_000
FAR = int(DURATION * 1000) + 1000  # a sample index past the end of the run

#: Subscribers of each input topic among the graph's nodes (docs/graph.md).
SUBSCRIBERS = {
    "/master/joint_states": ("master_pd", "controller", "clock"),
    "/slave/joint_states": ("controller", "clock"),
    "/master/tau_cmd": ("relay_master",),
    "/slave/tau_cmd": ("relay_slave",),
    "/master/tau_applied": ("master",),
    "/slave/tau_applied": ("slave",),
    "/clock": ("master", "slave"),
    "/recorder/ack": ("clock",),
}
RECORDED = [t for t in SUBSCRIBERS if t != "/recorder/ack"]


def _joint_states() -> list[bytes]:
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    def js(k, names=("joint1", "joint2"), pos=(0.1, 0.2), vel=(0.0, 0.0), eff=(0.0, 0.0),
           ns=None):
        m = JointState(name=list(names), position=list(pos), velocity=list(vel),
                       effort=list(eff))
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * H_NS if ns is None else ns,
                                                            1_000_000_000)
        return serialize_message(m)

    good_far = js(FAR)
    return [
        js(0),                                            # stale: every consumer is past 0
        js(FAR),                                          # future
        js(FAR, ns=FAR * H_NS + 123),                     # off the 1 ms grid
        js(FAR, pos=(math.nan, 0.0)),                     # NaN
        js(FAR, vel=(0.0, math.inf)),                     # inf
        js(FAR, names=("jointA", "jointB")),              # wrong joint names
        js(FAR, names=("joint1", "joint2", "joint3"), pos=(0.0,) * 3, vel=(0.0,) * 3,
           eff=(0.0,) * 3),                               # three joints
        js(FAR, pos=(0.0,)),                              # wrong length
        good_far[: len(good_far) // 2],                   # truncated
        good_far[:6],                                     # truncated inside the stamp
    ]


def _arrays() -> list[bytes]:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    def arr(*data):
        return serialize_message(Float64MultiArray(data=list(data)))

    good_far = arr(float(FAR), 1.0, 2.0)
    return [
        arr(0.0, 1.0, 2.0),                               # stale
        arr(float(FAR), 1.0, 2.0),                        # future
        arr(float(FAR), 1.0),                             # short
        arr(float(FAR), 1.0, 2.0, 3.0),                   # long
        arr(),                                            # empty
        arr(float(FAR), math.nan, 2.0),                   # NaN
        arr(float(FAR), 1.0, -math.inf),                  # inf
        arr(FAR + 0.5, 1.0, 2.0),                         # index not whole
        arr(-3.0, 1.0, 2.0),                              # negative index
        good_far[: len(good_far) - 5],                    # truncated
    ]


def _clocks(stale_ns: int) -> list[bytes]:
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    def clk(ns):
        m = Clock()
        m.clock.sec, m.clock.nanosec = divmod(ns, 1_000_000_000)
        return serialize_message(m)

    return [clk(stale_ns), clk(FAR * H_NS), clk(FAR * H_NS + 7), clk(FAR * H_NS)[:8]]


def _garbage(rng: random.Random) -> list[bytes]:
    """Random bytes with and without a CDR encapsulation header, and the header alone."""
    return [bytes(rng.getrandbits(8) for _ in range(n)) for n in (3, 17, 64)] + [
        b"\x00\x01\x00\x00" + bytes(rng.getrandbits(8) for _ in range(40)),
        b"\x00\x01\x00\x00",
    ]


def _wait(cond, timeout_s, what, spin):
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        spin()


def test_fuzzed_inputs_are_counted_and_the_run_stays_exact(tmp_path, context, domain_id):
    """Reference: ``simulate`` of the same scenario; the per-node rejection counts this test
    expects (each bad message counts once at every subscriber of its topic)."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, UInt64

    from ros_fdsmc.analysis.run_data import load_run
    from ros_fdsmc.bag import info, read_raw
    from ros_fdsmc.sim import build_scenario, simulate

    logs, bag, out = tmp_path / "logs", tmp_path / "bag", tmp_path / "graph.npz"
    proc = subprocess.Popen(
        [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--controller", "fdsmc",
         "--duration", str(DURATION), "--bag", str(bag), "--log-dir", str(logs), "--out",
         str(out), "--domain-id", str(domain_id), "--stall-timeout", "60"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    node = None
    executor = SingleThreadedExecutor(context=context)
    sent = {t: 0 for t in SUBSCRIBERS}
    try:
        from rclpy.node import Node

        node = Node("fuzzer", context=context)
        executor.add_node(node)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        counter_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                 reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
        types = {t: (JointState if t.endswith("joint_states") else
                     Clock if t in ("/clock", "/recorder/ack") else Float64MultiArray)
                 for t in SUBSCRIBERS}
        pubs = {t: node.create_publisher(types[t], t, qos) for t in SUBSCRIBERS}
        nodes = sorted({n for subs in SUBSCRIBERS.values() for n in subs})
        counts = dict.fromkeys(nodes, 0)
        for n in nodes:
            node.create_subscription(UInt64, f"/{n}/rejected",
                                     lambda m, n=n: counts.__setitem__(n, m.data), counter_qos)
        clock_now = [0]
        node.create_subscription(Clock, "/clock", lambda m: clock_now.__setitem__(
            0, m.clock.sec * 1_000_000_000 + m.clock.nanosec), counter_qos)

        def spin():
            # nothing crashed, nothing ended before the fuzzing did
            assert proc.poll() is None, (proc.communicate()[1], counts, expected)
            executor.spin_once(timeout_sec=0.02)

        want = {t: len(subs) + (t in RECORDED) for t, subs in SUBSCRIBERS.items()}
        _wait(lambda: all(pubs[t].get_subscription_count() >= want[t] for t in pubs), 90,
              "every node to subscribe", spin)
        _wait(lambda: clock_now[0] >= 300 * H_NS, 90, "the graph to pass sample 300", spin)
        rng = random.Random(15)
        messages = {t: _garbage(rng) + (_joint_states() if t.endswith("joint_states") else
                                        _clocks(100 * H_NS) if types[t] is Clock else
                                        _arrays())
                    for t in SUBSCRIBERS}
        # Clock is a fixed-size type: Fast DDS refuses to send more than its 12 bytes
        # ("cannot publish data"), so a foreign publisher cannot put longer garbage there
        for t in ("/clock", "/recorder/ack"):
            messages[t] = [m for m in messages[t] if len(m) <= 12]
        messages["/clock"].append(b"\x00\x01\x00\x00" + bytes(rng.getrandbits(8)
                                                              for _ in range(8)))
        # the acknowledgement is any newer stamp (the clock cannot tell a future one from
        # the recorder's): only what cannot be decoded, and a stale one
        messages["/recorder/ack"] = [m for m in messages["/recorder/ack"] if len(m) < 12] + [
            _clocks(100 * H_NS)[0]]
        expected = dict.fromkeys(nodes, 0)
        counts.update(expected)  # (the counters start at 0)
        for i in range(max(len(m) for m in messages.values())):
            for topic, batch in messages.items():
                if i >= len(batch):
                    continue
                pubs[topic].publish(batch[i])
                sent[topic] += 1
                for n in SUBSCRIBERS[topic]:
                    expected[n] += 1
            # paced: one message per topic in flight, so no reader history overflows
            _wait(lambda: counts == expected, 30, f"the rejections of round {i}", spin)
        assert clock_now[0] < DURATION * 1e9, "the run ended before the fuzzing did"
        stdout, err = proc.communicate(timeout=120)
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert proc.returncode == 0, err
    # every bad message was counted, by every node that receives its topic
    for n, total in expected.items():
        with np.load(logs / f"{n}.npz") as z:
            assert int(z["rejected"]) == total, n
    assert f"{sum(expected.values())} rejected" in stdout
    recorder_log = (logs / "recorder.log").read_text()
    line = next(ln for ln in recorder_log.splitlines() if "rejected messages:" in ln)
    dropped = ast.literal_eval(line.split("rejected messages:", 1)[1].strip())
    assert dropped == {t: sent[t] for t in RECORDED}
    # the run stayed exact, and the bag holds only the graph's data
    sc = build_scenario("sync-nominal", duration=DURATION,
                        controller={"type": "fdsmc", "delay_placement": "through-relay"})
    ref = simulate(sc)
    cols = ref.columns()
    with np.load(out) as z:
        assert max(float(np.abs(z[c] - cols[c]).max()) for c in cols) == 0.0
    summary = info(bag)
    assert not summary.recovered and "(all published)" in stdout
    res = load_run(bag)
    for robot in ("master", "slave"):
        for field in ("theta", "dtheta", "tau_cmd", "tau_app"):
            assert np.array_equal(getattr(getattr(res, robot), field),
                                  getattr(getattr(ref, robot), field)), (robot, field)
    streams: dict[str, list[int]] = {}
    for topic, _m, stamp, _raw in read_raw(bag):
        streams.setdefault(topic, []).append(stamp)
    for topic in RECORDED:  # exactly the sample sequence, nothing in between
        got = streams[topic]
        if topic == "/clock":
            steps = np.diff(got)
            assert got[0] == 0 and steps.min() > 0 and steps.max() <= 10 * H_NS
        else:
            assert got == [k * H_NS for k in range(len(got))], topic
