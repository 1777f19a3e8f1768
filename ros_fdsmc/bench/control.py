"""Speed of the FDSMC in the reference simulation (fixed delay and uncertain delay)."""

from __future__ import annotations

import time
from statistics import median

#: The jitter case of the uncertain-delay study: uniform 10-20 ms, 5 % loss, the controller
#: told the bounds.
JITTER = {"delay_model": "uniform", "delay_min": 0.010, "delay_max": 0.020, "delay_loss": 0.05}


def _median_wall(repeats: int, delay: dict | None, controller: str = "fdsmc",
                 scenario: str = "sync-nominal") -> float:
    """Median wall seconds of a 20 s reference run (at most 3 repetitions)."""
    from ros_fdsmc.sim import build_scenario, simulate
    from ros_fdsmc.sim.controllers import controller_config

    sc = build_scenario(scenario, duration=20.0, controller=controller_config(controller),
                        delay=delay)
    if delay is not None:
        sc.controller["params"].update(delay_min=delay["delay_min"],
                                       delay_max=delay["delay_max"])
    walls = []
    for _ in range(max(1, min(repeats, 3))):
        t0 = time.perf_counter()
        simulate(sc)
        walls.append(time.perf_counter() - t0)
    return median(walls)


def fdsmc_run_20s_s(repeats: int) -> float:
    """Wall seconds of a 20 s sync-nominal run with the project's FDSMC (target <= 3 s)."""
    return _median_wall(repeats, None)


def fdsmc_run_20s_jitter_s(repeats: int) -> float:
    """The same run with the slave's delay uniform on 10-20 ms and 5 % loss, the FDSMC told
    the bounds (target: at most 10 % above ``fdsmc_run_20s_s``)."""
    return _median_wall(repeats, JITTER)


def afdsmc_run_20s_s(repeats: int) -> float:
    """Wall seconds of a 20 s sync-uncertain run with the adaptive FDSMC (target <= 3 s)."""
    return _median_wall(repeats, None, "afdsmc", "sync-uncertain")


FIGURES = {"fdsmc_run_20s_s": fdsmc_run_20s_s,
           "fdsmc_run_20s_jitter_s": fdsmc_run_20s_jitter_s,
           "afdsmc_run_20s_s": afdsmc_run_20s_s}
