"""The one delay line (scalar, batched, ring held in a foreign state) and the scenario's delay."""

import numpy as np
import pytest

from ros_fdsmc.core.delay import DelayLine, ring_exchange
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim import build_scenario


def test_scalar_line_releases_each_sample_depth_later():
    """push(u[k]) returns u[k - d], zero history before; pending() holds u[k-d+1..k]."""
    line = DelayLine(3)
    assert line.pending() == [(0.0, 0.0)] * 3
    out = [line.push((float(k), -float(k))) for k in range(8)]
    assert out == [(0.0, 0.0)] * 3 + [(float(k), -float(k)) for k in range(5)]
    assert line.pending() == [(5.0, -5.0), (6.0, -6.0), (7.0, -7.0)]


def test_depth_zero_passes_through():
    """d = 0 (the at-actuator placement): the command itself, nothing in flight."""
    line = DelayLine(0)
    assert line.push((1.5, 2.5)) == (1.5, 2.5)
    assert line.pending() == []


def test_batched_line_equals_scalar_lines():
    """One batched line with a depth per robot gives each robot's scalar line, exactly."""
    depths = [0, 1, 4, 2]
    rng = np.random.default_rng(1)
    u = rng.normal(size=(12, 4, 2))
    batch = DelayLine(depths, 2, batch=4)
    scalars = [DelayLine(d) for d in depths]
    for k in range(12):
        got = batch.push(u[k])
        for b, line in enumerate(scalars):
            assert tuple(got[b]) == line.push(tuple(u[k, b]))


def test_ring_in_a_view_writes_through():
    """The Lyapunov map keeps its ring inside the state: writes land in the viewed array."""
    Z = np.zeros((2, 4 + 2 * 3))
    ring = np.moveaxis(Z[:, 4:].reshape(2, 3, 2), 1, 0)
    a = ring_exchange(ring, 0, np.full((2, 2), 7.0), 3)
    assert np.all(a == 0.0)
    assert np.all(Z[:, 4:6] == 7.0) and np.all(Z[:, 6:] == 0.0)


def test_negative_depth_rejected():
    with pytest.raises(ValueError):
        DelayLine(-1)


def test_scenario_owns_the_delay_placement():
    """through-relay: the slave's 15 ms dead time (15 periods); at-actuator: none."""
    sc = build_scenario("sync-nominal", duration=0.1)
    assert (sc.delay_placement, sc.slave_delay_steps) == ("through-relay", 15)
    sc = build_scenario("sync-nominal", duration=0.1,
                        controller={"type": "pd", "delay_placement": "at-actuator"})
    assert (sc.delay_placement, sc.slave_delay_steps) == ("at-actuator", 0)
    with pytest.raises(ParameterError, match="delay_placement"):
        build_scenario("sync-nominal", duration=0.1,
                       controller={"type": "pd", "delay_placement": "nowhere"})
