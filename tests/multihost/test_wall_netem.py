"""The wall-clock graph split over two test hosts whose link is shaped by ``tc netem``.

Master side on host a, controller, slave side and recorder on host b; the veth between them
delays every packet 10 ms ± 5 ms, drops 5 % and reorders (netem, both directions); the
controller is told nothing about it. References: :func:`ros_fdsmc.sim.wall_replay.replay`
(pinned to ``simulate`` by tests/sim/test_wall_replay.py) re-run from the bag must give the
recorded joint states bit for bit, whatever the link did; the slave must still track (link-2
RMSE over [0.1, 4] s below 1e-2 rad, the "tracks" class of the atlas). Root and a kernel
with ``sch_netem`` only; skipped with the reason otherwise.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ros_fdsmc.testhosts import TestHosts, can_make_namespaces, can_netem

pytestmark = pytest.mark.graph
_OK, _WHY = can_netem()
needs_netem = pytest.mark.skipif(not _OK, reason=f"cannot shape a test link: {_WHY}")
_NS, _NS_WHY = can_make_namespaces()
needs_netns = pytest.mark.skipif(not _NS, reason=f"cannot make test hosts: {_NS_WHY}")

PART_A = "clock,master,relay-master,master-pd"
PART_B = "slave,relay-slave,controller,recorder"
NETEM = ("delay", "10ms", "5ms", "loss", "5%", "reorder", "10%")


def _split_wall_run(tmp_path, domain_id, netem: tuple[str, ...]) -> dict:
    bag = tmp_path / "bag"
    inputs = ("--wall-inputs", "best-effort") if netem else ()
    common = ("--clock", "wall", "--controller", "fdsmc", "--duration", "4", "--quiet",
              "--domain-id", str(domain_id), "--discovery", "subnet", "--peer-timeout", "60",
              *inputs)
    with TestHosts() as hosts:
        if netem:
            hosts.netem(*netem)
        run = [sys.executable, "-m", "ros_fdsmc", "run", *common]
        a = hosts.run(0, [*run, "--only", PART_A, "--log-dir", str(tmp_path / "a")],
                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        b = hosts.run(1, [*run, "--only", PART_B, "--bag", str(bag),
                          "--log-dir", str(tmp_path / "b")],
                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        out = [p.communicate(timeout=180) for p in (a, b)]
    assert a.returncode == 0, out[0][1][-2000:]
    assert b.returncode == 0, out[1][1][-2000:]
    rep = subprocess.run([sys.executable, "-m", "ros_fdsmc", "simulate", "--replay", str(bag),
                          "--json"], capture_output=True, text=True, timeout=300)
    assert rep.returncode == 0, rep.stdout[-2000:] + rep.stderr[-2000:]
    return json.loads(rep.stdout)


@needs_netns
def test_wall_clock_split_over_a_clean_link_replays_exactly(tmp_path, domain_id):
    """The same split wall-clock run over the unshaped veth: bit-for-bit replay, tracking."""
    got = _split_wall_run(tmp_path, domain_id, ())
    assert got["bit_for_bit"]
    assert got["rmse"]["0.1-4"]["link2"] < 1e-2


@needs_netem
def test_wall_clock_over_a_lossy_link_replays_exactly(tmp_path, domain_id):
    """4 s, fdsmc, wall clock over netem 10 ± 5 ms, 5 % loss, reordering: both parts exit
    0, the replay of the bag (recorded on host b) is bit for bit, and the slave tracks."""
    got = _split_wall_run(tmp_path, domain_id, NETEM)
    assert got["bit_for_bit"]
    assert got["rmse"]["0.1-4"]["link2"] < 1e-2
