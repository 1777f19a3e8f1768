"""Recovery of bags whose recorder died: truncated MCAP files and a real SIGKILL.

Reference: the MCAP specification's record framing; the expected count after a cut is the
number of Message records inside the Chunk records that end before the cut, found by an
independent parse (``bag_samples.chunk_layout``).
"""

from __future__ import annotations

import os
import selectors
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from bag_samples import chunk_layout, write_sample

from ros_fdsmc.bag.reader import info, read_raw
from ros_fdsmc.errors import BagError


@pytest.fixture(scope="module")
def closed(tmp_path_factory, store):
    path = tmp_path_factory.mktemp("r") / "closed"
    rows = write_sample(store, path, n=60, chunk_size=2048)
    return path, rows


def _cut_offsets(size, layout):
    ends = [e for e, _n in layout]
    picks = {3, 8, 9, 40, size - 1, size - 8, size - 30}
    for e in ends:
        picks |= {e - 1, e, e + 1, e + 30}
    picks |= set(range(100, size, size // 23))
    return sorted(p for p in picks if 0 < p < size)


@pytest.mark.filterwarnings("ignore::ros_fdsmc.bag.reader.BagRecoveryWarning")
def test_cut_mcap_recovers_every_complete_chunk(closed, tmp_path):
    """Cut the .mcap at many offsets (no metadata.yaml): count = messages of complete chunks."""
    path, rows = closed
    data = (path / "closed.mcap").read_bytes()
    layout = chunk_layout(path / "closed.mcap")
    assert sum(n for _e, n in layout) == len(rows) and len(layout) >= 5
    offsets = _cut_offsets(len(data), layout)
    for cut in offsets:
        bag = tmp_path / f"cut{cut}"
        bag.mkdir()
        (bag / f"cut{cut}.mcap").write_bytes(data[:cut])
        expected = sum(n for end, n in layout if end <= cut)
        if expected == 0:
            with pytest.raises(BagError) as exc:
                info(bag)
            assert "\n" not in str(exc.value)
            continue
        summary = info(bag)
        assert summary.message_count == expected, cut
        assert summary.recovered
        if cut < layout[-1][0] + 50:
            assert any(f"{expected} complete message" in w for w in summary.warnings), cut
        # the recovered rows are exactly the first `expected` written rows (write order = file)
        got = list(read_raw(bag)) if expected else []
        assert sorted(got, key=lambda r: (r[2], r[0])) == sorted(
            rows[:expected], key=lambda r: (r[2], r[0])
        )
        shutil.rmtree(bag)


def test_cut_mcap_with_metadata_still_present(closed, tmp_path):
    """A copy cut short but with its metadata.yaml: recovered, and the shortfall is reported."""
    path, rows = closed
    bag = tmp_path / "closed"
    shutil.copytree(path, bag)
    layout = chunk_layout(bag / "closed.mcap")
    data = (bag / "closed.mcap").read_bytes()
    cut = layout[3][0] + 10
    (bag / "closed.mcap").write_bytes(data[:cut])
    summary = info(bag)
    n = sum(k for _e, k in layout[:4])
    assert summary.recovered and summary.message_count == n
    assert any(f"lists {len(rows)} messages but {n} could be read" in w
               for w in summary.warnings)
    assert summary.run_config is not None  # from custom_data


CHILD = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from rosbags.typesys import Stores, get_typestore
    from ros_fdsmc.bag.writer import BagWriter, write_run_config

    store = get_typestore(Stores.ROS2_JAZZY)
    JS = "sensor_msgs/msg/JointState"
    T, H = store.types["builtin_interfaces/msg/Time"], store.types["std_msgs/msg/Header"]
    w = BagWriter(sys.argv[1], chunk_size=4096).open()
    write_run_config(w, {"L": 0.015})
    h = w.add_topic("/joint_states", JS, qos="sensor_data")
    last, deadline = -1, time.monotonic() + 30.0
    for i in range(10**7):
        msg = store.types[JS](header=H(stamp=T(sec=0, nanosec=0), frame_id=""),
                              name=["j1", "j2"], position=np.array([float(i), 0.0]),
                              velocity=np.zeros(2), effort=np.zeros(2))
        w.write(h, (i + 1) * 1000, store.serialize_cdr(msg, JS).tobytes())
        if w.flushed_messages != last:
            last = w.flushed_messages
            print(last, flush=True)
        if time.monotonic() > deadline:
            sys.exit(3)  # the parent should have killed us long ago; never close the bag
    """
)


def test_sigkill_recorder_keeps_flushed_messages(tmp_path):
    """SIGKILL a writing process: info recovers at least every message it reported flushed,
    and they are the consecutive messages 0..n-1 (nothing corrupt, nothing skipped)."""
    bag = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(bag)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    flushed, deadline = 0, time.monotonic() + 30.0
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    try:
        while flushed < 300 and time.monotonic() < deadline:
            if sel.select(timeout=max(0.0, deadline - time.monotonic())):
                line = proc.stdout.readline()
                if not line:
                    break
                flushed = int(line)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        sel.close()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read()
    assert flushed >= 300
    assert not (bag / "metadata.yaml").exists()
    summary = info(bag)
    assert summary.recovered
    assert summary.message_count >= flushed
    assert summary.run_config == {"L": 0.015}
    assert any("not closed properly" in w for w in summary.warnings)
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with pytest.warns(UserWarning, match="recovered"):
        rows = list(read_raw(bag, ["/joint_states"]))
    index = [store.deserialize_cdr(r[3], r[1]).position[0] for r in rows]
    assert index == [float(i) for i in range(len(rows))]
    assert [r[2] for r in rows] == [(i + 1) * 1000 for i in range(len(rows))]


@pytest.mark.filterwarnings("ignore::ros_fdsmc.bag.reader.BagRecoveryWarning")
def test_cut_zstd_bag_recovers_a_prefix(tmp_path, store):
    """zstd chunks: a cut file yields exactly the first k written messages, k > 0."""
    path = tmp_path / "z"
    rows = write_sample(store, path, n=300, chunk_size=4096, compression="zstd")
    (path / "metadata.yaml").unlink()
    mcap = path / "z.mcap"
    data = mcap.read_bytes()
    for frac in (0.2, 0.4, 0.6):
        mcap.write_bytes(data[: int(frac * len(data))])
        got = list(read_raw(path))
        k = len(got)
        assert 0 < k < len(rows)
        assert sorted(got, key=lambda r: (r[2], r[0])) == sorted(
            rows[:k], key=lambda r: (r[2], r[0])
        )
        assert info(path).message_count == k
