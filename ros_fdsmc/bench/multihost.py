"""Speed of the node graph split over two hosts: ``graph_rtf_two_hosts``.

The run of ``ros_fdsmc.bench.graph`` (10 s ``sync-nominal``, the default slave controller,
``/clock`` every :data:`~ros_fdsmc.bench.graph.CLOCK_STRIDE` samples, no recording) split over
two test hosts: network namespaces joined by a veth pair on a private /24 that exists only
inside them, with SUBNET discovery (multicast only on that veth). Host a runs
``clock, master, relay-master, master-pd``, host b ``slave, relay-slave, controller``; every
message between the sides crosses the veth over UDP. The real-time factor is the clock part's
(``/clock = t_0`` to ``t_n``, start-up and discovery excluded). Root only: without it the figure
is NaN with a note on stderr.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from functools import lru_cache
from pathlib import Path
from statistics import median

#: Simulated seconds per measurement (as ``graph_rtf``).
DURATION_S = 10.0
#: The two parts (``ros-fdsmc run --only``).
PARTS = ("clock,master,relay-master,master-pd", "slave,relay-slave,controller")
#: Wall seconds one measurement may take before it is abandoned.
RUN_TIMEOUT_S = 300.0


def _ip(*args: str, ns: str | None = None) -> None:
    cmd = (["ip", "netns", "exec", ns] if ns else []) + ["ip", *args]
    subprocess.run(cmd, check=True, capture_output=True, text=True)


class _TwoHosts:
    """Namespaces ``<prefix>a``/``<prefix>b`` on ``10.214.<x>.0/24``, torn down on exit."""

    def __init__(self) -> None:
        tag = os.getpid() % 10000
        self.names = (f"fdsmcb{tag}_a", f"fdsmcb{tag}_b")
        self.veth = (f"fdb{tag}va", f"fdb{tag}vb")
        self.addrs = (f"10.214.{tag % 250}.1", f"10.214.{tag % 250}.2")

    def __enter__(self) -> _TwoHosts:
        try:
            for ns in self.names:
                _ip("netns", "add", ns)
                _ip("link", "set", "lo", "up", ns=ns)
            _ip("link", "add", self.veth[0], "netns", self.names[0], "type", "veth",
                "peer", "name", self.veth[1], "netns", self.names[1])
            for ns, dev, addr in zip(self.names, self.veth, self.addrs, strict=True):
                _ip("addr", "add", f"{addr}/24", "dev", dev, ns=ns)
                _ip("link", "set", dev, "up", "multicast", "on", ns=ns)
                _ip("route", "add", "224.0.0.0/4", "dev", dev, ns=ns)
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        for ns in self.names:
            r = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True)
            for pid in r.stdout.split():
                subprocess.run(["kill", "-9", pid], capture_output=True)
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def namespaces_unavailable() -> str:
    """Why two test hosts cannot be made here ('' when they can)."""
    if os.geteuid() != 0:
        return "needs root to create network namespaces"
    if shutil.which("ip") is None:
        return "needs iproute2's `ip`"
    return ""


def _one_run(domain_id: int) -> float:
    from ros_fdsmc.bench.graph import CLOCK_STRIDE
    from ros_fdsmc.control.factory import CONTROLLERS
    from ros_fdsmc.nodes.launch import read_records

    controller = "fdsmc" if "fdsmc" in CONTROLLERS else "pd"
    work = Path(tempfile.mkdtemp(prefix="ros_fdsmc_bench_mh_"))
    try:
        with _TwoHosts() as hosts:
            procs = []
            for host, only in enumerate(PARTS):
                cmd = [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--no-bag",
                       "--controller", controller, "--duration", repr(DURATION_S),
                       "--clock-stride", str(CLOCK_STRIDE), "--domain-id", str(domain_id),
                       "--discovery", "subnet", "--only", only,
                       "--log-dir", str(work / str(host))]
                procs.append(subprocess.Popen(["ip", "netns", "exec", hosts.names[host], *cmd],
                                              stdout=subprocess.DEVNULL,
                                              stderr=subprocess.PIPE, text=True))
            errors = []
            for p in procs:
                _, err = p.communicate(timeout=RUN_TIMEOUT_S)
                if p.returncode != 0:
                    errors.append(err.strip().splitlines()[-1:] or [f"status {p.returncode}"])
            if errors:
                from ros_fdsmc.errors import GraphError
                raise GraphError(f"two-host bench run failed: {errors}")
        clock = read_records(work / "0", ["clock"])["clock"]
        return DURATION_S / (float(clock["wall_last"]) - float(clock["wall_first"]))
    finally:
        shutil.rmtree(work, ignore_errors=True)


@lru_cache(maxsize=4)
def _rtfs(repeats: int) -> tuple[float, ...]:
    return tuple(_one_run(39) for _ in range(max(1, repeats)))


def graph_rtf_two_hosts(repeats: int) -> float:
    """Median real-time factor of the graph split over two namespaces (NaN without root)."""
    why = namespaces_unavailable()
    if why:
        print(f"graph_rtf_two_hosts: NaN ({why})", file=sys.stderr)
        return float("nan")
    return median(_rtfs(repeats))


FIGURES = {"graph_rtf_two_hosts": graph_rtf_two_hosts}
