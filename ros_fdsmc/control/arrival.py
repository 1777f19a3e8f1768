"""What the controller can predict of the newest-arrival rule from its own commands.

The controller knows its commands, the delay bounds ``[d_min, d_max]`` (periods) and, from the
slave's ``effort`` (the torque applied over the last period), which of its commands was applied
at ``k - 1``: the one of age ``c* = k - j*``. Every newer command (age ``c < c*``) has not
arrived by ``k - 1`` (or is lost). With delays independent and uniform on the bounds (the
least-informed choice given only the bounds; losses unknown, taken as none), the probability
that a command of age ``c`` has arrived by ``k + s`` is ``P(c <= d <= c + s) / P(d >= c)``;
commands still to be sent (at ``k + i``) arrive by ``k + s`` with ``P(d <= s - i)``. The
applied torque at ``k + s`` is the newest arrived, else the held one, so its expectation is a
fixed linear combination of the commands in flight: :func:`arrival_weights` tabulates it once
per ``c*``; the predictor then costs one small matrix product per period.
"""

from __future__ import annotations

import numpy as np


def _cdf(d_min: int, d_max: int, x: np.ndarray) -> np.ndarray:
    """``P(d <= x)`` for ``d`` uniform on the integers ``d_min..d_max``."""
    return np.clip((np.floor(x) - d_min + 1) / (d_max - d_min + 1), 0.0, 1.0)


def arrival_weights(d_min: int, d_max: int, depth: int, horizon: int) -> np.ndarray:
    """Expected applied torque at ``k + s`` as weights over the commands in flight.

    Parameters
    ----------
    d_min, d_max : int
        Delay bounds (periods), ``d_min <= d_max <= depth``.
    depth : int
        Commands kept, ages ``1..depth`` (``pending()`` of a line of that depth, oldest first).
    horizon : int
        Prediction samples ``s = 0..horizon - 1``.

    Returns
    -------
    ndarray, shape (depth + 2, horizon, depth + 1)
        ``W[c*]`` for the applied command's age ``c* = 1..depth + 1`` (``depth + 1``: older
        than every kept command). Column ``i < depth`` weighs the pending command of age
        ``depth - i``; commands not yet sent are represented by the newest (age 1); the last
        column weighs the held torque (the measured ``effort``). Rows sum to 1.
    """
    W = np.zeros((depth + 2, horizon, depth + 1))
    s = np.arange(horizon)[:, None]
    for cstar in range(1, depth + 2):
        ages = np.arange(1, cstar)  # in flight, newer than the applied one: newest first
        surv = _cdf(d_min, d_max, d_max + 0.0 * ages) - _cdf(d_min, d_max, ages - 1.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            F = np.where(surv > 0, (_cdf(d_min, d_max, ages + s) - _cdf(d_min, d_max, ages - 1.0))
                         / np.where(surv > 0, surv, 1.0), 0.0)  # (horizon, cstar - 1)
        fut = np.arange(horizon)  # sent at k + i: arrived by k + s with P(d <= s - i)
        Ff = _cdf(d_min, d_max, s - fut[None, :])  # (horizon, horizon)
        none_newer = np.ones((horizon, 1))
        for i in range(horizon - 1, -1, -1):  # future commands, newest first, as u[k - 1]
            W[cstar, :, depth - 1] += (Ff[:, i:i + 1] * none_newer)[:, 0]
            none_newer = none_newer * (1.0 - Ff[:, i:i + 1])
        for n, c in enumerate(ages):
            p = F[:, n:n + 1] * none_newer
            W[cstar, :, depth - c] += p[:, 0]
            none_newer = none_newer * (1.0 - F[:, n:n + 1])
        W[cstar, :, depth] = none_newer[:, 0]
    return W


def effective_age(d_min: int, d_max: int) -> float:
    """Mean age (periods) of the applied command in steady state under newest arrival.

    ``P(A > a) = prod_{i = d_min}^{a} P(d > i)``: every command young enough to have arrived
    has not. ``d_min = d_max`` gives ``d_min``.
    """
    a = np.arange(d_min, d_max + 1)
    tail = np.cumprod(1.0 - _cdf(d_min, d_max, a))
    return float(d_min + tail.sum())


def predictor_plan(delay_steps: int, delay_bounds: tuple[int, int] | None,
                   compensation: str) -> tuple[int, int, np.ndarray | None]:
    """Horizon, commands kept and arrival weights of the FDSMC's dead-time predictor.

    Parameters
    ----------
    delay_steps : int
        The predictor's nominal delay (periods): the dead time, or the assumed one.
    delay_bounds : (int, int) or None
        Delay bounds (periods) the controller is told.
    compensation : str
        The FDSMC's ``compensation`` option.

    Returns
    -------
    horizon : int
        Prediction horizon (periods): ``delay_steps``, or with bounds ``d_min < d_max`` (and
        ``delay_steps > 0``, compensation on) the applied command's mean age rounded down, at
        least 1 (measured better than rounding to nearest: docs/controller.md, uncertain
        delay).
    depth : int
        Commands in flight the controller keeps: ``delay_steps``, or ``d_max + 4`` with bounds
        (older applied commands too, after losses).
    weights : ndarray, shape (depth + 2, horizon, depth + 1), or None
        :func:`arrival_weights` with bounds, else ``None`` (the commands in flight are the
        torques over the horizon).
    """
    if (delay_bounds is None or delay_bounds[0] >= delay_bounds[1] or delay_steps <= 0
            or compensation == "none"):
        return delay_steps, delay_steps, None
    lo, hi = delay_bounds
    horizon = max(1, int(effective_age(lo, hi)))
    depth = hi + 4
    return horizon, depth, arrival_weights(lo, hi, depth, horizon)
