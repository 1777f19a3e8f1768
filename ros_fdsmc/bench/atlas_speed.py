"""Speed of the batched closed loop and of the atlas engine.

``fdsmc_loop_steps_per_s``   loop reference, one FDSMC scenario, control periods per second
``fdsmc_batch_steps_per_s``  batched FDSMC, B = 256 uncertain slaves, scenario-steps per second
                             (one single-threaded process, as an atlas worker runs)
``atlas_runs_per_s``         20 s FDSMC runs per second, local engine, all cores
``afdsmc_loop_steps_per_s``  loop reference, one adaptive FDSMC scenario (a u = 0.6 box draw,
                             dead time identified from a 15 ms guess), control periods per second
``afdsmc_batch_steps_per_s`` batched afdsmc, B = 256 such slaves, scenario-steps per second
                             (one single-threaded process; target >= 3e5 and >= 20x the loop)
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from statistics import median


def fdsmc_loop_steps_per_s(repeats: int) -> float:
    """Control periods per second of :func:`ros_fdsmc.sim.simulate` with the FDSMC (2 s)."""
    from ros_fdsmc.sim import build_scenario
    from ros_fdsmc.sim.controllers import controller_config

    sc = build_scenario("sync-nominal", duration=2.0, controller=controller_config("fdsmc"))
    return _loop_rate(sc, repeats)


def _loop_rate(sc, repeats: int) -> float:
    """Median control periods per second of ``simulate(sc)`` over up to 3 repetitions."""
    from ros_fdsmc.sim import simulate

    rates = []
    for _ in range(max(1, min(repeats, 3))):
        t0 = time.perf_counter()
        simulate(sc)
        rates.append(sc.n_steps / (time.perf_counter() - t0))
    return median(rates)


def _batch_rate(B: int, duration: float, controller: str = "fdsmc") -> float:
    from dataclasses import replace

    from ros_fdsmc.atlas.spec import AtlasSpec, row_member
    from ros_fdsmc.sim.batch_loop import simulate_batch

    spec = AtlasSpec(axes={"uncertainty": (0.6,)}, samples=B, duration=duration,
                     controllers=(controller,))
    members = [row_member(spec, spec.row(r)) for r in range(B)]
    # an atlas worker compiles (or loads) the kernels once and then runs many chunks
    simulate_batch(replace(spec.base, duration=0.02), members[:2])
    t0 = time.perf_counter()
    simulate_batch(spec.base, members)
    return B * spec.base.n_steps / (time.perf_counter() - t0)


def fdsmc_batch_steps_per_s(repeats: int) -> float:
    """Scenario-steps per second of the batched FDSMC, B = 256, 2 s, in a fresh worker
    process with single-threaded BLAS (target >= 1e6 and >= 50x the loop)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from ros_fdsmc.atlas.engine import SINGLE_THREAD

    os.environ.update(SINGLE_THREAD)
    with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as pool:
        return median(pool.submit(_batch_rate, 256, 2.0).result()
                      for _ in range(max(1, min(repeats, 3))))


def afdsmc_loop_steps_per_s(repeats: int) -> float:
    """Control periods per second of :func:`ros_fdsmc.sim.simulate` with the adaptive FDSMC
    (2 s, the first slave of :func:`afdsmc_batch_steps_per_s`'s batch)."""
    from ros_fdsmc.atlas.spec import AtlasSpec, row_scenario

    spec = AtlasSpec(axes={"uncertainty": (0.6,)}, samples=1, duration=2.0,
                     controllers=("afdsmc",))
    sc, _ = row_scenario(spec, spec.row(0))
    return _loop_rate(sc, repeats)


def afdsmc_batch_steps_per_s(repeats: int) -> float:
    """Scenario-steps per second of the batched adaptive FDSMC, B = 256 u = 0.6 box draws,
    2 s, in a fresh single-threaded worker process (target >= 3e5 and >= 20x the loop)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from ros_fdsmc.atlas.engine import SINGLE_THREAD

    os.environ.update(SINGLE_THREAD)
    with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as pool:
        return median(pool.submit(_batch_rate, 256, 2.0, "afdsmc").result()
                      for _ in range(max(1, min(repeats, 3))))


#: Runs per core of the ``atlas_runs_per_s`` atlas (one default-size chunk per core).
ATLAS_RUNS_PER_CORE = 1024


def atlas_runs_per_s(repeats: int) -> float:
    """20 s FDSMC runs per second through ``run_atlas`` (local engine, all cores, the CLI's
    default chunking: :data:`ATLAS_RUNS_PER_CORE` runs per core, one chunk each; median of
    at most 3; target >= 50)."""
    from dataclasses import replace

    from ros_fdsmc.atlas.engine import run_atlas
    from ros_fdsmc.atlas.spec import AtlasSpec, auto_chunk

    cores = os.cpu_count() or 1
    spec = AtlasSpec(axes={"uncertainty": (0.0, 0.2, 0.4, 0.6)},
                     samples=ATLAS_RUNS_PER_CORE * cores // 4, duration=20.0)
    spec = replace(spec, chunk=auto_chunk(spec.n_rows, cores))
    rates = []
    for _ in range(max(1, min(repeats, 3))):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            run_atlas(spec, Path(d), progress=False)
            rates.append(spec.n_rows / (time.perf_counter() - t0))
    return median(rates)


FIGURES = {"fdsmc_loop_steps_per_s": fdsmc_loop_steps_per_s,
           "fdsmc_batch_steps_per_s": fdsmc_batch_steps_per_s,
           "atlas_runs_per_s": atlas_runs_per_s,
           "afdsmc_loop_steps_per_s": afdsmc_loop_steps_per_s,
           "afdsmc_batch_steps_per_s": afdsmc_batch_steps_per_s}
