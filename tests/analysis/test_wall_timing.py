"""Timing figures of a wall-clock run from schedules constructed with known answers.

References: by construction — lateness, misses (lateness >= h), period jitter (the change of
lateness between consecutive ticks) and the realised delay ``(k - j) h`` are counted by hand on
synthetic schedules, so each statistic has an exact expected value.
"""

from __future__ import annotations

import numpy as np
import pytest

from ros_fdsmc.analysis.wall_timing import timing_metrics, timing_section

H = 1_000_000  # ns


def _robot(n: int, late: np.ndarray, delay: int) -> np.ndarray:
    k = np.arange(n + 1, dtype=float)
    j = np.where(k >= delay, k - delay, -1)
    return np.column_stack([k, late, j, np.where(j >= 0, k * H, -1)])


def test_misses_lateness_jitter_and_delay_are_counted_exactly():
    """1001 ticks, lateness 100 µs except 5 ticks at 1.5 ms (misses) and one at 999 µs (not
    a miss); the slave holds command k - 16: 5 misses, max lateness 1500 µs, max period jitter
    1.4 ms, delay 16 ms at every percentile, 16 samples without a command."""
    n = 1000
    late = np.full(n + 1, 100_000.0)
    late[[100, 300, 500, 700, 900]] = 1_500_000.0
    late[200] = 999_999.0
    sched = {"clock": np.column_stack([np.arange(n + 1.0), late]),
             "slave": _robot(n, late, 16)}
    t = timing_metrics(sched, H)
    c = t["nodes"]["clock"]
    assert c["ticks"] == n + 1 and c["misses"] == 5
    assert c["late_us"]["max"] == pytest.approx(1500.0)
    assert c["late_us"]["p50"] == pytest.approx(100.0)
    assert c["period_jitter_us"]["max"] == pytest.approx(1400.0)
    assert t["misses"] == 10 and t["miss_fraction"] == pytest.approx(10 / (2 * (n + 1)))
    s = t["robots"]["slave"]
    assert s["delay_ms"] == {"p50": pytest.approx(16.0), "p99": pytest.approx(16.0),
                             "max": pytest.approx(16.0)}
    assert s["samples_without_command"] == 16
    assert s["delay_histogram_samples"] == {16: n + 1 - 16}
    assert "| clock | 1001 | 5 (0.50 %)" in timing_section(t)
