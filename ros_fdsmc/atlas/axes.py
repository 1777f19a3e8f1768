"""Axes of a robustness atlas: names, what they set, allowed ranges, and ``--axis`` parsing.

``--axis NAME=START:STOP:N`` gives ``N`` evenly spaced values from START to STOP (both
included; ``numpy.linspace``); ``--axis NAME=v1,v2,...`` lists them. Every value is checked
against the axis's range; a bad spec is one :class:`~ros_fdsmc.errors.ParameterError` line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ros_fdsmc.errors import ParameterError


@dataclass(frozen=True)
class Axis:
    """One axis kind.

    Attributes
    ----------
    name : str
    group : {'slave', 'delay', 'noise', 'gain', 'uncertain-delay'}
        What it changes: the slave's parameters, its dead time (or the predictor's), the
        measurement noise, a controller gain, or the uncertain delay of the slave's relay
        (:mod:`ros_fdsmc.atlas.delay_axes`).
    lo, hi : float
        Allowed range; ``lo_open``/``hi_open`` say whether the ends are excluded.
    unit : str
    help : str
    """

    name: str
    group: str
    lo: float
    hi: float
    lo_open: bool
    hi_open: bool
    unit: str
    help: str

    def check(self, v: float) -> float:
        """``v`` if it lies in the axis's range, else ParameterError naming the range."""
        ok = (v > self.lo if self.lo_open else v >= self.lo) and (
            v < self.hi if self.hi_open else v <= self.hi)
        if not (math.isfinite(v) and ok):
            lb, rb = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
            raise ParameterError(f"--axis {self.name}: value {v!r} outside {lb}{self.lo:g}, "
                                 f"{self.hi:g}{rb} {self.unit}".rstrip())
        return v


_INF = math.inf
AXES: dict[str, Axis] = {a.name: a for a in (
    Axis("uncertainty", "slave", 0.0, 1.0, False, True, "",
         "half-width u of the relative box of the slave's l1, l2, m1, m2, D1, D2"),
    Axis("dead_time", "delay", 0.0, 1.0, False, False, "s", "the slave's true dead time"),
    Axis("assumed_dead_time", "delay", 0.0, 1.0, False, False, "s",
         "dead time the FDSMC/DSMC predictor assumes"),
    Axis("noise_theta", "noise", 0.0, _INF, False, True, "rad", "sigma of the noise on theta"),
    Axis("noise_dtheta", "noise", 0.0, _INF, False, True, "rad/s",
         "sigma of the noise on dtheta"),
    Axis("lam", "gain", 0.0, 1.0, True, True, "", "fractional order (FDSMC)"),
    Axis("K_s", "gain", 0.0, _INF, True, True, "", "reaching gain (FDSMC/DSMC)"),
    Axis("K_p", "gain", 0.0, _INF, True, True, "", "surface gain (FDSMC/DSMC)"),
    Axis("K_d", "gain", 0.0, _INF, True, True, "", "surface gain (FDSMC/DSMC)"),
    Axis("K_f", "gain", 0.0, _INF, True, True, "", "surface gain (FDSMC/DSMC)"),
    Axis("phi", "gain", 0.0, _INF, True, True, "", "boundary layer (FDSMC/DSMC, smc-bl)"),
    Axis("delay_min", "uncertain-delay", 0.0, 1.0, False, False, "s",
         "smallest delay of the slave's relay (uniform model; default: dead_time)"),
    Axis("delay_max", "uncertain-delay", 0.0, 1.0, False, False, "s",
         "largest delay of the slave's relay (uniform model; default: dead_time)"),
    Axis("delay_loss", "uncertain-delay", 0.0, 1.0, False, True, "",
         "probability that a command is lost (seeded)"),
    Axis("delay_jitter", "uncertain-delay", 0.0, 1.0, False, True, "s",
         "half-width of a uniform delay around the row's dead time, not told to the "
         "controllers"),
)}
#: Uncertain-delay axes the batched simulator runs (the uniform model with losses and the
#: fixed one with losses: :mod:`ros_fdsmc.atlas.delay_axes`).
AVAILABLE_DELAY_MODELS: frozenset[str] = frozenset({"delay_min", "delay_max", "delay_loss",
                                                    "delay_jitter"})
#: Most values one axis may take (a typo like 0:1:100000 is refused).
MAX_VALUES = 10_000


def parse_axis(spec: str) -> tuple[str, tuple[float, ...]]:
    """Parse ``NAME=START:STOP:N`` or ``NAME=v1,v2,...`` into ``(name, values)``.

    Raises
    ------
    ParameterError
        Unknown name, malformed spec, a value out of range, or an axis that needs a model
        not available yet.
    """
    name, sep, rhs = spec.partition("=")
    name = name.strip()
    if not sep or not rhs.strip():
        raise ParameterError(f"--axis {spec!r} must be NAME=START:STOP:N or NAME=v1,v2,...")
    if name not in AXES:
        raise ParameterError(f"--axis {name!r} is unknown; known: {', '.join(AXES)}")
    axis = AXES[name]
    if axis.group == "uncertain-delay" and name not in AVAILABLE_DELAY_MODELS:
        raise ParameterError(f"--axis {name}: not available yet (needs the uncertain-delay "
                             "models of the batched simulator)")
    try:
        if ":" in rhs:
            parts = rhs.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
        else:
            values = tuple(float(v) for v in rhs.split(","))
    except ValueError:
        raise ParameterError(f"--axis {spec!r}: expected NAME=START:STOP:N (N a whole "
                             "number) or NAME=v1,v2,... of numbers") from None
    if ":" in rhs:
        if not 1 <= n <= MAX_VALUES:
            raise ParameterError(f"--axis {name}: N = {n} must be in [1, {MAX_VALUES}]")
        values = tuple(float(v) for v in np.linspace(a, b, n))
    for v in values:
        axis.check(v)
    if len(set(values)) != len(values):
        raise ParameterError(f"--axis {name}: values repeat")
    return name, values


def parse_axes(specs: list[str]) -> dict[str, tuple[float, ...]]:
    """Parse every ``--axis``; a name given twice is an error."""
    out: dict[str, tuple[float, ...]] = {}
    for s in specs:
        name, values = parse_axis(s)
        if name in out:
            raise ParameterError(f"--axis {name} given twice")
        out[name] = values
    return out
