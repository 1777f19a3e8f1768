"""Soak: a long recorded run keeps every node's memory flat and stays exact.

References: the reference simulation ``ros_fdsmc.sim.simulate`` of the same scenario (the
graph equals it bit for bit, ``docs/graph.md``), for the nodes' records and for the bag read
back with ``load_run``; the launcher's recording check (every stream's ``n + 1`` samples in the
bag, ``ros_fdsmc.launch.completeness``) for the bag's completeness.

Memory bound: the required 50 MB of RSS growth per node after the first 30 s of sim time. The
streams are bounded by the protocol (``docs/graph.md``) and the fractional operators by their
fixed memory, so a node that grows by more than that leaks. The short run scales the bound to
its length (50 MB x 30 / 570 = 2.6 MB over its 30 s after the settle time): it fails a
steady leak that the 600 s run would fail (the records kept as Python tuples grew by 0.3 MB
per sim-second, 10 MB over those 30 s, before ``protocol/rowlog.py``). ``test_soak_600s`` is the
full 600 s run (``make soak``, marker ``soak``, deselected by ``make test``: about 35 min
of wall time on a loaded 2-core machine); ``test_soak_short`` is the same check over 60 s
(marker ``slow``, in ``make test``).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_fdsmc.analysis.run_data import load_run  # noqa: E402
from ros_fdsmc.bench.soak import SETTLE_S, soak  # noqa: E402
from ros_fdsmc.protocol.topology import nodes_for  # noqa: E402
from ros_fdsmc.sim import simulate  # noqa: E402

pytestmark = pytest.mark.graph
RSS_LIMIT_MB = 50.0
SOAK_S = 600.0


def _check(tmp_path, duration: float, domain_id: int) -> None:
    """The run's checks; the RSS bound is the required 50 MB over 600 - 30 s, scaled to the
    run's ``duration - 30`` s (a node that grows steadily would cross 50 MB by 600 s)."""
    res = soak(duration, workdir=tmp_path, domain_id=domain_id)
    limit = RSS_LIMIT_MB * (duration - SETTLE_S) / (SOAK_S - SETTLE_S)
    growth = res.growth_mb()
    name, worst = res.worst()
    print(f"soak {duration:g} s sim in {res.wall_s:.0f} s wall: worst RSS growth {worst:.2f} MB "
          f"({name}); per node {', '.join(f'{k} {v:.2f}' for k, v in growth.items())}")
    sc_nodes = {s.name for s in nodes_for(res.scenario)} | {"recorder"}
    assert set(growth) == sc_nodes  # every node process was sampled after the settle time
    for node, rows in res.samples.items():
        late = [t for t, _kb in rows if t >= SETTLE_S]
        assert len(late) >= 10 and max(late) >= 0.9 * duration, (node, len(late))
    # on failure, the worst node's RSS after the settle time (sim s, MiB): a steady leak
    # climbs through it, a one-off step shows as one jump
    series = [(round(t, 1), round(kb / 1024, 2)) for t, kb in res.samples[name] if t >= SETTLE_S]
    assert worst < limit, (name, worst, limit, series)
    ref = simulate(res.scenario)
    for col, want in ref.columns().items():
        assert np.array_equal(res.run.result.columns()[col], want), col
    assert sum(res.run.rejected.values()) == 0
    from_bag = load_run(res.run.bag)
    for robot in ("master", "slave"):
        for field in ("theta", "dtheta", "tau_cmd", "tau_app"):
            assert np.array_equal(getattr(getattr(from_bag, robot), field),
                                  getattr(getattr(ref, robot), field)), (robot, field)


@pytest.mark.slow
def test_soak_short(tmp_path, domain_id):
    """60 s of sim time, recorded: RSS flat after 30 s (bound scaled), bag complete, graph ==
    reference."""
    _check(tmp_path, 60.0, domain_id)


@pytest.mark.soak
def test_soak_600s(tmp_path, domain_id):
    """The full soak: 600 s of sim time, recorded (``make soak``)."""
    _check(tmp_path, SOAK_S, domain_id)
