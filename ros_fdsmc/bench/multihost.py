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

from ros_fdsmc.testhosts import TestHosts, can_make_namespaces

#: Simulated seconds per measurement (as ``graph_rtf``).
DURATION_S = 10.0
#: The two parts (``ros-fdsmc run --only``).
PARTS = ("clock,master,relay-master,master-pd", "slave,relay-slave,controller")
#: Wall seconds one measurement may take before it is abandoned.
RUN_TIMEOUT_S = 300.0


def namespaces_unavailable() -> str:
    """Why two test hosts cannot be made here ('' when they can)."""
    return can_make_namespaces()[1]


def _one_run(domain_id: int) -> float:
    from ros_fdsmc.bench.graph import CLOCK_STRIDE
    from ros_fdsmc.launch import read_records
    from ros_fdsmc.sim.controllers import CONTROLLERS

    controller = "fdsmc" if "fdsmc" in CONTROLLERS else "pd"
    work = Path(tempfile.mkdtemp(prefix="ros_fdsmc_bench_mh_"))
    try:
        with TestHosts(prefix=f"fdsmcb{os.getpid() % 10000}_",
                       subnet=f"10.214.{os.getpid() % 250}") as hosts:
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
    from ros_fdsmc.launch import allocate_domain

    out = []
    for _ in range(max(1, repeats)):
        with allocate_domain() as lock:
            out.append(_one_run(lock.domain_id))
    return tuple(out)


def graph_rtf_two_hosts(repeats: int) -> float:
    """Median real-time factor of the graph split over two namespaces (NaN without root)."""
    why = namespaces_unavailable()
    if why:
        print(f"graph_rtf_two_hosts: NaN ({why})", file=sys.stderr)
        return float("nan")
    return median(_rtfs(repeats))


FIGURES = {"graph_rtf_two_hosts": graph_rtf_two_hosts}
