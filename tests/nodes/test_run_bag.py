"""``ros-fdsmc run`` records the run into a bag: nothing lost, exact, repeatable, replayable.

References: the nodes' own counts of what they published (their records' ``n_published``);
the reference simulation ``ros_fdsmc.sim.simulate`` of the same scenario (the graph is bit for
bit equal to it, ``docs/graph.md``, so the bag must be too); the first bag itself for the
repeated run and for ``play --rate 0`` into a second recorder.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from ros_fdsmc.analysis.run_data import load_run  # noqa: E402
from ros_fdsmc.bag.reader import info, read_raw  # noqa: E402
from ros_fdsmc.bench.recording_speed import bench_env  # noqa: E402
from ros_fdsmc.launch import GraphOptions, recorder_parameters, run_graph  # noqa: E402
from ros_fdsmc.protocol.topology import published_topics  # noqa: E402
from ros_fdsmc.sim import build_scenario, simulate  # noqa: E402

pytestmark = pytest.mark.graph
DURATION = 2.0
CONTROLLER = {"type": "fdsmc", "delay_placement": "through-relay"}


def by_topic(path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    for topic, _m, stamp, raw in read_raw(path):
        if topic != "/run_config":
            out.setdefault(topic, []).append((stamp, bytes(raw)))
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, module_domain):
    """One 2 s FDSMC run through the CLI (default options but --bag), logs kept."""
    tmp = tmp_path_factory.mktemp("runbag")
    bag, logs = tmp / "bag", tmp / "logs"
    proc = subprocess.run(
        [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", str(DURATION),
         "--controller", "fdsmc", "--bag", str(bag), "--log-dir", str(logs),
         "--domain-id", str(module_domain)],
        capture_output=True, text=True, timeout=120, cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    return bag, logs, proc.stdout


def test_every_published_message_is_recorded(recorded):
    """Per topic, the bag holds what its node published (n_published), every sample k of
    0..n of the streams, and the bag was closed properly (metadata, not recovered)."""
    bag, logs, stdout = recorded
    sc = build_scenario("sync-nominal", duration=DURATION, controller=CONTROLLER)
    summary = info(bag)
    assert not summary.recovered and not summary.warnings
    counts = {t.name: t.count for t in summary.topics}
    for node, topics in published_topics(sc).items():
        with np.load(logs / f"{node}.npz") as z:
            published = int(z["n_published"])
        assert sum(counts[t] for t, _ in topics) == published, node
    h_ns = round(sc.control_period * 1e9)
    rows = by_topic(bag)
    for topic in ("/master/joint_states", "/slave/joint_states", "/master/tau_cmd",
                  "/slave/tau_cmd", "/controller/diagnostics"):
        assert [s for s, _ in rows[topic]] == [k * h_ns for k in range(sc.n_steps + 1)], topic
    assert "recorded" in stdout and "(all published)" in stdout
    assert summary.run_config["graph"]["bag"] == str(bag)
    assert summary.run_config["scenario"] == "sync-nominal"


def test_bag_equals_reference(recorded):
    """load_run(bag) equals simulate() of the same scenario: theta, dtheta, tau_cmd and
    tau_app of both robots, bit for bit (the graph computes the same floats in the same
    order; the bag stores their CDR bytes unchanged)."""
    bag, _logs, _ = recorded
    ref = simulate(build_scenario("sync-nominal", duration=DURATION, controller=CONTROLLER))
    res = load_run(bag)
    assert np.array_equal(res.t, ref.t)
    for robot in ("master", "slave"):
        got, want = getattr(res, robot), getattr(ref, robot)
        for field in ("theta", "dtheta", "tau_cmd", "tau_app"):
            assert np.array_equal(getattr(got, field), getattr(want, field)), (robot, field)


def test_repeated_run_gives_the_same_bag(recorded, tmp_path, domain_id):
    """A second run of the same scenario: the same messages, bytes and stamps, on every
    topic, /clock included (stamps come from the data, never from a wall clock)."""
    bag, _logs, _ = recorded
    again = tmp_path / "again"
    run = run_graph(GraphOptions(controller="fdsmc", duration=DURATION, bag=str(again),
                                 domain_id=domain_id))
    assert run.bag_counts == {t.name: t.count for t in info(again).topics
                              if t.name != "/run_config"}
    first, second = by_topic(bag), by_topic(again)
    assert second == first  # /clock included: every multiple of the stride and t_n


def test_play_round_trip(recorded, tmp_path, domain_id):
    """play --rate 0 of the graph bag into a second recorder (the launcher's topic list and
    stamp policies): the same messages, bytes and stamps, on every topic."""
    bag, _logs, _ = recorded
    sc = build_scenario("sync-nominal", duration=DURATION, controller=CONTROLLER)
    params = recorder_parameters(sc, GraphOptions(controller="fdsmc"), tmp_path / "copy")
    lst = lambda xs: "[" + ",".join(f"'{x}'" for x in xs) + "]"  # noqa: E731
    dom = domain_id
    rec = subprocess.Popen(
        [sys.executable, "-m", "ros_fdsmc.nodes.recorder", "--ros-args",
         "-p", f"bag:={params['bag']}", "-p", f"topics:={lst(params['topics'])}",
         "-p", f"stamp_policy:={lst(params['stamp_policy'])}"],
        env=bench_env(dom), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        play = subprocess.run(
            [sys.executable, "-m", "ros_fdsmc", "play", str(bag), "--rate", "0", "--quiet",
             "--domain-id", str(dom), "--wait-timeout", "30"],
            env=bench_env(dom), capture_output=True, text=True, timeout=120)
        assert play.returncode == 0, play.stderr
    finally:
        rec.terminate()
        try:
            rec.wait(30)
        except subprocess.TimeoutExpired:  # never leave a process behind
            rec.kill()
            rec.wait(10)
            raise
    assert rec.returncode == 0, rec.stderr
    assert by_topic(Path(params["bag"])) == by_topic(bag)


def test_existing_bag_is_refused(tmp_path):
    """An existing --bag without --force: exit 2 and one line, before any node starts."""
    (tmp_path / "bag").mkdir()
    proc = subprocess.run(
        [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", "0.1",
         "--bag", str(tmp_path / "bag")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "exists already" in lines[0] and "--force" in lines[0]


def test_graph_bag_read_by_independent_decoders(recorded):
    """The graph's own bag through two decoders that share no code with the project: the
    ``mcap`` reader with mcap-ros2-support's DecoderFactory, and rosbags' AnyReader (rosbag2
    metadata + MCAP storage). Both see every message of every data topic, with the log times
    the project's reader reports, and decode the joint states, the torques and the clock to
    the reference simulation's values bit for bit."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    bag, _logs, _ = recorded
    ref = simulate(build_scenario("sync-nominal", duration=DURATION, controller=CONTROLLER))
    ours = by_topic(bag)
    h_ns = round(ref.t[1] * 1e9)

    def check(decoded: dict[str, list]) -> None:
        assert {t: [s for s, _ in v] for t, v in decoded.items() if t != "/run_config"} == {
            t: [s for s, _ in v] for t, v in ours.items()}
        for robot in ("master", "slave"):
            js = decoded[f"/{robot}/joint_states"]
            trace = getattr(ref, robot)
            assert np.array_equal(np.array([m.position for _, m in js]), trace.theta)
            assert np.array_equal(np.array([m.velocity for _, m in js]), trace.dtheta)
            assert all(list(m.name) == ["joint1", "joint2"] for _, m in js)
            cmd = decoded[f"/{robot}/tau_cmd"]
            assert np.array_equal(np.array([m.data[0] for _, m in cmd]), np.arange(len(cmd)))
            assert np.array_equal(np.array([m.data[1:] for _, m in cmd]),
                                  trace.tau_cmd[:len(cmd)])
        for stamp, m in decoded["/clock"]:
            assert m.clock.sec * 1_000_000_000 + m.clock.nanosec == stamp
            assert stamp % h_ns == 0

    mcap_rows: dict[str, list] = {}
    for path in sorted(Path(bag).glob("*.mcap")):
        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _s, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=True):
                mcap_rows.setdefault(channel.topic, []).append((message.log_time, decoded))
    check(mcap_rows)

    any_rows: dict[str, list] = {}
    with AnyReader([Path(bag)]) as reader:
        for conn, stamp, raw in reader.messages():
            any_rows.setdefault(conn.topic, []).append(
                (stamp, reader.deserialize(raw, conn.msgtype)))
    check(any_rows)


def _two_topic_counts(bag) -> dict[str, int]:
    from ros_fdsmc.bench.recording_speed import PLAY_TOPICS

    return {t.name: t.count for t in info(bag).topics if t.name in PLAY_TOPICS}


def test_play_default_waits_only_for_existing_subscribers(recorded):
    """Default play (no --wait-subscribers) of the graph bag into a plain rclpy client
    subscribed to /slave/joint_states and /clock only, KEEP_ALL, --rate 0: exit 0 and the
    client gets every message of its two topics (reference: the bag's own counts). The
    strict form --wait-subscribers 1 still demands a subscriber on every topic: exit 2 naming
    one the client does not subscribe to."""
    from ros_fdsmc.bench.recording_speed import PLAY_TOPICS, play_into_client

    bag, _logs, _ = recorded
    client, proc = play_into_client(bag, 0.0, PLAY_TOPICS)
    assert proc.returncode == 0, proc.stderr
    assert client.counts == _two_topic_counts(bag)
    _client, strict = play_into_client(bag, 0.0, PLAY_TOPICS,
                                       extra=("--wait-subscribers", "1", "--wait-timeout", "3"))
    assert strict.returncode == 2 and "/master/joint_states" in strict.stderr


@pytest.mark.slow
def test_play_rate_1_keeps_the_recorded_pace(recorded):
    """--rate 1 of the 2 s graph bag into the two-topic client: every message arrives and the
    client's /clock advances at wall pace. Tolerance 3 %: one late wake-up of ≤ 60 ms (a loaded
    2-core machine) over the 2 s bag; the bench's ``play_rtf`` checks 1 % over a 20 s bag."""
    from ros_fdsmc.bench.recording_speed import PLAY_TOPICS, play_into_client

    bag, _logs, _ = recorded
    client, proc = play_into_client(bag, 1.0, PLAY_TOPICS)
    assert proc.returncode == 0, proc.stderr
    assert client.counts == _two_topic_counts(bag)
    assert abs(client.pace() - 1.0) < 0.03, client.pace()
