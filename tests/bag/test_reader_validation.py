"""open_bag/info reject what is not a readable rosbag2 MCAP bag with one BagError line."""

from __future__ import annotations

import shutil

import pytest
from bag_samples import write_sample

from ros_fdsmc.bag.reader import info, open_bag, read_raw
from ros_fdsmc.errors import BagError


@pytest.fixture(scope="module")
def good(tmp_path_factory, store):
    path = tmp_path_factory.mktemp("v") / "good"
    write_sample(store, path, n=20)
    return path


def _copy(good, tmp_path):
    dst = tmp_path / "copy"
    shutil.copytree(good, dst)
    return dst


def _one_line(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (lambda p: p / "missing", "does not exist"),
        (lambda p: (p / "x.txt").write_text("hi") and p / "x.txt", "neither a bag directory"),
        (lambda p: (p / "empty").mkdir() or p / "empty", "no metadata.yaml and no .mcap"),
        (lambda p: (p / "z.mcap").write_bytes(b"PK\x03\x04notmcap") and p / "z.mcap",
         "not an MCAP file"),
    ],
)
def test_bad_paths(tmp_path, make, pattern):
    """Missing path, plain file, empty directory, a file with wrong magic."""
    with pytest.raises(BagError, match=pattern) as exc:
        open_bag(make(tmp_path))
    _one_line(exc)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("rosbag2_bagfile_information: [unclosed\n  : {", "corrupt"),
        ("just a string", "not rosbag2 metadata"),
        ("rosbag2_bagfile_information: {version: 8, storage_identifier: sqlite3, "
         "relative_file_paths: [a.db3]}", "storage 'sqlite3' is not supported"),
        ("rosbag2_bagfile_information: {version: eight}", "bad 'version'"),
        ("\x00\x01binary", "corrupt|not rosbag2"),
    ],
)
def test_corrupt_metadata(good, tmp_path, text, pattern):
    """A metadata.yaml that is not YAML, or not rosbag2 metadata, is a BagError."""
    bag = _copy(good, tmp_path)
    (bag / "metadata.yaml").write_text(text)
    with pytest.raises(BagError, match=pattern) as exc:
        info(bag)
    _one_line(exc)


def test_listed_mcap_missing(good, tmp_path):
    """metadata.yaml lists an MCAP file that is gone."""
    bag = _copy(good, tmp_path)
    (bag / "good.mcap").unlink()
    with pytest.raises(BagError, match=r"good.mcap is missing \(metadata.yaml lists good.mcap\)"):
        info(bag)


def test_missing_metadata_recovers_from_complete_mcap(good, tmp_path):
    """No metadata.yaml but a closed MCAP: every message, custom_data from the rosbag2 record."""
    bag = _copy(good, tmp_path)
    (bag / "metadata.yaml").unlink()
    summary = info(bag)
    assert summary.recovered
    assert summary.message_count == 61
    assert summary.custom_data["operator"] == "tests"
    assert any("metadata.yaml is missing" in w for w in summary.warnings)
    with pytest.warns(UserWarning, match="metadata.yaml is missing"):
        assert len(list(read_raw(bag))) == 61


def test_bare_mcap_file_is_read(good):
    """Passing the .mcap file of a bag reads the bag it belongs to."""
    assert info(good / "good.mcap").message_count == 61
