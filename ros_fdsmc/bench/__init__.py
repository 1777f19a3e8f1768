"""Benchmarks printed by ``ros-fdsmc bench --json``.

Each module here defines ``FIGURES``: a mapping from a figure's JSON key to a function
``(repeats: int) -> float`` that measures it in this run (median of ``repeats`` repetitions).
"""

BENCH_MODULES = ("simulate_speed", "fractional", "control", "graph", "recording_speed",
                 "bag_speed", "analysis",
                 "chaos", "multihost", "atlas_speed", "wallclock", "soak")

__all__ = ["BENCH_MODULES"]
