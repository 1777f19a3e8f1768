"""The dead time and the arrival pattern identified with the model, from commands and motion.

The adaptive FDSMC's estimator (:mod:`ros_fdsmc.control.afdsmc`) fits the filtered period
equation ``F_k pi = y_k`` (``F_k`` the filtered regressor, ``y_k`` the filtered applied torque,
both 2-row, scaled to N*m). The controller does not know which of its commands was applied: a
dead time of ``d`` periods means ``y_k = Y_d(k)``, the filtered command sent ``d + 1`` samples
before, and under jitter the applied torque is a random one of the recent commands. Since the
filter is linear and time-invariant, ``Y_d(k)`` is the one filtered command channel delayed by
``d`` samples: the whole bank of candidates ``d = 0 .. D`` costs one ring of filtered values.

Model of the applied torque: an *age distribution* ``w`` on ``0 .. D`` (``w >= 0``, ``sum w =
1``), the applied filtered torque taken as ``Y w`` (its expectation when the applied
command's age is drawn from ``w``; a fixed dead time ``d`` is ``w = e_d``). With exponential
forgetting the least-squares problem has sufficient statistics

``R = sum F^T F`` (5 x 5), ``B = sum F^T Y`` (5 x (D + 1)), ``G = sum Y^T Y`` ((D + 1)^2),

kept in information form (each statistic multiplied by the forgetting factor per update, a
prior ``pi = pi_0`` of weight ``1 / p0`` as the first pseudo-observation, no forgetting while
``trace R^-1 >= p_max``: no wind-up). For any ``w`` the best parameters are ``pi(w) = R^-1 B
w`` and the residual cost is ``J(w) = w^T Q w`` with ``Q = G - B^T R^-1 B`` (parameters
profiled out). ``arrival = 'fixed'`` picks the dead time ``argmin_d Q_dd``; ``'pattern'``
minimises ``J`` over the simplex (non-negative least squares of the factor of ``Q`` with the
constraint ``sum w = 1`` as a heavy row, :func:`scipy.optimize.nnls`).

Identifiability: the statistics change only while the robot moves (the update is frozen below
the excitation threshold): at rest every candidate explains the data, and ``w`` stays what it
was (the start guess ``e_{d0}`` until ``warmup`` excited updates have been seen). Neighbouring
commands are nearly equal (the law's torque is smooth), so the distribution's *shape* is weakly
determined; its mean and the torque it predicts are what the fit pins down. A lost command
makes the held (older) torque apply for longer: it shows as weight on larger ages, not as a
separate event.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy.optimize import nnls

ARRIVALS = ("fixed", "pattern", "classify")
#: A new fixed dead time replaces the current one only when its residual is this much lower
#: (relative): under jitter neighbouring candidates score alike, and a horizon flipping
#: between them at every update was measured worse (8.6e-4 against 3.9e-4 rad).
HYSTERESIS = 0.1


class DeadTimeIdentifier:
    """Sufficient statistics of the model fit over a bank of candidate dead times.

    Parameters
    ----------
    depth : int
        Largest candidate dead time ``D`` (periods); candidates ``0 .. D``.
    guess : int
        Start guess (periods), ``0 <= guess <= depth``.
    p0 : float
        Prior covariance of the normalised parameters (the prior ``pi = 1``).
    arrival : {'fixed', 'pattern'}
        One dead time, or an age distribution (module docstring).
    warmup : int
        Excited updates before the identified ``w`` replaces the guess.
    """

    def __init__(self, depth: int, guess: int, p0: float, arrival: str, warmup: int) -> None:
        self.depth, self.arrival, self.warmup = depth, arrival, warmup
        n = depth + 1
        self.R = np.eye(5) / p0
        self.B = np.repeat(self.R @ np.ones(5), n).reshape(5, n)
        self.G = np.full((n, n), 5.0 / p0)
        self.P = np.eye(5) * p0
        self.w = np.zeros(n)
        self.w[guess] = 1.0
        self.excited = 0
        self._ring = deque([(0.0, 0.0)] * n, maxlen=n)  # filtered command channel, newest first

    def filter_step(self, a: float, h: float, u_last: tuple[float, float]) -> None:
        """One sample of the filtered command channel ``y0(k) = a y0(k - 1) + h u[k - 1]``."""
        prev = self._ring[0]
        self._ring.appendleft((a * prev[0] + h * u_last[0], a * prev[1] + h * u_last[1]))

    def bank(self) -> np.ndarray:
        """``Y`` (2, D + 1): column ``d`` = the filtered command ``d`` samples older."""
        return np.array(self._ring).T

    def update(self, F: np.ndarray, Y: np.ndarray, forgetting: float, p_max: float) -> None:
        """Add one filtered equation pair (``F`` (2, 5), ``Y`` (2, D + 1), N*m)."""
        self.R += F.T @ F
        self.B += F.T @ Y
        self.G += Y.T @ Y
        self.P = np.linalg.inv(self.R)
        if np.trace(self.P) < p_max * forgetting:
            self.R *= forgetting
            self.B *= forgetting
            self.G *= forgetting
            self.P /= forgetting
        self.excited += 1

    def rescore(self) -> None:
        """Re-identify ``w`` from the statistics (after ``warmup`` excited updates)."""
        if self.excited < self.warmup:
            return
        Q = self.G - self.B.T @ (self.P @ self.B)
        Q = 0.5 * (Q + Q.T)
        if self.arrival != "pattern":
            q = np.diag(Q)
            best, now = int(np.argmin(q)), int(np.argmax(self.w))
            if q[best] >= (1.0 - HYSTERESIS) * q[now]:
                return
            w = np.zeros(self.depth + 1)
            w[best] = 1.0
        else:
            w = _simplex_min(Q)
        self.w = w

    def parameters(self) -> np.ndarray:
        """``pi(w) = R^-1 B w`` (normalised parameters)."""
        return self.P @ (self.B @ self.w)

    @property
    def mean_age(self) -> float:
        """Mean dead time (periods) of ``w``."""
        return mean_age(self.w)


def mean_age(w: np.ndarray) -> float:
    """Mean age (periods) of an age distribution ``w`` on ``0 .. w.size - 1``."""
    return float(np.arange(w.size) @ w)


def _simplex_min(Q: np.ndarray) -> np.ndarray:
    """``argmin w^T Q w`` over ``w >= 0, sum w = 1`` (``Q`` symmetric positive semidefinite)."""
    lam, V = np.linalg.eigh(Q)
    L = np.sqrt(np.clip(lam, 0.0, None))[:, None] * V.T
    n = Q.shape[0]
    mu = 1e3 * math.sqrt(max(float(np.trace(Q)), 1e-300) / n)
    A = np.vstack([L, np.full((1, n), mu)])
    b = np.zeros(n + 1)
    b[-1] = mu
    w, _ = nnls(A, b)
    s = w.sum()
    return w / s if s > 0 else np.full(n, 1.0 / n)


def torque_weights(w: np.ndarray, horizon: int) -> np.ndarray:
    """Weights of the expected applied torque over the prediction horizon.

    Parameters
    ----------
    w : ndarray, shape (D + 1,)
        Age distribution of the dead time (periods).
    horizon : int
        Prediction samples ``s = 0 .. horizon - 1``.

    Returns
    -------
    ndarray, shape (horizon, D + 1)
        Row ``s`` weighs the command history ``A[j] = u[k - 1 - j]``: the torque applied over
        ``[t_{k+s}, t_{k+s+1})`` is ``u[k + s - d]`` with probability ``w_d``; commands not yet
        sent (``d <= s``) are represented by the newest, ``A[0]``. ``w = e_d``, ``horizon = d``
        gives the commands in flight exactly.
    """
    n = w.size
    W = np.zeros((horizon, n))
    for s in range(horizon):
        for d in np.flatnonzero(w):
            W[s, max(d - s - 1, 0)] += w[d]
    return W
