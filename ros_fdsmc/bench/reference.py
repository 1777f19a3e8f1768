"""Speed of the reference simulation: master + slave, and a batch of 256 robots."""

from __future__ import annotations

import time
from statistics import median

import numpy as np


def reference_steps_per_s(repeats: int) -> float:
    """Master + slave control steps per second (sync-nominal, PD slave, 5 s runs)."""
    from ros_fdsmc.sim import build_scenario, simulate

    sc = build_scenario("sync-nominal", duration=5.0, controller={"type": "pd"})
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate(sc)
        rates.append(sc.n_steps / (time.perf_counter() - t0))
    return median(rates)


def batch_robot_steps_per_s(repeats: int) -> float:
    """Robot-steps per second of :func:`simulate_pd_batch` at batch 256 (2 s runs)."""
    from ros_fdsmc.sim.batch import simulate_pd_batch

    L = 0.001 * (1 + np.arange(256) % 30)
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate_pd_batch(L, 2.0, record_every=10)
        rates.append(256 * 2000 / (time.perf_counter() - t0))
    return median(rates)


FIGURES = {
    "reference_steps_per_s": reference_steps_per_s,
    "batch_robot_steps_per_s": batch_robot_steps_per_s,
}
