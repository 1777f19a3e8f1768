"""Verifiable bags: CRCs written, checked, one flipped bit found and named."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from bag_samples import JS, joint_state, write_sample
from mcap.reader import make_reader
from mcap.records import DataEnd, Footer, Message
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin

from ros_fdsmc.bag import info, read_raw, verify
from ros_fdsmc.cli import main
from ros_fdsmc.errors import BagError

N_STEPS = 200  # 3 topics x 200 + /run_config = 601 messages, 2 KiB chunks: ~26 chunks


@pytest.fixture(scope="module", params=[None, "zstd"])
def sample(request, tmp_path_factory, store):
    """A closed bag, plain or zstd chunks, and the rows written to it."""
    path = tmp_path_factory.mktemp("verify") / "run"
    rows = write_sample(store, path, n=N_STEPS, chunk_size=2048, compression=request.param)
    return path, rows


def _chunks(mcap: Path):
    with mcap.open("rb") as f:
        return make_reader(f).get_summary().chunk_indexes


def _payload_offset(chunk) -> int:
    """File offset of a chunk's records (compressed or not), from the MCAP specification:
    opcode u8, length u64, start/end time u64, uncompressed size u64, CRC u32, compression
    string (u32 length + bytes), records length u64, then the records."""
    return chunk.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4 + 4 + len(chunk.compression) + 8


def test_intact_bag_verifies_and_other_readers_check_crcs(sample):
    """Reference: the written rows. Every chunk CRC is non-zero and checked; the mcap
    package's stream reader with validate_crcs=True (chunk, data-section and summary CRCs,
    computed by mcap itself), its indexed reader and rosbags' AnyReader (which checks chunk
    CRCs when decompressing) all read the 601 messages."""
    path, rows = sample
    report = verify(path)
    assert report.ok and report.problems == []
    assert report.crcs == "present" and info(path).crcs == "present"
    assert report.chunks == report.chunks_checked == len(_chunks(path / "run.mcap")) > 10
    assert report.message_count == len(rows) == 3 * N_STEPS + 1
    with (path / "run.mcap").open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert sum(1 for _ in reader.iter_messages()) == len(rows)
    with (path / "run.mcap").open("rb") as f:
        records = list(StreamReader(f, validate_crcs=True).records)
    assert sum(isinstance(r, Message) for r in records) == len(rows)
    assert [r.data_section_crc != 0 for r in records if isinstance(r, DataEnd)] == [True]
    assert [r.summary_crc != 0 for r in records if isinstance(r, Footer)] == [True]
    with AnyReader([path]) as reader:
        assert sum(1 for _ in reader.messages()) == len(rows)


@pytest.mark.parametrize("which", [0, 5, -1])
def test_one_flipped_bit_is_found_and_named(sample, tmp_path, which):
    """A copy with one bit flipped in the middle of chunk ``which``'s payload (compressed
    bytes for zstd, raw records otherwise) fails verification, names exactly that chunk as
    the first corrupt one and exits 1 from the CLI; the original still verifies."""
    path, _rows = sample
    copy = tmp_path / "copy"
    shutil.copytree(path, copy)
    mcap = copy / "run.mcap"
    chunks = _chunks(mcap)
    index = which % len(chunks)
    chunk = chunks[index]
    at = _payload_offset(chunk) + chunk.compressed_size // 2
    data = bytearray(mcap.read_bytes())
    data[at] ^= 0x04
    mcap.write_bytes(bytes(data))
    report = verify(copy)
    assert not report.ok
    name = f"run.mcap chunk #{index} at byte {chunk.chunk_start_offset}"
    assert report.first_corrupt_chunk == name
    assert any("data section CRC mismatch" in p for p in report.problems)
    assert main(["bag", "info", "--verify", str(copy)]) == 1
    with pytest.raises(BagError, match="corrupt.*--verify"):
        list(read_raw(copy))  # rosbags' indexed reader checks the chunk CRC
    assert verify(path).ok


def test_bag_without_crcs_verifies_as_absent(tmp_path, store, capsys):
    """A bag written by rosbags' own MCAP writer (all CRCs 0, like this project's bags before
    CRCs) is not corrupt: crcs='absent', nothing checked, counts (5) consistent, exit 0."""
    path = tmp_path / "old"
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/joint_states", JS, typestore=store)
        for i in range(5):
            w.write(conn, (i + 1) * 1000, joint_state(store, i))
    report = verify(path)
    assert report.ok and report.crcs == "absent" and report.chunks_checked == 0
    assert report.message_count == 5
    assert info(path).crcs == "absent"
    assert main(["bag", "info", "--verify", str(path)]) == 0
    out = capsys.readouterr().out
    assert "CRCs:              absent" in out and "no CRCs to check" in out


def test_count_mismatch_with_metadata_is_reported(sample, tmp_path):
    """metadata.yaml edited to claim one message more on /joint_states (an intact MCAP): the
    CRCs pass but the count check against metadata.yaml fails, naming the topic."""
    path, _rows = sample
    copy = tmp_path / "copy"
    shutil.copytree(path, copy)
    meta = copy / "metadata.yaml"
    text = meta.read_text()
    assert f"message_count: {N_STEPS}" in text
    meta.write_text(text.replace(f"message_count: {N_STEPS}", f"message_count: {N_STEPS + 1}", 1))
    report = verify(copy)
    assert not report.ok and report.first_corrupt_chunk is None
    assert any("metadata.yaml lists 201 messages on /" in p for p in report.problems)


def test_cli_intact_bag(sample, capsys):
    """`bag info --verify` on an intact bag: exit 0, CRCs present, every chunk checked."""
    path, _rows = sample
    assert main(["bag", "info", "--verify", str(path)]) == 0
    out = capsys.readouterr().out
    assert "CRCs:              present" in out
    assert "Verify:            OK" in out and "601 messages counted" in out
