"""The namespace test hosts: unique names, and namespaces of a dead run are cleaned up."""

import subprocess

import pytest

from ros_fdsmc.testhosts import NAME_RE, TestHosts, can_make_namespaces, list_namespaces

ok, why = can_make_namespaces()
pytestmark = pytest.mark.skipif(not ok, reason=why)


def _dead_pid() -> int:
    """The pid of a process that has exited (and was reaped)."""
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


def test_names_are_unique_and_torn_down():
    """Two instances in one process get different namespaces and links (which the old
    machine-wide ``fdsmc{pid % 10000}_a`` names could not), and both are gone after exit."""
    with TestHosts() as one, TestHosts() as two:
        assert set(one.names).isdisjoint(two.names)
        assert all(NAME_RE.match(n) for n in (*one.names, *two.names))
        present = set(list_namespaces())
        assert set(one.names) | set(two.names) <= present
        for host in (one, two):
            for ns, addr in zip(host.names, host.addrs, strict=True):
                r = subprocess.run(["ip", "netns", "exec", ns, "ip", "-o", "addr"],
                                   capture_output=True, text=True, check=True)
                assert f"inet {addr}/24" in r.stdout
    left = set(list_namespaces())
    assert left.isdisjoint((*one.names, *two.names))


def test_stale_namespaces_of_a_dead_run_are_removed():
    """A namespace named for a pid that no longer exists (a crashed run) is deleted when the
    next TestHosts starts; one of a live pid (a run beside this one) is left alone."""
    stale = f"fdsmc{_dead_pid()}xdead00_a"
    live = TestHosts()
    live_ns = f"{live.prefix}a"  # this process is alive
    subprocess.run(["ip", "netns", "add", stale], check=True, capture_output=True)
    subprocess.run(["ip", "netns", "add", live_ns], check=True, capture_output=True)
    try:
        with TestHosts():
            present = set(list_namespaces())
            assert stale not in present
            assert live_ns in present
    finally:
        for ns in (stale, live_ns):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
