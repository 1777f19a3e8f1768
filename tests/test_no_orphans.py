"""SIGKILL of a ``ros-fdsmc`` process leaves none of its processes alive within 5 s.

Reference: the kernel's process table (``/proc/PID/stat``: parent pid, state); the
descendants of the killed process are taken while it runs (pool workers, the multiprocessing
resource tracker, node containers, the recorder).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

GRACE_S = 5.0


def _parents() -> dict[int, int]:
    out = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if fields[0] != "Z":  # a zombie is dead, only not reaped yet
                out[int(d.name)] = int(fields[1])
    return out


def descendants(pid: int) -> set[int]:
    """Every live process below ``pid``."""
    parents, found, todo = _parents(), set(), [pid]
    while todo:
        p = todo.pop()
        kids = {c for c, pp in parents.items() if pp == p}
        todo += kids - found
        found |= kids
    return found


def alive(pids: set[int]) -> set[int]:
    return set(_parents()) & pids


def _kill_and_wait(proc: subprocess.Popen, want: int, timeout: float) -> tuple[set, set]:
    deadline = time.monotonic() + timeout
    kids: set[int] = set()
    while len(kids) < want:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        assert time.monotonic() < deadline, f"only {len(kids)} child processes appeared"
        time.sleep(0.2)
        kids = descendants(proc.pid)
    time.sleep(1.0)
    kids = descendants(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    end = time.monotonic() + GRACE_S
    while alive(kids) and time.monotonic() < end:
        time.sleep(0.1)
    left = alive(kids)
    for p in left:  # never leave them behind, even when the test fails
        try:
            os.kill(p, signal.SIGKILL)
        except OSError:
            pass
    return kids, left


def test_killed_atlas_leaves_no_worker(tmp_path):
    """A local atlas with 2 pool workers (and the resource tracker): SIGKILL of the atlas
    process, and within 5 s none of them is left."""
    cmd = [sys.executable, "-m", "ros_fdsmc", "atlas", "--axis", "uncertainty=0:0.6:4",
           "--samples", "3", "--controllers", "fdsmc", "--duration", "20", "--quiet",
           "--chunk", "1", "--workers", "2", "--out", str(tmp_path / "atlas")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    kids, left = _kill_and_wait(proc, 3, timeout=120)
    assert len(kids) >= 3 and not left, (kids, left)


@pytest.mark.graph
def test_killed_launcher_leaves_no_node(tmp_path, domain_id):
    """``ros-fdsmc run --bag``: SIGKILL of the launcher, and within 5 s neither the graph's
    container nor the recorder is left."""
    cmd = [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", "60",
           "--bag", str(tmp_path / "bag"), "--domain-id", str(domain_id)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    kids, left = _kill_and_wait(proc, 2, timeout=120)
    assert len(kids) >= 2 and not left, (kids, left)
