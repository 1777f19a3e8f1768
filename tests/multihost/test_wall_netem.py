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


#: Share of missed ticks above which a wall-clock run that does not track is put down to an
#: overloaded host and done once more (quiet: 0.02-0.14 %, docs/wallclock.md).
OVERLOADED = 0.02


def _miss_fraction(bag) -> float:
    from ros_fdsmc.analysis.wall_timing import timing_metrics
    from ros_fdsmc.bag.schedules import read_schedules

    sch = {node: rows for node, (_cols, rows) in read_schedules(bag).items()}
    return float(timing_metrics(sch, 1_000_000)["miss_fraction"])


def _tracks_split_run(tmp_path, domain_id, netem: tuple[str, ...]) -> None:
    """Both parts exit 0, the replay is bit for bit, and the slave tracks. A run that does
    not track fails at once if it kept its deadlines; if more than :data:`OVERLOADED` of its
    ticks missed, it is done once more (and must then track)."""
    for attempt in (1, 2):
        got = _split_wall_run(tmp_path / f"run{attempt}", domain_id, netem)
        assert got["bit_for_bit"]
        rmse = got["rmse"]["0.1-4"]["link2"]
        if rmse < 1e-2:
            return
        missed = _miss_fraction(tmp_path / f"run{attempt}" / "bag")
        assert missed > OVERLOADED, (f"link-2 RMSE {rmse:.3g} rad although only "
                                     f"{missed:.2%} of the ticks missed")
    pytest.fail(f"no tracking in two runs (link-2 RMSE {rmse:.3g} rad, {missed:.1%} of the "
                "ticks missed in the second)")


@needs_netns
def test_wall_clock_split_over_a_clean_link_replays_exactly(tmp_path, domain_id):
    """The same split wall-clock run over the unshaped veth: bit-for-bit replay, tracking
    (:func:`_tracks_split_run`)."""
    _tracks_split_run(tmp_path, domain_id, ())


@needs_netem
def test_wall_clock_over_a_lossy_link_replays_exactly(tmp_path, domain_id):
    """4 s, fdsmc, wall clock over netem 10 ± 5 ms, 5 % loss, reordering: both parts exit
    0, the replay of the bag (recorded on host b) is bit for bit, and the slave tracks."""
    _tracks_split_run(tmp_path, domain_id, NETEM)
