"""``analyze`` and ``play`` refuse a bag whose bytes fail their CRCs; ``--allow-corrupt``
reads only the intact chunks and says what it skipped.

Reference: a bag written by the project's :class:`~ros_fdsmc.bag.BagWriter` (the recorder's
writer) in the graph's layout from a reference run, so every sample read back is compared
with the run itself; one byte is flipped in the payload of chunk 0, or in the summary, at
offsets taken from the MCAP specification (the same layout ``bag info --verify`` checks).
"""

from __future__ import annotations

import shutil
import struct

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore

from ros_fdsmc.analysis.run_data import load_run
from ros_fdsmc.bag import BagWriter
from ros_fdsmc.cli import main
from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.sim.controllers import controller_config

TS = get_typestore(Stores.ROS2_JAZZY)
JS, FMA = "sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray"


def _js(ns, theta, dtheta):
    T = TS.types
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    msg = T[JS](header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
                name=["joint1", "joint2"], position=theta.copy(), velocity=dtheta.copy(),
                effort=np.zeros(2))
    return TS.serialize_cdr(msg, JS)


def _fma(values):
    T = TS.types
    dim = T["std_msgs/msg/MultiArrayDimension"](label="k,tau1,tau2", size=3, stride=3)
    msg = T[FMA](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0),
                 data=np.asarray(values, dtype=float))
    return TS.serialize_cdr(msg, FMA)


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory):
    """(bag, reference result): 0.3 s of sync-nominal/pd, 16 kB chunks (several chunks)."""
    res = simulate(build_scenario("sync-nominal", duration=0.3,
                                  controller=controller_config("pd")))
    path = tmp_path_factory.mktemp("corrupt") / "bag"
    with BagWriter(path, chunk_size=16384) as w:
        h = {r: (w.add_topic(f"/{r}/joint_states", JS, qos="default"),
                 w.add_topic(f"/{r}/tau_cmd", FMA, qos="default"),
                 w.add_topic(f"/{r}/tau_applied", FMA, qos="default"))
             for r in ("master", "slave")}
        for k in range(len(res.t)):
            ns = k * 1_000_000
            for r in ("master", "slave"):
                tr = getattr(res, r)
                w.write(h[r][0], ns, _js(ns, tr.theta[k], tr.dtheta[k]))
                w.write(h[r][1], ns, _fma([k, *tr.tau_cmd[k]]))
                w.write(h[r][2], ns, _fma([k, *tr.tau_app[k]]))
    return path, res


def _flipped(src, dst, where: str):
    shutil.copytree(src, dst)
    mcap = next(dst.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    if where == "chunk0":
        with mcap.open("rb") as f:
            chunks = make_reader(f).get_summary().chunk_indexes
        c = min(chunks, key=lambda c: c.chunk_start_offset)
        assert len(chunks) > 3
        # opcode, length, start/end time, uncompressed size, CRC, compression, records length
        at = (c.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4 + 4 + len(c.compression) + 8
              + c.compressed_size // 2)
    else:  # the middle of the summary section (footer: opcode, length, 2 offsets, CRC)
        footer = len(data) - 8 - (1 + 8 + 8 + 8 + 4)
        start = struct.unpack_from("<Q", data, footer + 1 + 8)[0]
        at = (start + footer) // 2
    data[at] ^= 0x04
    mcap.write_bytes(bytes(data))
    return dst


@pytest.mark.parametrize(("where", "needle"), [
    ("chunk0", "fails its CRC check: bag.mcap chunk #0 at byte "),
    ("summary", "fails its CRC check: bag.mcap: summary CRC mismatch"),
])
def test_analyze_and_play_refuse_corrupt_bags(run_bag, tmp_path, capsys, where, needle):
    """Exit 2, one line naming the chunk / the summary; nothing written (play: before rclpy)."""
    bag = _flipped(run_bag[0], tmp_path / "bag", where)
    for argv in (["analyze", str(bag), "--no-figures", "--out", str(tmp_path / "a")],
                 ["play", str(bag), "--quiet", "--wait-subscribers", "0"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0] and "--allow-corrupt" in err[0], err
    assert not (tmp_path / "a").exists()


def test_allow_corrupt_skips_chunk_0_only(run_bag, tmp_path, capsys):
    """--allow-corrupt names chunk #0 as skipped; the samples of the other chunks equal the
    reference run bit for bit, those of chunk 0 are missing (NaN), none is made up."""
    src, res = run_bag
    bag = _flipped(src, tmp_path / "bag", "chunk0")
    assert main(["analyze", str(bag), "--no-figures", "--out", str(tmp_path / "a"),
                 "--allow-corrupt"]) == 0
    err = capsys.readouterr().err
    assert "warning: --allow-corrupt: skipped bag.mcap chunk #0 at byte" in err
    got = load_run(bag, skip_corrupt=True)
    theta = got.slave.theta
    lost = np.isnan(theta).any(axis=1)
    assert lost[0] and not lost.all() and not lost[-1]
    np.testing.assert_array_equal(theta[~lost], res.slave.theta[~lost])
    np.testing.assert_array_equal(got.master.tau_app[~lost], res.master.tau_app[~lost])


def test_allow_corrupt_summary_reads_everything(run_bag, tmp_path, capsys):
    """A corrupt summary (index): every message is streamed from the intact chunks, so the
    whole run comes back equal to the reference."""
    src, res = run_bag
    bag = _flipped(src, tmp_path / "bag", "summary")
    assert main(["analyze", str(bag), "--no-figures", "--out", str(tmp_path / "a"),
                 "--allow-corrupt"]) == 0
    assert "skipped the summary of" in capsys.readouterr().err
    got = load_run(bag, skip_corrupt=True)
    for r in ("master", "slave"):
        for f in ("theta", "dtheta", "tau_cmd", "tau_app"):
            np.testing.assert_array_equal(getattr(getattr(got, r), f),
                                          getattr(getattr(res, r), f))


def test_intact_bag_is_read_as_before(run_bag, tmp_path, capsys):
    """No flag needed, no warning printed for an intact bag."""
    assert main(["analyze", str(run_bag[0]), "--no-figures", "--out",
                 str(tmp_path / "a")]) == 0
    assert "warning" not in capsys.readouterr().err
