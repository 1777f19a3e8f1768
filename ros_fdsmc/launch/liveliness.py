"""The launcher's side of the parts' liveliness and configuration check (no rclpy).

Every part of a split run (``docs/multihost.md``, *Liveliness*) starts one more process, the
*part watch* (:mod:`ros_fdsmc.nodes.part_watch`, process name :data:`WATCH`). This module
builds its command line and the run's *fingerprint* (:func:`fingerprint`: every scenario
option and every resolved scenario parameter, in a fixed order), tells the watch when a node
of this part died (:func:`notify_peers`), and turns the watch's exit into the run's error
(:func:`watch_error`).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

from ros_fdsmc.errors import GraphError, NodeDiedError, ParameterError
from ros_fdsmc.launch.options import GraphOptions, Part
from ros_fdsmc.protocol.parts import EXIT_MISMATCH
from ros_fdsmc.protocol.status import read_status, write_status
from ros_fdsmc.protocol.topology import PROTOCOL_VERSION, RECORDER
from ros_fdsmc.sim.scenario import Scenario

#: Process name (log, ``pids.json``) of the part watch.
WATCH = "watch"
#: Status file the watch writes once the peers' fingerprints agree (in the part's workdir).
AGREED = "agreed.json"
#: Wall seconds a finished part waits for announcements when no discovered part watch is
#: unannounced (its remote nodes may be the user's own, which announce nothing).
AGREE_GRACE_S = 1.0
#: Wall seconds the launcher of a part whose node died waits for the watch to tell the peers.
NOTIFY_WAIT_S = 1.5


def _flatten(prefix: str, value: Any, out: list[list[str]]) -> None:
    if isinstance(value, dict):
        for key in value:
            _flatten(f"{prefix}.{key}" if prefix else str(key), value[key], out)
    else:
        out.append([prefix, repr(value)])


def fingerprint(opts: GraphOptions, sc: Scenario) -> list[list[str]]:
    """``[[option, repr(value)], ...]``: what every part of a run must agree on.

    First the command-line options that shape the run (``--scenario``, ``--controller``,
    ``--delay-placement``, ``--duration``, ``--L``, ``--window``, ``--clock-stride``, whether
    the run is recorded, the protocol version), then every parameter of the resolved
    scenario (``scenario.master.params.l1``, ...: what the ``--params`` files resolve to, so a
    file with a different content is named by the first parameter it changes, and file paths,
    which differ between hosts, do not matter).
    """
    out = [["--scenario", repr(opts.scenario)], ["--controller", repr(opts.controller)],
           ["--delay-placement", repr(opts.delay_placement)],
           ["--duration", repr(float(sc.duration))],
           ["--L", repr(None if opts.L is None else float(opts.L))],
           ["--window", repr(opts.window)], ["--clock-stride", repr(opts.clock_stride)],
           ["recorded (--bag / --no-bag)", repr(opts.recorded)],
           ["protocol_version", repr(PROTOCOL_VERSION)]]
    _flatten("scenario", sc.to_dict(), out)
    return out


def part_label(part: Part) -> str:
    """``host:pid [node,node,...]``: how a part names itself to its peers."""
    nodes = list(part.local) + ([RECORDER] if part.recorder else [])
    return (f"{socket.gethostname()}:{os.getpid()} "
            f"[{','.join(n.replace('_', '-') for n in nodes)}]")


def watch_command(part: Part, opts: GraphOptions, sc: Scenario, workdir: Path) -> list[str]:
    """Command line of the part watch (its fingerprint goes through a JSON file)."""
    path = workdir / "fingerprint.json"
    nodes = list(part.local) + ([RECORDER] if part.recorder else [])
    # the nodes other parts announce: an --external node is the user's own, with no watch
    external = {e.replace("-", "_") for e in opts.external}
    remote = [n for n in part.remote if n not in external]
    write_status(path, {"label": part_label(part), "fingerprint": fingerprint(opts, sc),
                        "nodes": nodes, "remote": remote})
    return [sys.executable, "-m", "ros_fdsmc.nodes.part_watch", "--config", str(path),
            "--abort", str(workdir / "abort.json"), "--error", str(workdir / "watch.error"),
            "--agreed", str(workdir / AGREED)]


def notify_peers(procs: dict[str, subprocess.Popen], workdir: Path, node: str, why: str) -> None:
    """A node of this part died: ask the watch to tell the peers, and wait (at most
    :data:`NOTIFY_WAIT_S`) until it has (it exits once its peers acknowledged)."""
    watch = procs.get(WATCH)
    if watch is None or watch.poll() is not None:
        return
    write_status(workdir / "abort.json", {"node": node, "why": why})
    try:
        watch.wait(timeout=NOTIFY_WAIT_S)
    except subprocess.TimeoutExpired:
        pass


def peers_agreed(workdir: Path, finished_s: float) -> bool:
    """Whether a part whose nodes finished ``finished_s`` wall seconds ago may end with
    success: its watch saw every remote node announced by agreeing peers, or no part watch it
    discovered is unannounced and :data:`AGREE_GRACE_S` has passed (the remote nodes are the
    user's own)."""
    state = read_status(workdir / AGREED, {}) or {}
    if state.get("complete"):
        return True
    return "unannounced" in state and not state["unannounced"] and finished_s >= AGREE_GRACE_S


def watch_error(workdir: Path, rc: int, log_tail: str) -> GraphError | ParameterError:
    """The run's error from the watch's exit status ``rc`` and its error file."""
    info = read_status(workdir / "watch.error", {}) or {}
    msg = info.get("message") or f"the part watch exited with status {rc}"
    if rc == EXIT_MISMATCH:
        return ParameterError(msg)
    return NodeDiedError(msg, info.get("node") or WATCH, log_tail)

