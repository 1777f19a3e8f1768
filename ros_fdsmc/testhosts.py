"""Test hosts as Linux network namespaces joined by a veth pair (root only).

Used by the multi-host tests and the ``graph_rtf_two_hosts`` bench; never imports rclpy.

:class:`TestHosts` makes two namespaces joined by one veth pair, on a private /24 chosen by
the test and used only inside those namespaces, with a multicast route so that DDS SUBNET
discovery works between them. The machine's own namespace is never touched (its DDS stays on
loopback), and everything is torn down on exit, even on failure.

Names are unique per instance and carry the owner's pid (``fdsmc<pid>x<token>_a``): two runs
side by side never collide, and namespaces left by a run that crashed or was killed (its pid
gone) are removed by :func:`cleanup_stale`, which every :class:`TestHosts` calls on entry.
"""

from __future__ import annotations

import os
import re
import secrets
import shutil
import subprocess
from dataclasses import dataclass, field

#: Namespace names this module creates: owner pid, a random token, the host letter.
NAME_RE = re.compile(r"^fdsmc(\d+)x([0-9a-f]{6})_[ab]$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def list_namespaces() -> list[str]:
    """Names of the machine's network namespaces (``ip netns list``)."""
    r = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True)
    return [line.split()[0] for line in r.stdout.splitlines() if line.strip()]


def _delete(ns: str) -> None:
    r = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True)
    for pid in r.stdout.split():
        subprocess.run(["kill", "-9", pid], capture_output=True)
    subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def cleanup_stale() -> list[str]:
    """Delete this module's namespaces whose owner process is gone; return their names.

    Namespaces of a live owner (another run beside this one) are left alone.
    """
    removed = []
    for ns in list_namespaces():
        m = NAME_RE.match(ns)
        if m and not _alive(int(m.group(1))):
            _delete(ns)
            removed.append(ns)
    return removed


def _unique_prefix() -> str:
    return f"fdsmc{os.getpid()}x{secrets.token_hex(3)}_"


def can_make_namespaces() -> tuple[bool, str]:
    """Whether this process can create network namespaces, and why not."""
    if os.geteuid() != 0:
        return False, "needs root to create network namespaces (ip netns add)"
    if shutil.which("ip") is None:
        return False, "needs iproute2's `ip`"
    probe = f"fdsmc_probe_{os.getpid()}"
    r = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if r.returncode != 0:
        return False, f"`ip netns add` failed: {r.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return True, ""


def can_netem() -> tuple[bool, str]:
    """Whether ``tc qdisc ... netem`` works here (test hosts possible and the kernel has
    ``sch_netem``), and why not."""
    ok, why = can_make_namespaces()
    if not ok:
        return ok, why
    if shutil.which("tc") is None:
        return False, "needs iproute2's `tc`"
    probe = f"fdsmc_netem_{os.getpid()}"
    subprocess.run(["ip", "netns", "add", probe], capture_output=True)
    try:
        subprocess.run(["ip", "netns", "exec", probe, "ip", "link", "add", "pa", "type",
                        "veth", "peer", "name", "pb"], capture_output=True)
        r = subprocess.run(["ip", "netns", "exec", probe, "tc", "qdisc", "add", "dev", "pa",
                            "root", "netem", "delay", "1ms"], capture_output=True, text=True)
    finally:
        subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    if r.returncode != 0:
        return False, ("the kernel has no netem qdisc (CONFIG_NET_SCH_NETEM): "
                       f"{r.stderr.strip()}")
    return True, ""


def _ip(*args: str, ns: str | None = None) -> None:
    cmd = (["ip", "netns", "exec", ns] if ns else []) + ["ip", *args]
    subprocess.run(cmd, check=True, capture_output=True, text=True)


@dataclass
class TestHosts:
    """Two test hosts ``a`` and ``b`` (namespaces) on ``10.<x>.<y>.0/24``, linked by veth."""

    __test__ = False  # not a test class (pytest collects names starting with Test)

    prefix: str = field(default_factory=_unique_prefix)
    subnet: str = field(default_factory=lambda: f"10.213.{secrets.randbelow(250) + 1}")
    names: tuple[str, str] = ()
    addrs: tuple[str, str] = ()

    def __enter__(self) -> TestHosts:
        cleanup_stale()
        self.names = (self.prefix + "a", self.prefix + "b")
        self.addrs = (f"{self.subnet}.1", f"{self.subnet}.2")
        token = self.prefix.rstrip("_")[-6:]  # interface names: at most 15 characters
        self._veth = (f"fv{token}a", f"fv{token}b")
        try:
            for ns in self.names:
                _ip("netns", "add", ns)
                _ip("link", "set", "lo", "up", ns=ns)
            _ip("link", "add", self._veth[0], "netns", self.names[0], "type", "veth",
                "peer", "name", self._veth[1], "netns", self.names[1])
            for ns, dev, addr in zip(self.names, self._veth, self.addrs, strict=True):
                _ip("addr", "add", f"{addr}/24", "dev", dev, ns=ns)
                _ip("link", "set", dev, "up", "multicast", "on", ns=ns)
                _ip("route", "add", "224.0.0.0/4", "dev", dev, ns=ns)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def link(self, up: bool) -> None:
        """Take the link between the hosts down or up (both ends)."""
        for ns, dev in zip(self.names, self._veth, strict=True):
            _ip("link", "set", dev, "up" if up else "down", ns=ns)
        if up:
            for ns, dev in zip(self.names, self._veth, strict=True):
                subprocess.run(["ip", "netns", "exec", ns, "ip", "route", "replace",
                                "224.0.0.0/4", "dev", dev], capture_output=True)

    def netem(self, *spec: str) -> None:
        """Shape both ends of the link with ``tc qdisc ... root netem SPEC`` (e.g. ``delay
        10ms 5ms loss 5% reorder 10%``): each direction gets the delay, jitter and loss."""
        for ns, dev in zip(self.names, self._veth, strict=True):
            subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "replace", "dev", dev,
                            "root", "netem", *spec], check=True, capture_output=True, text=True)

    def run(self, host: int, cmd: list[str], **kw) -> subprocess.Popen:
        """Start ``cmd`` inside host ``host`` (0 or 1)."""
        return subprocess.Popen(["ip", "netns", "exec", self.names[host], *cmd], **kw)

    def __exit__(self, *exc) -> None:
        for ns in self.names:
            _delete(ns)
