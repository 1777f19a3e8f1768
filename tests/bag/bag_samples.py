"""Helpers of the bag tests: real CDR messages serialised with rosbags' typestore."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from ros_fdsmc.bag.writer import BagWriter, write_run_config

JS = "sensor_msgs/msg/JointState"
FMA = "std_msgs/msg/Float64MultiArray"
CLOCK = "rosgraph_msgs/msg/Clock"
RUN_CONFIG = {"plant": {"L": 0.015, "l1": 0.25}, "gains": {"K_s": 1.0, "lam": 0.7}, "seed": 3}


def joint_state(store, i: int) -> bytes:
    """CDR bytes of a JointState whose fields encode the index ``i``."""
    T = store.types["builtin_interfaces/msg/Time"]
    H = store.types["std_msgs/msg/Header"]
    msg = store.types[JS](
        header=H(stamp=T(sec=i // 1000, nanosec=(i % 1000) * 1_000_000), frame_id="robot"),
        name=["joint1", "joint2"],
        position=np.array([0.001 * i, -0.002 * i]),
        velocity=np.array([float(i), 0.5]),
        effort=np.array([], dtype=np.float64),
    )
    return store.serialize_cdr(msg, JS).tobytes()


def multi_array(store, i: int) -> bytes:
    """CDR bytes of a Float64MultiArray [i, 2i, 3i]."""
    L = store.types["std_msgs/msg/MultiArrayLayout"]
    msg = store.types[FMA](layout=L(dim=[], data_offset=0), data=np.array([i, 2.0 * i, 3.0 * i]))
    return store.serialize_cdr(msg, FMA).tobytes()


def clock(store, i: int) -> bytes:
    """CDR bytes of a Clock at i ms."""
    T = store.types["builtin_interfaces/msg/Time"]
    msg = store.types[CLOCK](clock=T(sec=i // 1000, nanosec=(i % 1000) * 1_000_000))
    return store.serialize_cdr(msg, CLOCK).tobytes()


def write_sample(
    store, path: Path, n: int = 60, *, compression=None, chunk_size: int = 2048, force=False
) -> list[tuple[str, str, int, bytes]]:
    """Write run config + ``n`` steps of three topics; return the written rows in write order."""
    rows: list[tuple[str, str, int, bytes]] = []
    with BagWriter(
        path, compression=compression, chunk_size=chunk_size, force=force,
        custom_data={"operator": "tests"},
    ) as w:
        text = write_run_config(w, RUN_CONFIG)
        rows.append(("/run_config", "std_msgs/msg/String", 0,
                     store.serialize_cdr(store.types["std_msgs/msg/String"](data=text),
                                         "std_msgs/msg/String").tobytes()))
        h_js = w.add_topic("/joint_states", JS, qos="sensor_data")
        h_fma = w.add_topic("/slave/torque", FMA, qos=[{"depth": 7}])
        h_clk = w.add_topic("/clock", CLOCK, qos=None)
        for i in range(n):
            t = (i + 1) * 1_000_000
            for topic, h, make in (("/clock", h_clk, clock), ("/joint_states", h_js, joint_state),
                                   ("/slave/torque", h_fma, multi_array)):
                raw = make(store, i)
                w.write(h, t, raw)
                rows.append((topic, h.msgtype, t, raw))
    return rows


def chunk_layout(mcap: Path) -> list[tuple[int, int]]:
    """Independent parse of an uncompressed MCAP: (end offset, message count) of each chunk.

    Reads the top-level records per the MCAP spec (opcode u8, length u64) and counts the
    Message records (opcode 0x05) inside each Chunk record (opcode 0x06).
    """
    data = mcap.read_bytes()
    pos, out = 8, []
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        body = pos + 9
        if op == 0x06:
            (comp_len,) = struct.unpack_from("<I", data, body + 28)
            assert data[body + 32: body + 32 + comp_len] == b"", "test needs uncompressed chunks"
            rec_start = body + 32 + comp_len + 8
            q, count = rec_start, 0
            while q < body + length:
                iop, ilen = struct.unpack_from("<BQ", data, q)
                count += iop == 0x05
                q += 9 + ilen
            out.append((body + length, count))
        if op == 0x02:  # footer
            break
        pos = body + length
    return out
