"""Load a recorded graph run (a rosbag2 bag) into the arrays of a :class:`SimResult`.

The bag's topics (``docs/graph.md``): ``/<robot>/joint_states`` (stamp = ``k h``, position,
velocity), ``/<robot>/tau_cmd`` and ``/<robot>/tau_applied`` (``data = [k, tau1, tau2]``),
``/controller/diagnostics`` (``data = [k, ...]``, labels in ``layout.dim[0].label``) and the run
configuration (``/run_config`` or the metadata's custom data). Samples are placed by their
index ``k``, so a bag and a reference run compare sample for sample.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ros_fdsmc.errors import DataError
from ros_fdsmc.sim.result import RobotTrace, SimResult

ROBOTS = ("master", "slave")
DIAG_TOPIC = "/controller/diagnostics"
CHANGES_TOPIC = "/controller/param_changes"


def _robot_topics(robot: str) -> dict[str, str]:
    return {"js": f"/{robot}/joint_states", "cmd": f"/{robot}/tau_cmd",
            "app": f"/{robot}/tau_applied"}


def load_run(bag: str | Path, workers: int | None = None,
             skip_corrupt: bool = False) -> SimResult:
    """Read a graph bag into a :class:`SimResult` (``slave`` is None when not recorded).

    Topics are decoded in parallel over ``workers`` processes (default: the machine's cores;
    deserialisation dominates the cost). ``skip_corrupt``: read only the chunks that pass their
    CRC (:func:`ros_fdsmc.bag.reader.read_messages`; ``analyze --allow-corrupt``).

    Raises
    ------
    BagError
        Not a bag, or unreadable.
    DataError
        The bag lacks the master's joint states.
    """
    from ros_fdsmc.bag import info, open_bag

    opened = open_bag(bag)
    if opened.metadata is not None:  # closed properly: the metadata lists the topics
        present = {t["topic_metadata"]["name"]
                   for t in opened.metadata.get("topics_with_message_count", [])}
        meta = opened.metadata
    else:  # not closed: scan (and warn) once
        scanned = info(opened)
        present = {t.name for t in scanned.topics}
        meta = scanned
    need = _robot_topics("master")["js"]
    if need not in present:
        raise DataError(f"bag {str(bag)!r} has no {need} topic (has: {sorted(present)}); "
                        "it is not a recording of the master-slave graph")
    robots = [r for r in ROBOTS if _robot_topics(r)["js"] in present]
    wanted = [t for r in robots for t in _robot_topics(r).values() if t in present]
    if DIAG_TOPIC in present:
        wanted.append(DIAG_TOPIC)
    rows, labels = _read_topics(str(bag), wanted, workers, skip_corrupt)
    js = np.asarray(rows[_robot_topics("master")["js"]], dtype=float)
    if len(js) < 2:
        raise DataError(f"bag {str(bag)!r} holds fewer than 2 master samples")
    h_ns = int(round(np.median(np.diff(js[:, 0]))))
    n1 = int(round(js[:, 0].max() / h_ns)) + 1
    traces = {}
    for r in robots:
        tp = _robot_topics(r)
        traces[r] = RobotTrace(theta=_place(rows[tp["js"]], n1, (1, 2), h_ns, stamp=True),
                               dtheta=_place(rows[tp["js"]], n1, (3, 4), h_ns, stamp=True),
                               tau_cmd=_place(rows.get(tp["cmd"], np.empty((0, 3))), n1, (1, 2)),
                               tau_app=_place(rows.get(tp["app"], np.empty((0, 3))), n1, (1, 2)))
    diag = (_place(rows[DIAG_TOPIC], n1, tuple(range(1, 1 + len(labels))))
            if labels else np.zeros((n1, 0)))
    scenario = _run_config(meta)
    changes = ()
    if CHANGES_TOPIC in present:  # live gain changes (marked on the figures)
        from ros_fdsmc.analysis.param_changes import read_changes
        changes = read_changes(bag)
    return SimResult(t=np.arange(n1) * (h_ns * 1e-9), master=traces["master"],
                     slave=traces.get("slave"), diagnostics=diag, diagnostic_labels=labels,
                     scenario=scenario, param_changes=changes)


def _decode(bag: str, topics: list[str],
            skip_corrupt: bool = False) -> tuple[dict[str, np.ndarray], tuple[str, ...]]:
    """Decode ``topics`` of ``bag`` into one float array per topic (column 0: stamp or k)."""
    from ros_fdsmc.bag import read_messages

    rows: dict[str, list] = {t: [] for t in topics}
    labels: tuple[str, ...] = ()
    for topic, _typ, _stamp, msg in read_messages(bag, topics, skip_corrupt=skip_corrupt):
        if topic.endswith("joint_states"):
            s = msg.header.stamp
            rows[topic].append((s.sec * 1_000_000_000 + s.nanosec, *msg.position,
                                *msg.velocity))
        else:
            rows[topic].append(tuple(msg.data))
            if topic == DIAG_TOPIC and not labels and msg.layout.dim:
                labels = tuple(msg.layout.dim[0].label.split(",")[1:])
    return {t: np.asarray(v, dtype=float) for t, v in rows.items()}, labels


def _read_topics(bag: str, topics: list[str], workers: int | None,
                 skip_corrupt: bool = False):
    """:func:`_decode` split over processes, one share of the topics each."""
    import os
    import warnings

    n = min(len(topics), workers or os.cpu_count() or 1)
    if n <= 1:
        return _decode(bag, topics, skip_corrupt)
    from concurrent.futures import ProcessPoolExecutor

    shares = [topics[i::n] for i in range(n)]
    rows: dict[str, np.ndarray] = {}
    labels: tuple[str, ...] = ()
    with warnings.catch_warnings(), ProcessPoolExecutor(max_workers=n) as ex:
        for part, lab in ex.map(_decode, [bag] * n, shares, [skip_corrupt] * n):
            rows.update(part)
            labels = labels or lab
    return rows, labels


def _place(rows: np.ndarray, n1: int, cols: tuple[int, ...], h_ns: int | None = None,
           stamp: bool = False) -> np.ndarray:
    """Put each row at its sample index (column 0: ``k``, or a stamp in ns); NaN where absent."""
    out = np.full((n1, len(cols)), np.nan)
    a = np.asarray(rows, dtype=float)
    if a.size == 0:
        return out
    k = np.rint(a[:, 0] / h_ns).astype(np.int64) if stamp else np.rint(a[:, 0]).astype(np.int64)
    ok = (k >= 0) & (k < n1)
    out[k[ok]] = a[ok][:, list(cols)]
    return out


def _run_config(meta: Any) -> dict[str, Any]:
    """The stored run configuration, from a BagInfo or the raw metadata mapping."""
    cfg = getattr(meta, "run_config", None)
    if isinstance(cfg, dict):
        return cfg
    custom = (meta.get("custom_data") if isinstance(meta, dict)
              else getattr(meta, "custom_data", None)) or {}
    try:
        return json.loads(custom.get("run_config", "{}"))
    except (TypeError, ValueError):
        return {}
