"""Speed figures of the chaos study.

``bifurcation_200x100s_s``: wall seconds of
:func:`~ros_fdsmc.analysis.bifurcation_diagram.bifurcation_diagram` over 200 dead times
L = 0.25, 0.5, ..., 50 ms (control period 0.25 ms, the grid that gives 200 distinct values of L),
100 s each with a 50 s transient, chunks spread over all cores; target <= 120 s on 2 cores.
The dead times above ≈ 25 ms diverge (flagged, still simulated to the end). It is long, so it
is measured at most once whatever ``repeats`` says.

``lyapunov_tangent_200s_s``: wall seconds of
:func:`~ros_fdsmc.analysis.delay_lyapunov.max_lyapunov_delay` (the tangent estimate, its
default) on the continuous loop (the paper's DDE, RK4 step 1 ms) at L = 15 ms: 200 s averaged
after a 20 s transient and a 20 s alignment, 4 seeds, the compiled complex-step map
(:mod:`ros_fdsmc.analysis.tangent_kernels`; compiled once before timing); median of
``repeats``; target <= 30 s.

``lyapunov_continuous_200s_s``: the same run with the twin diagnostic (``method='twin'``,
d0 = 1e-8): 4 seeds with their perturbed companions (8 rows), the compiled map called once per
step from Python. Measured once.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ros_fdsmc.analysis.bifurcation_diagram import bifurcation_diagram
from ros_fdsmc.analysis.delay_lyapunov import max_lyapunov_delay

CONTROL_PERIOD = 0.25e-3
L_VALUES = CONTROL_PERIOD * np.arange(1, 201)


def bifurcation_200x100s_s(repeats: int) -> float:
    """Wall time (s) of one 200-value, 100 s sweep (``repeats`` is capped at 1: it is long)."""
    del repeats  # min(repeats, 1) == 1 measurement
    t0 = time.perf_counter()
    bifurcation_diagram(L_VALUES, duration=100.0, transient=50.0, control_period=CONTROL_PERIOD)
    return float(time.perf_counter() - t0)


def lyapunov_continuous_200s_s(repeats: int) -> float:
    """Wall time (s) of one 200 s continuous-loop Benettin run at L = 15 ms (once)."""
    del repeats
    t0 = time.perf_counter()
    max_lyapunov_delay(15e-3, duration=200.0, loop="continuous", method="twin")
    return float(time.perf_counter() - t0)


def lyapunov_tangent_200s_s(repeats: int) -> float:
    """Median wall time (s) of a 200 s tangent run on the continuous loop at L = 15 ms."""
    max_lyapunov_delay(15e-3, duration=1.0, transient=0.0, align=0.0, seeds=1, blocks=1,
                       loop="continuous")  # compile (or load the cache) outside the timing
    times = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        max_lyapunov_delay(15e-3, duration=200.0, loop="continuous")
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


FIGURES: dict[str, Callable[[int], float]] = {
    "bifurcation_200x100s_s": bifurcation_200x100s_s,
    "lyapunov_continuous_200s_s": lyapunov_continuous_200s_s,
    "lyapunov_tangent_200s_s": lyapunov_tangent_200s_s,
}
