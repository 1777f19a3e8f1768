"""Test hosts as Linux network namespaces joined by a veth pair (root only).

Used by the multi-host tests and the ``graph_rtf_two_hosts`` bench; never imports rclpy.

:class:`TestHosts` makes two namespaces joined by one veth pair, on a private /24 chosen by
the test and used only inside those namespaces, with a multicast route so that DDS SUBNET
discovery works between them. The machine's own namespace is never touched (its DDS stays on
loopback), and everything is torn down on exit, even on failure.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass, field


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


def _ip(*args: str, ns: str | None = None) -> None:
    cmd = (["ip", "netns", "exec", ns] if ns else []) + ["ip", *args]
    subprocess.run(cmd, check=True, capture_output=True, text=True)


@dataclass
class TestHosts:
    """Two test hosts ``a`` and ``b`` (namespaces) on ``10.<x>.<y>.0/24``, linked by veth."""

    __test__ = False  # not a test class (pytest collects names starting with Test)

    prefix: str = field(default_factory=lambda: f"fdsmc{os.getpid() % 10000}_")
    subnet: str = field(default_factory=lambda: f"10.213.{os.getpid() % 250}")
    names: tuple[str, str] = ()
    addrs: tuple[str, str] = ()

    def __enter__(self) -> TestHosts:
        self.names = (self.prefix + "a", self.prefix + "b")
        self.addrs = (f"{self.subnet}.1", f"{self.subnet}.2")
        self._veth = (self.prefix[:8] + "va", self.prefix[:8] + "vb")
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

    def run(self, host: int, cmd: list[str], **kw) -> subprocess.Popen:
        """Start ``cmd`` inside host ``host`` (0 or 1)."""
        return subprocess.Popen(["ip", "netns", "exec", self.names[host], *cmd], **kw)

    def __exit__(self, *exc) -> None:
        for ns in self.names:
            r = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True)
            for pid in r.stdout.split():
                subprocess.run(["kill", "-9", pid], capture_output=True)
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
