"""Speed of the FDSMC in the reference simulation."""

from __future__ import annotations

import time
from statistics import median


def fdsmc_run_20s_s(repeats: int) -> float:
    """Wall seconds of a 20 s sync-nominal run with the project's FDSMC (target <= 3 s)."""
    from ros_fdsmc.control.factory import controller_config
    from ros_fdsmc.sim import build_scenario, simulate

    sc = build_scenario("sync-nominal", duration=20.0, controller=controller_config("fdsmc"))
    walls = []
    for _ in range(max(1, min(repeats, 3))):
        t0 = time.perf_counter()
        simulate(sc)
        walls.append(time.perf_counter() - t0)
    return median(walls)


def afdsmc_run_20s_s(repeats: int) -> float:
    """Wall seconds of a 20 s sync-uncertain run with the adaptive FDSMC (target <= 3 s)."""
    from ros_fdsmc.control.factory import controller_config
    from ros_fdsmc.sim import build_scenario, simulate

    sc = build_scenario("sync-uncertain", duration=20.0, controller=controller_config("afdsmc"))
    walls = []
    for _ in range(max(1, min(repeats, 3))):
        t0 = time.perf_counter()
        simulate(sc)
        walls.append(time.perf_counter() - t0)
    return median(walls)


FIGURES = {"fdsmc_run_20s_s": fdsmc_run_20s_s, "afdsmc_run_20s_s": afdsmc_run_20s_s}
