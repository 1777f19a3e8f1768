"""Speed of bag writing and reading through :mod:`ros_fdsmc.bag` (raw CDR, no ROS graph).

Messages are JointState-sized: a two-joint ``sensor_msgs/msg/JointState`` (header, two names,
position, velocity, effort) serialised once with rosbags' typestore, 124 bytes of CDR, written
with stamps 1 ms apart through :class:`~ros_fdsmc.bag.writer.BagWriter` with its default
chunking (64 KiB chunks, flushed after each), uncompressed, into a temporary directory.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from statistics import median

import numpy as np

N_MESSAGES = 20_000
JS = "sensor_msgs/msg/JointState"


def _joint_state_bytes() -> bytes:
    from ros_fdsmc.bag.writer import jazzy_typestore

    store = jazzy_typestore()
    T, H = store.types["builtin_interfaces/msg/Time"], store.types["std_msgs/msg/Header"]
    msg = store.types[JS](
        header=H(stamp=T(sec=1, nanosec=500), frame_id="robot"),
        name=["joint1", "joint2"],
        position=np.array([0.1, 0.2]),
        velocity=np.array([0.3, 0.4]),
        effort=np.array([0.5, 0.6]),
    )
    return store.serialize_cdr(msg, JS).tobytes()


def _write(path: Path, raw: bytes, n: int) -> float:
    """Write ``n`` messages; return the elapsed seconds (open to close)."""
    from ros_fdsmc.bag.writer import BagWriter

    t0 = time.perf_counter()
    with BagWriter(path) as w:
        h = w.add_topic("/joint_states", JS, qos="sensor_data")
        for i in range(n):
            w.write(h, (i + 1) * 1_000_000, raw)
    return time.perf_counter() - t0


def bag_write_msgs_per_s(repeats: int) -> float:
    """JointState-sized raw messages written per second through BagWriter (median)."""
    raw = _joint_state_bytes()
    rates = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            rates.append(N_MESSAGES / _write(Path(tmp) / f"w{k}", raw, N_MESSAGES))
    return median(rates)


def bag_read_msgs_per_s(repeats: int) -> float:
    """Raw messages read per second by :func:`ros_fdsmc.bag.reader.read_raw` (median)."""
    from ros_fdsmc.bag.reader import read_raw

    raw = _joint_state_bytes()
    rates = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "r"
        _write(path, raw, N_MESSAGES)
        for _ in range(repeats):
            t0 = time.perf_counter()
            n = sum(1 for _row in read_raw(path))
            rates.append(n / (time.perf_counter() - t0))
    return median(rates)


FIGURES = {
    "bag_write_msgs_per_s": bag_write_msgs_per_s,
    "bag_read_msgs_per_s": bag_read_msgs_per_s,
}
