"""The wall-clock schedule of a recorded run, read from its bag (no rclpy).

Each node of a wall-clock run publishes its schedule rows on ``/<node>/schedule``
(:mod:`ros_fdsmc.core.wall_clock`): ``Float64MultiArray`` chunks whose second dimension's
label names the columns. :func:`read_schedules` joins each node's chunks into one array.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ros_fdsmc.errors import DataError

SUFFIX = "/schedule"


def read_schedules(bag: str | Path, skip_corrupt: bool = False
                   ) -> dict[str, tuple[tuple[str, ...], np.ndarray]]:
    """``{node: (columns, rows)}`` of every ``/<node>/schedule`` topic of ``bag`` (``{}`` for
    a lockstep bag, which has none); ``skip_corrupt`` as for
    :func:`ros_fdsmc.bag.reader.read_messages`.

    Raises
    ------
    BagError
        Not a bag, or unreadable.
    DataError
        A chunk whose layout does not match its data (rows × columns).
    """
    from ros_fdsmc.bag import info, read_messages

    topics = [t.name for t in info(bag).topics if t.name.endswith(SUFFIX)]
    if not topics:  # (an empty topic list would mean every topic to the reader)
        return {}
    parts: dict[str, list[np.ndarray]] = {}
    columns: dict[str, tuple[str, ...]] = {}
    for topic, _typ, _stamp, msg in read_messages(bag, topics, skip_corrupt=skip_corrupt):
        node = topic[1:-len(SUFFIX)]
        dims = msg.layout.dim
        cols = tuple(dims[1].label.split(",")) if len(dims) == 2 else ()
        data = np.asarray(msg.data, dtype=float)
        if not cols or data.size % len(cols):
            raise DataError(f"{topic}: a chunk of {data.size} values does not match its "
                            f"layout {[d.label for d in dims]}")
        columns.setdefault(node, cols)
        parts.setdefault(node, []).append(data.reshape(-1, len(cols)))
    return {node: (columns[node], np.concatenate(p)) for node, p in parts.items()}
