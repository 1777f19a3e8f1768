"""The node graph split over two test hosts (network namespaces joined by a veth pair).

Reference: the reference simulation ``ros_fdsmc.sim.simulate`` of the same scenario, which a
one-host graph run equals bit for bit (``tests/nodes/test_launcher.py``, ``docs/graph.md``):
the split run must equal it bit for bit too, assembled from both parts' records and read back
from the bag that the recorder on the second host wrote. Root only (``ip netns add``); DDS
SUBNET discovery (multicast) happens only inside the test's own namespaces.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ros_fdsmc.analysis.run_data import load_run
from ros_fdsmc.launch import read_records
from ros_fdsmc.protocol.assemble import assemble
from ros_fdsmc.protocol.topology import nodes_for
from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.testhosts import TestHosts, can_make_namespaces

pytestmark = pytest.mark.graph
_OK, _WHY = can_make_namespaces()
needs_netns = pytest.mark.skipif(not _OK, reason=f"cannot make test hosts: {_WHY}")

CONTROLLER = {"type": "pd", "delay_placement": "through-relay"}
PART_A = "clock,master,relay-master,master-pd"
PART_B = "slave,relay-slave,controller"


def _run(*args: str) -> list[str]:
    return [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--controller", "pd", *args]


def _start(hosts: TestHosts, host: int, *args: str) -> subprocess.Popen:
    return hosts.run(host, _run(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                     text=True)


def _finish(*procs: subprocess.Popen, timeout: float = 90) -> list[tuple[int, str, str]]:
    out = []
    for p in procs:
        try:
            o, e = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            o, e = p.communicate()
        out.append((p.returncode, o, e))
    return out


def _progress(logdir: Path) -> int:
    try:
        return int((logdir / "progress").read_text() or -1)
    except (OSError, ValueError):
        return -1


def _wait_for(cond, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)  # polling period under a deadline


def _tx_packets(hosts: TestHosts) -> int:
    dev = hosts._veth[0]
    path = f"/sys/class/net/{dev}/statistics/tx_packets"
    r = subprocess.run(["ip", "netns", "exec", hosts.names[0], "cat", path],
                       capture_output=True, text=True, check=True)
    return int(r.stdout)


def _assert_equals_reference(duration: float, dir_a: Path, dir_b: Path) -> None:
    sc = build_scenario("sync-nominal", duration=duration, controller=CONTROLLER)
    names_a = [n.replace("-", "_") for n in PART_A.split(",")]
    names_b = [n.replace("-", "_") for n in PART_B.split(",")]
    assert sorted(names_a + names_b) == sorted(s.name for s in nodes_for(sc))
    records = read_records(dir_a, names_a) | read_records(dir_b, names_b)
    assert all(int(r["rejected"]) == 0 for r in records.values())
    got, want = assemble(sc, records).columns(), simulate(sc).columns()
    for col, ref in want.items():
        assert np.array_equal(got[col], ref), col


@needs_netns
@pytest.mark.parametrize("discovery", ["subnet", "peers"])
def test_split_run_equals_one_host_run(tmp_path, discovery, domain_id):
    """Master side on host a, slave side and recorder on host b, 2 s: both parts exit 0,
    the trajectories assembled from both parts and the bag equal the reference bit for bit,
    and the data crossed the veth (thousands of packets, not shared memory)."""
    dom = domain_id
    bag = tmp_path / "bag"
    with TestHosts() as hosts:
        how = (["--discovery", "subnet"],) * 2 if discovery == "subnet" else (
            ["--peers", hosts.addrs[1]], ["--peers", hosts.addrs[0]])
        common = ("--duration", "2", "--domain-id", str(dom), "--peer-timeout", "40")
        a = _start(hosts, 0, *common, "--only", PART_A, "--log-dir", str(tmp_path / "a"), *how[0])
        b = _start(hosts, 1, *common, "--only", PART_B + ",recorder", "--bag", str(bag),
                   "--log-dir", str(tmp_path / "b"), *how[1])
        (rc_a, out_a, err_a), (rc_b, out_b, err_b) = _finish(a, b)
        tx = _tx_packets(hosts)
    assert rc_a == 0, err_a
    assert rc_b == 0, err_b
    assert "0 rejected" in out_a and "(all published)" in out_b
    assert tx > 2000
    _assert_equals_reference(2.0, tmp_path / "a", tmp_path / "b")
    ref = simulate(build_scenario("sync-nominal", duration=2.0, controller=CONTROLLER))
    res = load_run(bag)
    for robot in ("master", "slave"):
        for name in ("theta", "dtheta", "tau_cmd", "tau_app"):
            assert np.array_equal(getattr(getattr(res, robot), name),
                                  getattr(getattr(ref, robot), name)), (robot, name)


@needs_netns
def test_link_cut_stalls_and_resumes(tmp_path, domain_id):
    """veth down for 1.5 s mid-run: sim time stops on both hosts while the link is down,
    resumes after, and the run still equals the reference bit for bit with nothing rejected
    (nothing lost, duplicated or reordered). The stall check reads real progress on both
    hosts (a missing or half-written progress file is re-read, never taken as -1 = -1), so it
    cannot pass vacuously."""

    def progress(d: Path) -> int:
        deadline = time.monotonic() + 5.0
        while (k := _progress(d)) < 0:
            assert time.monotonic() < deadline, f"no readable progress in {d}"
            time.sleep(0.01)
        return k

    def stepping() -> bool:
        assert a.poll() is None and b.poll() is None, "a part ended before the cut"
        return _progress(dir_a) > 500 and _progress(dir_b) > 500

    dir_a, dir_b = tmp_path / "a", tmp_path / "b"
    # 30 s of sim time: at RTF ~4 a 10 s run was over (2.9 s) before part b's probe had
    # discovered /clock (~2.5 s after its start), so the cut never came mid-run (CI)
    common = ("--duration", "30", "--domain-id", str(domain_id), "--no-bag",
              "--discovery", "subnet")
    with TestHosts() as hosts:
        a = _start(hosts, 0, *common, "--only", PART_A, "--log-dir", str(dir_a))
        b = _start(hosts, 1, *common, "--only", PART_B, "--log-dir", str(dir_b))
        try:
            # both hosts' progress: part b's comes from its probe, whose /clock subscription
            # can be discovered well after the nodes' (a cut before that left b without any)
            _wait_for(stepping, 60, "the split graph to step on both hosts")
            hosts.link(False)
            time.sleep(0.5)  # let the progress files catch up with the stall
            stalled = progress(dir_a), progress(dir_b)
            time.sleep(1.0)  # the link stays down for this long
            assert (progress(dir_a), progress(dir_b)) == stalled
            hosts.link(True)
        finally:
            (rc_a, _, err_a), (rc_b, _, err_b) = _finish(a, b)
    assert rc_a == 0, err_a
    assert rc_b == 0, err_b
    assert 500 < stalled[0] < 30_000 and 500 < stalled[1] < 30_000  # mid-run, on both
    _assert_equals_reference(30.0, dir_a, dir_b)


@needs_netns
def test_link_cut_longer_than_stall_timeout_fails_clearly(tmp_path, domain_id):
    """The link stays down: both parts stop after --stall-timeout 3 s with one clear error
    ("no progress") and a non-zero exit, never a silently different result.

    Timing, measured from the moment the link is cut (not from the start, so a slow start-up
    on a busy machine does not count): no part gives up before the 3 s (lower bound 2.5 s:
    the last progress may predate the cut by a progress-file period), and both are gone
    within 3 s + the launcher's 3 s stop grace + 9 s of scheduling margin on a loaded 2-core
    machine (15 s)."""
    dir_a, dir_b = tmp_path / "a", tmp_path / "b"
    # (the wait for both hosts to step is 120 s: part b's progress comes from its probe, whose
    # /clock subscription was once not discovered within 60 s on a quiet machine)
    common = ("--duration", "30", "--domain-id", str(domain_id), "--no-bag",
              "--discovery", "subnet", "--stall-timeout", "3", "--peer-timeout", "10")
    with TestHosts() as hosts:
        a = _start(hosts, 0, *common, "--only", PART_A, "--log-dir", str(dir_a))
        b = _start(hosts, 1, *common, "--only", PART_B, "--log-dir", str(dir_b))
        try:
            _wait_for(lambda: _progress(dir_a) > 200 and _progress(dir_b) > 0, 120,
                      "the split graph to step on both hosts")
            hosts.link(False)
            t_cut = time.monotonic()
        finally:
            results = _finish(a, b, timeout=40)
        elapsed = time.monotonic() - t_cut
    assert 2.5 <= elapsed < 15.0, elapsed
    for rc, _out, err in results:
        assert rc == 1, err
        assert "no progress for 3 s" in err
