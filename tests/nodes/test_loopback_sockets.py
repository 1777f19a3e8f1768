"""With LOCALHOST discovery (the default) every socket of a running graph is bound to 127.0.0.1.

Reference: the kernel's own socket tables (``/proc/net/{udp,tcp,udp6,tcp6}``) matched to the
run's processes through their file descriptors (``/proc/PID/fd`` -> ``socket:[inode]``); the
launcher's ``pids.json`` names the processes.
"""

from __future__ import annotations

import json
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.graph


def _inodes(pid: int) -> set[str]:
    out = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            out.add(target[8:-1])
    return out


def _address(hex_addr: str) -> str:
    ip, port = hex_addr.split(":")
    if len(ip) == 8:
        return f"{socket.inet_ntoa(struct.pack('<I', int(ip, 16)))}:{int(port, 16)}"
    raw = bytes.fromhex(ip)
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
    return f"[{socket.inet_ntop(socket.AF_INET6, words)}]:{int(port, 16)}"


def bound_addresses(pids: set[int]) -> list[tuple[int, str, str]]:
    """``(pid, protocol, local address)`` of every UDP/TCP socket of ``pids``."""
    owner = {inode: pid for pid in pids for inode in _inodes(pid)}
    out = []
    for proto in ("udp", "tcp", "udp6", "tcp6"):
        for line in Path(f"/proc/net/{proto}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in owner:
                out.append((owner[fields[9]], proto, _address(fields[1])))
    return out


def test_graph_sockets_are_loopback_only(tmp_path, domain_id):
    """Mid-run, the graph's processes (container and recorder) have UDP sockets, and every
    one of them (and any TCP socket) is on 127.0.0.1."""
    logs = tmp_path / "logs"
    env = {k: v for k, v in os.environ.items() if k != "FASTRTPS_DEFAULT_PROFILES_FILE"}
    run = subprocess.Popen(
        [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", "30",
         "--bag", str(tmp_path / "bag"), "--log-dir", str(logs),
         "--domain-id", str(domain_id)], env=env, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (logs / "progress").is_file() or int(
                (logs / "progress").read_text() or -1) < 100:
            assert run.poll() is None, run.stderr.read()
            assert time.monotonic() < deadline, "the graph did not start"
            time.sleep(0.2)
        pids = set(json.loads((logs / "pids.json").read_text()).values())
        found = bound_addresses(pids)
    finally:
        run.terminate()
        run.wait(timeout=60)
    assert {p for p, proto, _ in found if proto == "udp"} == pids, found
    assert all(addr.startswith("127.0.0.1:") for _p, _proto, addr in found), found
