"""The uncertain-delay axes of an atlas: ``delay_min``, ``delay_max``, ``delay_loss``.

A row's slave relay (:mod:`ros_fdsmc.core.delay_model`, newest-arrival rule):

* with ``delay_min`` and/or ``delay_max``: the ``uniform`` model on ``[delay_min, delay_max]``;
  a bound without an axis is the row's ``dead_time`` (its axis, else the base scenario's
  15 ms) — the default of ``ros-fdsmc simulate --delay-min/--delay-max``. The row's relay
  dead time becomes ``delay_max``: it is the delay of a fixed-delay predictor (used when
  ``delay_min == delay_max``) and switches the predictor on whenever a delay is possible.
  The FDSMC/DSMC are told both bounds (``delay_min``/``delay_max`` of the controller block),
  so with ``delay_min < delay_max`` they predict over the newest-arrival rule, with the
  applied command's mean age as horizon; ``assumed_dead_time`` then matters only where
  ``delay_min == delay_max`` (as in the loop controller). A ``dead_time`` axis together with
  both bounds would change nothing and is refused.
* with ``delay_jitter`` ``j``: the ``uniform`` model on ``[dead_time - j, dead_time + j]``
  (the lower bound at least 0), the row's dead time staying the relay's (a fixed-delay
  predictor assumes it, or ``assumed_dead_time``); the controllers are told nothing: the delay
  is unknown to all of them. Not with ``delay_min``/``delay_max``.
* with ``delay_loss`` only: the ``fixed`` model at the row's dead time, with losses; the
  controllers are not told bounds (the delay is known).
* without these axes: the fixed dead time, as before.

``delay_loss`` is the probability that a command is lost. The delays and losses of a row are
drawn by :meth:`DelayModel.realize` with seed ``row seed + DELAY_SEED_OFFSET`` — a function of
the row's seed (``--seed`` + sample), so every cell of a sample shares it (common random
numbers), while the offset keeps it apart from the uncertainty draw of the same row, which
seeds ``default_rng(row seed)`` too. Combinations are checked at spec time: bounds in whole
control periods, ``delay_min <= delay_max`` in every cell, and no loss on a zero delay (the
loop's relay has no line to lose a command on).
"""

from __future__ import annotations

from ros_fdsmc.core.delay_model import DelayModel
from ros_fdsmc.core.validate import whole_periods
from ros_fdsmc.errors import ParameterError

DELAY_AXES = ("delay_min", "delay_max", "delay_loss", "delay_jitter")
#: Added to a row's seed to give its delay seed (``--delay-seed`` of ``atlas show``).
DELAY_SEED_OFFSET = 1_000_000


def check_delay_axes(axes: dict, dead_time: float, h: float) -> None:
    """Refuse delay axes that would make a cell invalid (see module docstring).

    Parameters
    ----------
    axes : dict of name -> tuple of float
        The atlas's axes (values in s, ``delay_loss`` a probability).
    dead_time : float
        The base scenario's slave dead time (s).
    h : float
        Control period (s).

    Raises
    ------
    ParameterError
        One line naming the axis and the allowed range.
    """
    from ros_fdsmc.atlas.axes import AXES

    for name in DELAY_AXES:
        for v in axes.get(name, ()):
            AXES[name].check(v)
            if name != "delay_loss":
                whole_periods(f"--axis {name}", v, h, minimum=0)
    uniform = "delay_min" in axes or "delay_max" in axes
    if uniform and "delay_jitter" in axes:
        raise ParameterError("--axis delay_jitter with delay_min/delay_max: the jitter sets "
                             "both bounds around the dead time (drop one)")
    if "dead_time" in axes and "delay_min" in axes and "delay_max" in axes:
        raise ParameterError("--axis dead_time with both delay_min and delay_max: a uniform "
                             "delay's dead time is delay_max, the dead_time axis would change "
                             "nothing (drop one)")
    dt = ("dead_time", axes["dead_time"]) if "dead_time" in axes else (
        "dead_time (base)", (dead_time,))
    lo = ("delay_min", axes["delay_min"]) if "delay_min" in axes else dt
    hi = ("delay_max", axes["delay_max"]) if "delay_max" in axes else dt
    if uniform and round(max(lo[1]) / h) > round(min(hi[1]) / h):
        raise ParameterError(f"--axis {lo[0]} = {max(lo[1])!r} s > {hi[0]} = {min(hi[1])!r} s "
                             f"in a cell: every cell needs delay_min <= delay_max (delay_min in "
                             f"[0, {min(hi[1])!r}] s)")
    top = hi if uniform else dt
    if max(axes.get("delay_loss", (0.0,))) > 0.0 and round(min(top[1]) / h) == 0:
        raise ParameterError(f"--axis delay_loss > 0 with {top[0]} = 0 s: losses need a delay "
                             "(delay_loss in [0, 1) with a delay >= one period)")


def row_delay(row: dict, dead_steps: int, h: float
              ) -> tuple[DelayModel | None, int, dict[str, float]]:
    """The relay model, relay dead time and told bounds of a row (see module docstring).

    Parameters
    ----------
    row : dict
        A row of the spec (``seed`` and its axis values).
    dead_steps : int
        The row's dead time without the delay axes (periods).
    h : float
        Control period (s).

    Returns
    -------
    model : DelayModel or None
        ``None`` for a row without delay axes (the base's fixed model).
    dead_steps : int
        The relay's dead time (periods): ``delay_max`` for the uniform model.
    told : dict
        ``{'delay_min': s, 'delay_max': s}`` for the FDSMC/DSMC controller block, or empty.
    """
    if not any(name in row for name in DELAY_AXES):
        return None, dead_steps, {}
    seed = int(row["seed"]) + DELAY_SEED_OFFSET
    loss = float(row.get("delay_loss", 0.0))
    if "delay_jitter" in row:
        j = whole_periods("--axis delay_jitter", row["delay_jitter"], h, minimum=0)
        if j == 0:
            return DelayModel("fixed", dead_steps, dead_steps, loss, seed), dead_steps, {}
        return (DelayModel("uniform", max(dead_steps - j, 0), dead_steps + j, loss, seed),
                dead_steps, {})
    if "delay_min" not in row and "delay_max" not in row:
        return DelayModel("fixed", dead_steps, dead_steps, loss, seed), dead_steps, {}
    told = {k: float(row.get(k, dead_steps * h)) for k in ("delay_min", "delay_max")}
    lo, hi = (whole_periods(f"--axis {k}", v, h, minimum=0) for k, v in told.items())
    return DelayModel("uniform", lo, hi, loss, seed), hi, told


def delay_flags(model: DelayModel | None, h: float) -> list[str]:
    """``ros-fdsmc simulate`` options reproducing ``model`` (none for a row without it)."""
    if model is None:
        return []
    out = ["--delay-model", model.kind]
    if model.kind == "uniform":
        out += ["--delay-min", repr(model.d_min * h), "--delay-max", repr(model.d_max * h)]
    return out + ["--delay-loss", repr(model.loss), "--delay-seed", str(model.seed)]


def relay_params(model: DelayModel | None, h: float) -> dict:
    """The ``relay_slave`` parameters of ``model`` (for the row's parameter file)."""
    if model is None:
        return {}
    d = model.to_dict(h)
    d.pop("delay_trace")
    if model.kind == "fixed":
        d.pop("delay_min")
        d.pop("delay_max")
    return d
