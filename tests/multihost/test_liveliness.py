"""Liveliness and configuration check of a split run (``docs/multihost.md``, *Liveliness*).

The rules (:class:`ros_fdsmc.nodes.part_watch.PartWatch`, the fingerprint) are tested without
DDS; the behaviour on the network-namespace test hosts (root only): a part started with other
options refuses, naming the first option that differs; a node killed in one part stops every
part, each naming the node; a link cut longer than the heartbeat loss time fails on both hosts
with one clear line.

Wall-clock bounds are measured from the event (the kill, the cut, the start of the later
part) and carry margins for this loaded 2-core machine, stated where they are asserted.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros_fdsmc.launch import GraphOptions, plan_part
from ros_fdsmc.launch.liveliness import fingerprint
from ros_fdsmc.protocol.parts import (
    EXIT_MISMATCH,
    HEARTBEAT_LOSS_S,
    PartWatch,
    first_difference,
)
from ros_fdsmc.testhosts import TestHosts, can_make_namespaces

_OK, _WHY = can_make_namespaces()
needs_netns = pytest.mark.skipif(not _OK, reason=f"cannot make test hosts: {_WHY}")
PART_A = "clock,master,relay-master,master-pd"
PART_B = "slave,relay-slave,controller"


def _fp(**kw) -> list[list[str]]:
    opts = GraphOptions(only=("clock",), **kw)
    return fingerprint(opts, opts.build_scenario())


# -- the rules, no DDS ---------------------------------------------------------------------
def test_fingerprint_names_first_difference(tmp_path):
    """Equal options: no difference; each changed option is the one named; a --params file
    is named by the first parameter it changes, not by its path."""
    base = _fp(duration=2.0)
    assert first_difference(base, _fp(duration=2.0)) == ("", "", "")
    assert first_difference(base, _fp(duration=3.0))[:3] == ("--duration", "2.0", "3.0")
    assert first_difference(base, _fp(duration=2.0, window=32))[0] == "--window"
    assert first_difference(base, _fp(duration=2.0, controller="fdsmc"))[0] == "--controller"
    f1, f2 = tmp_path / "a.yaml", tmp_path / "sub.yaml"
    f1.write_text("master_pd:\n  ros__parameters:\n    K_p: 4.0\n")  # the default value
    f2.write_text("master_pd:\n  ros__parameters:\n    K_p: 5.0\n")
    assert first_difference(base, _fp(duration=2.0, params=(str(f1),))) == ("", "", "")
    key, ours, theirs = first_difference(base, _fp(duration=2.0, params=(str(f2),)))
    assert key.startswith("scenario.") and "K_p" in key and (ours, theirs) == ("4.0", "5.0")


def test_part_watch_rules():
    """Mismatch -> exit 2 naming the option; abort -> exit 1 naming the node; heartbeat loss
    only for announced peers that did not say bye, after exactly ``loss_s``."""
    fp = _fp(duration=2.0)
    w = PartWatch("a", fp, loss_s=10.0)
    assert w.on_part({"kind": "announce", "part": "a", "fingerprint": []}, 0.0) is None  # own
    assert w.on_part({"kind": "announce", "part": "b", "fingerprint": fp}, 0.0) is None
    assert w.check(10.0) is None
    v = w.check(10.01)
    assert v.status == 1 and "lost part b: no heartbeat for 10 s" in v.message
    w.on_heartbeat({"part": "b"}, 10.0)
    assert w.check(19.9) is None
    w.on_part({"kind": "bye", "part": "b"}, 11.0)
    assert w.check(100.0) is None
    v = w.on_part({"kind": "announce", "part": "c", "fingerprint": _fp(duration=5.0)}, 0.0)
    assert v.status == EXIT_MISMATCH and "--duration = 5.0" in v.message and "2.0" in v.message
    v = w.on_part({"kind": "abort", "part": "c", "node": "controller", "why": "signal 9"}, 0.0)
    assert v.status == 1 and v.node == "controller" and "'controller'" in v.message
    v = w.on_part({"kind": "vanished", "part": "d", "why": "its launcher died"}, 0.0)
    assert v.status == 1 and v.node == "d" and "part d vanished (its launcher died)" in v.message


def test_part_watch_agreement_needs_every_remote_node():
    """Complete only when agreeing peers announced every remote node; a differing peer's
    nodes never count."""
    fp = _fp(duration=2.0)
    w = PartWatch("a", fp, remote=("controller", "relay_slave", "recorder"))
    assert not w.complete
    w.on_part({"kind": "announce", "part": "b", "nodes": ["controller"], "fingerprint": fp}, 0.0)
    assert not w.complete
    w.on_part({"kind": "announce", "part": "c", "nodes": ["relay_slave", "recorder"],
               "fingerprint": _fp(duration=3.0)}, 0.0)
    assert not w.complete  # c differs: refused, its nodes are not agreed
    w.peer_watches = 3  # b, c and d discovered by node name; d has not announced yet
    assert w.state() == {"complete": False, "unannounced": 1, "peers": ["b", "c"]}
    w.on_part({"kind": "announce", "part": "d", "nodes": ["relay_slave", "recorder"],
               "fingerprint": fp}, 0.0)
    assert w.complete and w.state()["complete"]


def test_whole_graph_has_no_watch():
    opts = GraphOptions(duration=1.0)
    assert not plan_part(opts, opts.build_scenario()).split


# -- on this host (no namespaces) -----------------------------------------------------------
@pytest.mark.graph
def test_part_whose_launcher_is_killed_is_lost_at_once(tmp_path, domain_id):
    """Both parts on this host, same domain, 120 s: SIGKILL of part b's launcher 12 s after
    the start (or once both watches agreed, if later). Part a exits 1 within 10 s
    (``HEARTBEAT_LOSS_S``, the documented bound; part b's watch tells it at once, so it is
    well inside), naming part b (its nodes) as vanished, long before the 30 s stall
    timeout."""
    common = [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", "120",
              "--no-bag", "--domain-id", str(domain_id), "--peer-timeout", "60"]
    a = subprocess.Popen([*common, "--only", "master,relay-master,master-pd,clock",
                          "--log-dir", str(tmp_path / "a")], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    b = subprocess.Popen([*common, "--only", PART_B, "--log-dir", str(tmp_path / "b")],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 120
        time.sleep(12.0)
        # at least 12 s, and part b's watch announced (a loaded machine may take longer
        # to start; a part that never announced is a missing peer, not a vanished one)
        while not (_agreed(tmp_path / "a") and _agreed(tmp_path / "b")):
            assert time.monotonic() < end, "the parts never agreed"
            assert a.poll() is None and b.poll() is None, "a part exited early"
            time.sleep(0.05)
        t_kill = time.monotonic()
        b.send_signal(signal.SIGKILL)
        rc, err, t_exit = _wait_exit(a, 60)
    finally:
        for p in (a, b):
            if p.poll() is None:
                p.kill()
    print(f"part a exited {t_exit - t_kill:.2f} s after the kill: {err.strip()}")
    assert rc == 1, err
    assert t_exit - t_kill < HEARTBEAT_LOSS_S, (t_exit - t_kill, err)
    assert "vanished" in err and "[slave,relay-slave,controller]" in err, err
    assert "no progress" not in err


# -- on the test hosts ---------------------------------------------------------------------
def _start(hosts: TestHosts, host: int, *args: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--controller", "pd",
           "--discovery", "subnet", "--no-bag", "--compose", "none", *args]
    return hosts.run(host, cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _progress(logdir: Path) -> int:
    try:
        return int((logdir / "progress").read_text() or -1)
    except (OSError, ValueError):
        return -1


def _agreed(logdir: Path) -> bool:
    try:
        return bool(json.loads((logdir / "agreed.json").read_text()).get("complete"))
    except (OSError, ValueError):
        return False


def _wait_exit(p: subprocess.Popen, timeout: float) -> tuple[int, str, float]:
    """(status, stderr, monotonic time of the exit as seen by polling every 20 ms)."""
    end = time.monotonic() + timeout
    while p.poll() is None and time.monotonic() < end:
        time.sleep(0.02)
    if p.poll() is None:
        p.kill()
    _o, err = p.communicate()
    return p.returncode, err, time.monotonic()


@needs_netns
@pytest.mark.graph
def test_mismatched_part_refuses(tmp_path, domain_id):
    """Part b is started with --duration 3, part a with 2: both exit 2 naming ``--duration``
    and both values. Bound: 5 s after the watch of the later part logged that it started
    (its DDS discovery and the peer's announcement inside that bound), +3 s margin for the
    loaded machine and the nodes' stop (``STOP_GRACE_S``) — asserted < 8 s."""
    common = ("--domain-id", str(domain_id), "--peer-timeout", "40")
    with TestHosts() as hosts:
        a = _start(hosts, 0, *common, "--duration", "2", "--only", PART_A,
                   "--log-dir", str(tmp_path / "a"))
        b = _start(hosts, 1, *common, "--duration", "3", "--only", PART_B,
                   "--log-dir", str(tmp_path / "b"))
        results = [_wait_exit(p, 90) for p in (a, b)]
    started = max((tmp_path / d / "fingerprint.json").stat().st_mtime for d in "ab")
    for (rc, err, _t), d in zip(results, "ab", strict=True):
        assert rc == 2, err
        assert "--duration" in err and "2.0" in err and "3.0" in err, err
        refused = (tmp_path / d / "watch.error").stat().st_mtime
        print(f"part {d} refused {refused - started:.2f} s after the later part's start")
        assert refused - started < 8.0, (d, refused - started)


@needs_netns
@pytest.mark.graph
def test_node_killed_in_one_part_stops_every_part(tmp_path, domain_id):
    """SIGKILL of ``controller`` in part b mid-run, once the watches agreed: both parts exit 1
    and name the node. Bound:
    part a's watch decides to stop within 3 s of the kill (+1 s margin under load: asserted
    < 4 s); both launchers have exited within that plus the nodes' stop grace
    (``STOP_GRACE_S`` = 3 s) plus the notification wait (1.5 s): asserted < 9 s."""
    dir_a, dir_b = tmp_path / "a", tmp_path / "b"
    common = ("--duration", "60", "--domain-id", str(domain_id), "--peer-timeout", "40")
    with TestHosts() as hosts:
        a = _start(hosts, 0, *common, "--only", PART_A, "--log-dir", str(dir_a))
        b = _start(hosts, 1, *common, "--only", PART_B, "--log-dir", str(dir_b))
        try:
            end = time.monotonic() + 90
            # mid-run, once both watches agreed (before that, a part learns of a dead peer
            # only from the stall timeout: the watches may not have discovered each other)
            while not (_progress(dir_a) > 200 and _progress(dir_b) > 200
                       and _agreed(dir_a) and _agreed(dir_b)):
                assert time.monotonic() < end, "the split graph never stepped or agreed"
                assert a.poll() is None and b.poll() is None, "a part exited early"
                time.sleep(0.05)
            pid = json.loads((dir_b / "pids.json").read_text())["controller"]
            t_kill, wall_kill = time.monotonic(), time.time()
            os.kill(pid, signal.SIGKILL)
            results = [_wait_exit(p, 30) for p in (a, b)]
        finally:
            for p in (a, b):
                if p.poll() is None:
                    p.kill()
    for rc, err, t_exit in results:
        assert rc == 1, err
        assert "'controller'" in err, err
        assert t_exit - t_kill < 9.0, t_exit - t_kill
    decided = (dir_a / "watch.error").stat().st_mtime - wall_kill
    print(f"host a decided {decided:.2f} s after the kill; exits "
          f"{', '.join(f'{t - t_kill:.2f}' for _r, _e, t in results)} s after it")
    assert decided < 4.0, decided
    assert "of part" in results[0][1] and "died" in results[0][1]


@needs_netns
@pytest.mark.graph
@pytest.mark.slow
def test_link_cut_past_lease_fails_clearly(tmp_path, domain_id):
    """The link goes down for 30 s (past the DDS lease, 20 s) with the default stall timeout
    (30 s): the run does not try to resume; both parts exit 1 with "no heartbeat for 10 s".
    Each watch decides after ``HEARTBEAT_LOSS_S`` (10 s) of the cut: asserted between 10 - 0.5 s
    (the last heartbeat can be one period, 0.25 s, older than the cut; file times) and
    10 + 4 s (margin: the watch's poll, a loaded machine); the
    launchers exit within 10 + 15 s (the nodes' stop grace of 3 s and process teardown took
    up to 9 s more under a full test suite beside a soak). Nothing is ever finished with a
    different result."""
    dir_a, dir_b = tmp_path / "a", tmp_path / "b"
    common = ("--duration", "120", "--domain-id", str(domain_id), "--peer-timeout", "40")
    with TestHosts() as hosts:
        a = _start(hosts, 0, *common, "--only", PART_A, "--log-dir", str(dir_a))
        b = _start(hosts, 1, *common, "--only", PART_B, "--log-dir", str(dir_b))
        try:
            end = time.monotonic() + 90
            # mid-run, once both watches agreed (before that, a part learns of a dead peer
            # only from the stall timeout: the watches may not have discovered each other)
            while not (_progress(dir_a) > 200 and _progress(dir_b) > 200
                       and _agreed(dir_a) and _agreed(dir_b)):
                assert time.monotonic() < end, "the split graph never stepped or agreed"
                time.sleep(0.05)
            t_cut, wall_cut = time.monotonic(), time.time()
            hosts.link(False)
            results = [_wait_exit(p, 40) for p in (a, b)]
            time.sleep(max(0.0, t_cut + 30.0 - time.monotonic()))  # the cut lasts 30 s
            hosts.link(True)
        finally:
            for p in (a, b):
                if p.poll() is None:
                    p.kill()
    decided = [(d / "watch.error").stat().st_mtime - wall_cut for d in (dir_a, dir_b)]
    print(f"decided {', '.join(f'{t:.2f}' for t in decided)} s, exited "
          f"{', '.join(f'{t - t_cut:.2f}' for _r, _e, t in results)} s into the cut")
    for (rc, err, t_exit), t_decided in zip(results, decided, strict=True):
        assert rc == 1, err
        assert f"no heartbeat for {HEARTBEAT_LOSS_S:g} s" in err, err
        assert HEARTBEAT_LOSS_S - 0.5 <= t_decided < HEARTBEAT_LOSS_S + 4.0, t_decided
        assert t_exit - t_cut < HEARTBEAT_LOSS_S + 15.0, t_exit - t_cut
