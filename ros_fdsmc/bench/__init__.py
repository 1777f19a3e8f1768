"""Benchmarks printed by ``ros-fdsmc bench --json``.

Each module here defines ``FIGURES``: a mapping from a figure's JSON key to a function
``(repeats: int) -> float`` that measures it in this run (median of ``repeats`` repetitions).
"""

BENCH_MODULES = ("reference", "fractional", "control", "graph", "recording", "bag", "analysis",
                 "chaos", "multihost", "atlas", "wallclock", "soak")
