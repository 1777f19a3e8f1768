"""The graph's own invariants in a recorded bag (``docs/protocol.md``), for ``verify``.

A bag whose run configuration has a ``protocol_version`` (what ``ros-fdsmc run`` records) must
hold, on each lockstep stream (``/<robot>/joint_states``, ``/<robot>/tau_cmd``,
``/<robot>/tau_applied``, ``/controller/diagnostics``):

- one message per sample index, the indices contiguous from 0 (``0 .. n`` once the run is
  complete: a bag cut short may stop early, never skip or repeat);
- the bag stamp ``k h_ns`` (``h_ns`` the control period in integer ns), and the message's own
  index equal to it (``header.stamp`` of a JointState, ``data[0]`` of an array);
- ``/slave/tau_applied`` ``[k, tau1, tau2, j]``: ``j = -1`` with zero torque, or ``0 <= j <=
  k`` and ``(tau1, tau2)`` exactly those of ``/slave/tau_cmd`` sample ``j``; the master's
  ``tau_applied[k]`` is ``tau_cmd[k - d]`` (``d`` its delay in samples, zero before).

:func:`protocol_problems` names the first violation per stream (decoding with rosbags, no
rclpy).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from ros_fdsmc.bag.metadata import Bag
from ros_fdsmc.bag.reader import read_raw
from ros_fdsmc.bag.typestore import jazzy_typestore

#: The lockstep streams a graph bag may hold.
STREAMS = ("/master/joint_states", "/slave/joint_states", "/master/tau_cmd", "/slave/tau_cmd",
           "/master/tau_applied", "/slave/tau_applied", "/controller/diagnostics")


def _period_ns(config: Mapping[str, Any]) -> int | None:
    try:
        h = float(config["control_period"])
    except (KeyError, TypeError, ValueError):
        return None
    return round(h * 1e9) if math.isfinite(h) and h > 0 else None


def _index(msgtype: str, msg: Any, h_ns: int) -> float:
    """The sample index a message carries (NaN if it has none)."""
    if msgtype.endswith("JointState"):
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        return ns / h_ns if ns % h_ns == 0 else math.nan
    return float(msg.data[0]) if len(msg.data) else math.nan


def _streams(path: str | Path | Bag, topics: list[str]) -> Iterator[tuple[str, str, int, Any]]:
    store = jazzy_typestore()
    for topic, msgtype, stamp, raw in read_raw(path, topics):
        try:
            msg = store.deserialize_cdr(bytes(raw), msgtype)
        except Exception:  # noqa: BLE001 - undecodable: a violation, reported by the caller
            msg = None
        yield topic, msgtype, stamp, msg


def protocol_problems(path: str | Path | Bag, config: Mapping[str, Any] | None,
                      topics: list[str]) -> list[str]:
    """The first violation of each lockstep stream of a graph bag (empty: none, or not a
    graph bag: no ``protocol_version`` in ``config``)."""
    if not config or "protocol_version" not in config:
        return []
    h_ns = _period_ns(config)
    if h_ns is None:
        return ["protocol: the run configuration has no valid control_period"]
    present = [t for t in STREAMS if t in topics]
    if not present:
        return []
    n_steps = config.get("n_steps")
    nxt = dict.fromkeys(present, 0)
    first: dict[str, str] = {}
    values: dict[str, list[tuple[float, ...]]] = {"/slave/tau_cmd": [], "/master/tau_cmd": []}
    applied: dict[str, list[tuple[float, ...]]] = {"/slave/tau_applied": [],
                                                   "/master/tau_applied": []}
    for topic, msgtype, stamp, msg in _streams(path, present):
        if topic in first:
            continue
        k = nxt[topic]
        where = f"protocol: {topic} message #{k}"
        if msg is None:
            first[topic] = f"{where} cannot be decoded as {msgtype}"
            continue
        idx = _index(msgtype, msg, h_ns)
        if stamp != k * h_ns or idx != k:
            why = ("repeats sample " if 0 <= idx < k else "is sample ") + f"{idx:g}"
            first[topic] = (f"{where} {why} (bag stamp {stamp} ns), expected sample {k} "
                            f"stamped {k * h_ns} ns: one message per index, contiguous")
            continue
        nxt[topic] = k + 1
        if topic in values:
            values[topic].append(tuple(float(v) for v in msg.data[1:3]))
        elif topic in applied:
            applied[topic].append(tuple(float(v) for v in msg.data[1:]))
    problems = list(first.values())
    if isinstance(n_steps, int):
        problems += [f"protocol: {t} holds samples 0 .. {nxt[t] - 1}, the run has 0 .. {n_steps}"
                     for t in present if t not in first and nxt[t] > n_steps + 1]
    problems += _applied_problems(applied, values, config)
    return problems


def _applied_problems(applied: Mapping[str, list[tuple[float, ...]]],
                      cmds: Mapping[str, list[tuple[float, ...]]],
                      config: Mapping[str, Any]) -> list[str]:
    """The first applied torque per robot that is not the command it names (or implies)."""
    out = []
    slave, cmd = applied["/slave/tau_applied"], cmds["/slave/tau_cmd"]
    for k, row in enumerate(slave):
        if len(row) < 3:
            break  # protocol 1: no j
        (t1, t2, j) = row[:3]
        ok = (j == -1 and t1 == 0.0 and t2 == 0.0) or (
            j == int(j) and 0 <= j <= k and (int(j) >= len(cmd) or cmd[int(j)] == (t1, t2)))
        if not ok:
            out.append(f"protocol: /slave/tau_applied sample {k} applies ({t1!r}, {t2!r}) as "
                       f"command {j:g}, which /slave/tau_cmd does not hold")
            break
    try:
        d = int(config["master"]["delay_steps"])
    except (KeyError, TypeError, ValueError):
        return out
    master, mcmd = applied["/master/tau_applied"], cmds["/master/tau_cmd"]
    for k, row in enumerate(master):
        want = (0.0, 0.0) if k < d else (mcmd[k - d] if k - d < len(mcmd) else None)
        if want is not None and tuple(row[:2]) != want:
            out.append(f"protocol: /master/tau_applied sample {k} is {tuple(row[:2])!r}, "
                       f"/master/tau_cmd sample {k - d} (delay {d}) is {want!r}")
            break
    return out
