"""BagWriter: bags that rosbags' AnyReader and the independent ``mcap`` reader both read back.

Reference: the rosbag2 metadata format, version 8 (what Jazzy's rosbag2 0.26 writes), and the
MCAP specification; the written CDR bytes are the reference for every read-back.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from bag_samples import CLOCK, FMA, JS, RUN_CONFIG, chunk_layout, write_sample
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from ros_fdsmc.bag.reader import info, read_messages, read_raw
from ros_fdsmc.bag.writer import BagWriter, normalize_qos
from ros_fdsmc.errors import BagError, ParameterError


@pytest.fixture
def sample(tmp_path, store):
    path = tmp_path / "run1"
    return path, write_sample(store, path)


def test_anyreader_reads_bytes_stamps_and_fields(sample, store):
    """rosbags' AnyReader returns the exact bytes, stamps and field values written."""
    path, rows = sample
    with AnyReader([path], default_typestore=store) as reader:
        got = [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in reader.messages()]
        counts = {c.topic: c.msgcount for c in reader.connections}
        js = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages()
              if c.topic == "/joint_states"]
    assert sorted(got, key=lambda r: r[2]) == sorted(rows, key=lambda r: r[2])
    assert counts == {"/run_config": 1, "/joint_states": 60, "/slave/torque": 60, "/clock": 60}
    assert js[17].position.tolist() == [0.017, -0.034]
    assert js[17].name == ["joint1", "joint2"]
    assert js[17].header.stamp.nanosec == 17_000_000


def test_mcap_reader_with_ros2_decoder(sample):
    """The ``mcap`` package (seeking reader + mcap_ros2 DecoderFactory) decodes the bag: every
    message's bytes and log time, and every decoded field equal to what was written."""
    path, rows = sample
    by_topic: dict[str, list] = {}
    with (path / "run1.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            log_time_order=True
        ):
            by_topic.setdefault(channel.topic, []).append((schema.name, message, decoded))
    assert summary.statistics.message_count == len(rows)
    expected = {r[0]: [x for x in rows if x[0] == r[0]] for r in rows}
    for topic, items in by_topic.items():
        assert [(m.log_time, m.data) for _s, m, _d in items] == [
            (r[2], r[3]) for r in expected[topic]
        ]
    assert by_topic["/slave/torque"][9][2].data == [9.0, 18.0, 27.0]
    assert by_topic["/slave/torque"][9][0] == FMA
    assert by_topic["/clock"][1500 // 1000][2].clock.sec == 0
    assert by_topic["/joint_states"][42][2].velocity == [42.0, 0.5]
    # every decoded value, not one sample: sample i was written as i ms (bag_samples)
    n = len(by_topic["/clock"])
    assert n == len(by_topic["/joint_states"]) == len(by_topic["/slave/torque"]) > 1
    for i in range(n):
        c = by_topic["/clock"][i][2].clock
        assert (c.sec, c.nanosec) == (i // 1000, (i % 1000) * 1_000_000), i
        js = by_topic["/joint_states"][i][2]
        assert (js.header.stamp.sec, js.header.stamp.nanosec) == (c.sec, c.nanosec)
        assert list(js.name) == ["joint1", "joint2"] and js.header.frame_id == "robot"
        assert list(js.position) == [0.001 * i, -0.002 * i] and list(js.velocity) == [i, 0.5]
        assert list(by_topic["/slave/torque"][i][2].data) == [i, 2.0 * i, 3.0 * i]
    assert by_topic["/run_config"][0][2].data.startswith("{")


def test_metadata_is_jazzy_v8_with_qos_and_custom_data(sample):
    """metadata.yaml: version 8, mcap storage, QoS as a v8 YAML string, custom_data strings."""
    path, _rows = sample
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 8
    assert meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["run1.mcap"]
    assert meta["message_count"] == 181
    assert meta["duration"]["nanoseconds"] == 60_000_000  # stamps 0 .. 60 ms
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    js_qos = yaml.safe_load(topics["/joint_states"]["topic_metadata"]["offered_qos_profiles"])
    # rmw enums: history KEEP_LAST=1, reliability BEST_EFFORT=2, durability VOLATILE=2
    assert js_qos[0]["depth"] == 5 and js_qos[0]["reliability"] == 2
    assert js_qos[0]["history"] == 1 and js_qos[0]["durability"] == 2
    assert topics["/clock"]["topic_metadata"]["offered_qos_profiles"] == ""
    assert topics["/joint_states"]["topic_metadata"]["type_description_hash"].startswith(
        "RIHS01_")
    assert meta["custom_data"]["operator"] == "tests"
    assert yaml.safe_load(meta["custom_data"]["run_config"]) == RUN_CONFIG


def test_own_reader_round_trip(sample, store):
    """read_raw yields every row in stamp order; read_messages decodes them; info agrees."""
    path, rows = sample
    got = list(read_raw(path))
    assert [g[2] for g in got] == sorted(g[2] for g in got)
    assert sorted(got, key=lambda r: (r[2], r[0])) == sorted(rows, key=lambda r: (r[2], r[0]))
    msgs = [m for t, _ty, _s, m in read_messages(path, ["/joint_states"])]
    assert len(msgs) == 60 and msgs[59].velocity[0] == 59.0
    summary = info(path)
    assert not summary.recovered and summary.warnings == []
    assert {t.name: t.count for t in summary.topics}["/clock"] == 60
    assert {t.name: t.msgtype for t in summary.topics}["/clock"] == CLOCK
    assert summary.duration_s == pytest.approx(0.060, abs=1e-12)
    assert summary.run_config == RUN_CONFIG
    qos = {t.name: t.qos for t in summary.topics}
    assert qos["/slave/torque"][0]["depth"] == 7
    assert qos["/run_config"][0]["durability"] == "transient_local"


def test_unknown_topic_names_the_topic_and_lists_the_available(sample):
    """Asking for a topic the bag lacks raises BagError naming it and the available topics."""
    path, _ = sample
    with pytest.raises(BagError, match=r"/nope.*available: /clock, /joint_states"):
        list(read_raw(path, ["/joint_states", "/nope"]))


def test_refuses_to_overwrite_then_force(tmp_path, store):
    """An existing bag is never overwritten without force; with force it is replaced."""
    path = tmp_path / "bag"
    write_sample(store, path, n=5)
    with pytest.raises(BagError, match="--force"):
        BagWriter(path)
    rows = write_sample(store, path, n=3, force=True)
    assert info(path).message_count == len(rows) == 10


def test_force_does_not_delete_a_directory_that_is_not_a_bag(tmp_path):
    """--force refuses to rmtree a directory holding other files."""
    victim = tmp_path / "precious"
    victim.mkdir()
    (victim / "thesis.tex").write_text("x")
    with pytest.raises(BagError, match="does not look like a rosbag2 bag"):
        BagWriter(victim, force=True).open()
    assert (victim / "thesis.tex").exists()


def test_zstd_chunk_compression_round_trip(tmp_path, store):
    """compression='zstd': chunks are zstd (MCAP), smaller, and read back byte-identical."""
    plain, packed = tmp_path / "plain", tmp_path / "packed"
    rows = write_sample(store, plain, n=200, chunk_size=64 * 1024)
    write_sample(store, packed, n=200, chunk_size=64 * 1024, compression="zstd")
    with (packed / "packed.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert (packed / "packed.mcap").stat().st_size < 0.5 * (plain / "plain.mcap").stat().st_size
    with AnyReader([packed], default_typestore=store) as reader:
        got = sorted((c.topic, t, bytes(raw)) for c, t, raw in reader.messages())
    assert got == sorted((r[0], r[2], r[3]) for r in rows)
    assert info(packed).compression == "zstd (mcap chunks)"
    assert sorted((r[0], r[2], r[3]) for r in read_raw(packed)) == got


@pytest.mark.parametrize("compression", [None, "zstd"])
def test_fast_message_path_writes_what_rosbags_writes(tmp_path, store, monkeypatch, compression):
    """The per-message path (``BagWriter.writer_for``, ``McapStorageWriter.message_writer``)
    gives the same MCAP file and metadata.yaml, byte for byte, as rosbags' ``Writer.write``
    with the same chunk bounds (300 steps: 2 KiB chunks, many of them)."""
    fast, ref = tmp_path / "a" / "run", tmp_path / "b" / "run"
    write_sample(store, fast, n=300, compression=compression)

    def via_rosbags(self, topic):
        return lambda stamp, raw: self._writer.write(topic.connection, stamp, raw)

    monkeypatch.setattr(BagWriter, "writer_for", via_rosbags)
    write_sample(store, ref, n=300, compression=compression)
    if compression is None:
        assert len(chunk_layout(ref / "run.mcap")) > 20
    assert (fast / "run.mcap").read_bytes() == (ref / "run.mcap").read_bytes()
    assert (fast / "metadata.yaml").read_text() == (ref / "metadata.yaml").read_text()


def test_writer_errors_are_fdsmc_errors(tmp_path, store):
    """Misuse raises BagError/ParameterError naming the problem."""
    w = BagWriter(tmp_path / "b")
    with pytest.raises(BagError, match="not open"):
        w.write("/x", 0, b"")
    with w:
        h = w.add_topic("/clock", CLOCK)
        with pytest.raises(BagError, match=r"/other was not added.*'/clock'"):
            w.write("/other", 0, b"\x00")
        with pytest.raises(BagError, match="added to bag .* already"):
            w.add_topic("/clock", CLOCK)
        with pytest.raises(BagError, match="not in the typestore"):
            w.add_topic("/y", "my_pkg/msg/Nothing")
        with pytest.raises(ParameterError, match="`stamp_ns`"):
            w.write(h, -1, b"\x00")
        with pytest.raises(ParameterError, match="`qos`"):
            w.add_topic("/z", JS, qos=[{"reliability": "sometimes"}])
    with pytest.raises(ParameterError, match="`compression`"):
        BagWriter(tmp_path / "c", compression="lz4")


def test_normalize_qos_accepts_the_v8_yaml_string():
    """A v8 ``offered_qos_profiles`` string parses to the same profile as the dict form."""
    text = ("- history: 1\n  depth: 5\n  reliability: 2\n  durability: 2\n"
            "  deadline: {sec: 0, nsec: 0}\n  lifespan: {sec: 0, nsec: 0}\n  liveliness: 1\n"
            "  liveliness_lease_duration: {sec: 0, nsec: 0}\n"
            "  avoid_ros_namespace_conventions: false")
    assert normalize_qos(text) == normalize_qos("sensor_data")
    assert normalize_qos(None) == []


def test_exception_inside_with_still_closes_the_bag(tmp_path, store):
    """A failing recorder keeps what it wrote: the bag is closed, not aborted."""
    path = tmp_path / "b"
    with pytest.raises(RuntimeError), BagWriter(path) as w:
        h = w.add_topic("/clock", CLOCK)
        w.write(h, 5, b"\x00\x01\x00\x00" + bytes(8))
        raise RuntimeError("boom")
    assert (path / "metadata.yaml").is_file()
    assert info(Path(path)).message_count == 1
