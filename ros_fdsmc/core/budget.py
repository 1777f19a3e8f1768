"""What a run will need, estimated from its sizes before it starts, against what the machine has.

``simulate --duration 1e9`` or ``--L 1e9`` would otherwise die of a MemoryError (or take the
machine down) after a long wait, and ``substeps: 1e9`` would run until killed. The estimates
are deliberately low (real runs need more), so a run that is refused could not have finished:

- memory: bytes per stored sample x samples, plus the delay lines' slots (a dead time of
  ``d`` periods holds ``d`` commands in flight), against ``MemAvailable`` of ``/proc/meminfo``
  (``os.sysconf`` elsewhere);
- time: RK4 steps x a lower bound of the cost of one, against :data:`MAX_WALL_S`.

:func:`check_simulate` bounds the in-process reference, :func:`check_graph` the node graph
(whose stream depth grows with the dead time).
"""

from __future__ import annotations

import os
from typing import Any

from ros_fdsmc.errors import ParameterError

#: Bytes the reference simulation holds per sample and robot (8 doubles: state, commanded
#: and applied torque).
SIM_BYTES_PER_SAMPLE_ROBOT = 64
#: Bytes per sample the metrics copy while the run's arrays are still held (tracking error and
#: applied torque of the slave, 2 doubles each).
METRICS_BYTES_PER_SAMPLE = 32
#: Bytes per sample of the slave torque's spectrum, computed once the run's other arrays are
#: freed (``ros-fdsmc simulate``): its inputs and numpy's FFT of a length without small factors
#: (Bluestein work arrays alone ~140 B a sample; ~190 B in all, measured at 600 s).
SPECTRUM_BYTES_PER_SAMPLE = 180
#: Bytes per slot of a delay line (a pointer; a filled slot holds a tuple of 2 floats).
LINE_BYTES_PER_SLOT = 8
LINE_BYTES_PER_FILLED_SLOT = 110
#: Lower bound of the wall time of one RK4 step of one robot in the reference (s).
RK4_STEP_S = 1e-6
#: Lower bound of the wall time of one sample of the reference (controller, bookkeeping; s).
SAMPLE_S = 5e-6
#: Lower bound of the wall time of one sample of the node graph (s; docs/graph.md: ~0.3 ms).
GRAPH_SAMPLE_S = 5e-5
#: Bytes the graph's nodes keep per sample (their records of the run).
GRAPH_BYTES_PER_SAMPLE = 300
#: Stream histories of the graph (writers and readers of its data topics) and bytes per slot.
GRAPH_HISTORIES = 24
GRAPH_BYTES_PER_SLOT = 256
#: Largest KEEP_LAST depth a DDS history takes (a 32-bit signed count in Fast DDS).
MAX_DEPTH = 2**31 - 1
#: Longest wall time a run may be estimated to take before it is refused (s).
MAX_WALL_S = 86400.0


def available_memory() -> int:
    """Bytes of memory available to a new allocation (``MemAvailable``), or physical pages."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 2**62  # unknown: no memory bound


def _size(n: float) -> str:
    """Bytes as a short human figure (``3.1 GB``)."""
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def _line_bytes(d: int, samples: int) -> float:
    return LINE_BYTES_PER_SLOT * d + LINE_BYTES_PER_FILLED_SLOT * min(d, samples)


def _culprit(sc: Any) -> tuple[str, Any]:
    """The option that makes ``sc`` big: the dead time if it dominates, else the duration."""
    d = max_delay_steps(sc)
    if d > sc.n_steps:
        return ("L", sc.master.dead_time) if sc.master.delay_steps >= d else (
            "relay_slave.dead_time", sc.slave.dead_time)
    return "duration", sc.duration


def _check_memory(per_sample: float, fixed: float, what: str, sc: Any) -> None:
    """Refuse when ``samples * per_sample + fixed`` bytes exceed the available memory."""
    need = (sc.n_steps + 1) * per_sample + fixed
    have = available_memory()
    if need > have:
        name, value = _culprit(sc)
        if name == "duration" and have > fixed:
            fits = f"--duration below about {(have - fixed) / per_sample * sc.control_period:.3g} s"
        else:
            fits = "a shorter dead time"
        raise ParameterError(
            f"`{name}` = {value!r} s: {what} needs at least {_size(need)} of memory, this "
            f"machine has {_size(have)} available; allowed: a run that fits ({fits})")


def _check_time(seconds: float, what: str, sc: Any) -> None:
    if seconds > MAX_WALL_S:
        robots = [sc.master] + ([sc.slave] if sc.slave is not None else [])
        worst = max(robots, key=lambda r: r.substeps)
        if worst.substeps > 1 and worst.substeps * RK4_STEP_S > SAMPLE_S:
            name, value = f"{worst.name}.substeps", worst.substeps
        else:
            name, value = "duration", sc.duration
        raise ParameterError(
            f"`{name}` = {value!r}: {what} would take at least {seconds:.3g} s of wall time "
            f"({sc.n_steps + 1} samples); allowed: an estimate up to {MAX_WALL_S:g} s "
            "(fewer substeps or a shorter --duration)")


def check_simulate(sc: Any) -> None:
    """Refuse a reference run (``simulate``) that cannot fit in memory or finish in a day.

    Parameters
    ----------
    sc : Scenario
        The validated scenario.

    Raises
    ------
    ParameterError
        Naming ``duration``, ``L`` or ``<robot>.substeps`` with the estimate.
    """
    samples = sc.n_steps + 1
    robots = [sc.master] + ([sc.slave] if sc.slave is not None else [])
    per_sample = SIM_BYTES_PER_SAMPLE_ROBOT * len(robots) + METRICS_BYTES_PER_SAMPLE
    if sc.slave is not None:  # the spectrum's peak, after the run's arrays are freed
        per_sample = max(per_sample, SPECTRUM_BYTES_PER_SAMPLE)
    lines = sum(_line_bytes(r.delay_steps, samples) for r in robots)
    _check_memory(per_sample, lines, f"the reference run ({samples} samples)", sc)
    steps = sum(r.substeps for r in robots)
    _check_time(samples * (SAMPLE_S + steps * RK4_STEP_S), "the reference run", sc)


def max_delay_steps(sc: Any) -> int:
    """The longest dead time of ``sc``'s robots (periods)."""
    return max(sc.master.delay_steps, sc.slave.delay_steps if sc.slave is not None else 0)


def check_graph(sc: Any, depth: int) -> None:
    """Refuse a graph run (``run``) whose stream depth or records cannot fit.

    Parameters
    ----------
    sc : Scenario
        The validated scenario.
    depth : int
        The history depth of its streams
        (:func:`ros_fdsmc.protocol.lockstep.history_depth` of the window and
        :func:`max_delay_steps`).
    """
    samples = sc.n_steps + 1
    if depth > MAX_DEPTH:
        name, value = _culprit(sc)
        raise ParameterError(
            f"`{name}` = {value!r} s: the graph's streams would need a history depth of "
            f"{depth} messages; allowed: at most {MAX_DEPTH} (a DDS limit)")
    _check_memory(GRAPH_BYTES_PER_SAMPLE, depth * GRAPH_HISTORIES * GRAPH_BYTES_PER_SLOT,
                  f"the graph (history depth {depth}, {samples} samples)", sc)
    robots = [sc.master] + ([sc.slave] if sc.slave is not None else [])
    steps = max(r.substeps for r in robots)
    _check_time(samples * (GRAPH_SAMPLE_S + steps * RK4_STEP_S), "the graph run", sc)
