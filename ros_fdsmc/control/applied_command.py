"""Which command was applied in each period: the model and the applied commands fitted together.

Under an uncertain delay (jitter, loss) the torque applied over a period is one of the
controller's recent commands, a different one from period to period. A fit that pairs each
period with one fixed age, or with an expected torque, has an error in its torque that the
motion responds to (errors in variables), and its model is biased. Per period the model's
equation is exact: ``Phi_k pi = h u_applied`` (:func:`~ros_fdsmc.core.regressor.period_regressor`),
and with the right ``pi`` exactly one candidate ``u[k - 1 - j]``, ``j = 0 .. D``, satisfies it.

Over a window of the last ``W`` periods the model and the ages are found together by
alternation (hard-assignment expectation-maximisation): classify every period to the candidate
nearest ``Phi_k pi`` (least squares over the two joints), then fit ``pi`` to the filtered
equations of the classified torques (both sides low-pass filtered from rest at the window's
start: a linear combination of exact equations is exact), and repeat until no period changes
class. It starts from the current estimate; if that does not lead to an accepted fit, again
from the window's own single-dead-time fit, and keeps the lower cost. Measured on a 20 s Eq. 26
run under uniform 10-20 ms + 5 % loss, from a model 9 % off in ``beta``: all periods classified
right after 11 iterations, the model then within 2.5e-6 (the trapezoidal rule over the run's
violent start; tests/control/test_applied_command.py: a 3 s run's 2 s window, from the
same start, to 3e-7).

The result is used only when it explains the window at most half as badly as the single dead
time in use, or exactly (:data:`EXACT`) (:attr:`AppliedCommandFit.accepted`): with a fixed
delay both agree, and with sensor noise and no jitter the classification chases the noise
(measured: 0.9 times the single dead time's cost, refused).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ros_fdsmc.control.dead_time_id import mean_age

__all__ = ["EXACT", "MAX_ITER", "RATIO", "AppliedCommandEM", "AppliedCommandFit"]

#: Acceptance: the classified fit's cost at most this share of the single dead time's.
RATIO = 0.5
#: Alternations at most from each start.
MAX_ITER = 20

#: A fit whose residual is below this share of the filtered torque's energy explains the
#: window exactly, and is used even where one dead time explains it as well. Without sensor
#: noise the equations are exact to the trapezoidal rule of one Coriolis term: measured 5e-16
#: of the energy for the right classes, 6e-7 for a fit stuck 7 % off (Eq. 26 under jitter).
EXACT = 1e-10


@dataclass(frozen=True)
class AppliedCommandFit:
    """One window's fit.

    Attributes
    ----------
    parameters : ndarray, shape (5,)
        Normalised model ``pi / pi_nominal`` of the classified fit.
    ages : ndarray, shape (D + 1,)
        Share of the window's periods classified to each age (periods).
    mean_age : float
        Their mean (periods).
    cost, cost_fixed : float
        Residual sum of squares (N*m)^2 of the classified fit and of the fit with one dead
        time (the given one) on the same window.
    accepted : bool
        ``cost < ratio * cost_fixed`` or ``cost <`` :data:`EXACT` ``* energy``.
    """

    parameters: np.ndarray
    ages: np.ndarray
    mean_age: float
    cost: float
    cost_fixed: float
    accepted: bool


class AppliedCommandEM:
    """A window of period equations and commands, and their joint fit.

    Parameters
    ----------
    window : int
        Periods kept (``W``).
    depth : int
        Largest candidate age ``D`` (periods).
    h : float
        Control period (s).
    nominal : ndarray, shape (5,)
        Nominal base parameters (the normalisation).
    ratio : float
        Acceptance: the classified fit's cost below ``ratio`` times the fixed one's.
    max_iter : int
        Alternations at most per fit.
    """

    def __init__(self, window: int, depth: int, h: float, nominal: np.ndarray,
                 ratio: float = RATIO, max_iter: int = MAX_ITER) -> None:
        self.W, self.D, self.h = window, depth, h
        self.ratio, self.max_iter = ratio, max_iter
        self._nom = np.asarray(nominal, dtype=float)
        self._rows = np.zeros((window, 2, 5))
        self._cmds = np.zeros((window + depth, 2))  # command u[k-1] of period k, time order
        self._n = 0
        self._stage = (np.zeros((0, 1, 10)), np.zeros((0, 1, 2)))  # no staging: pushed here
        # compile (or load from numba's cache) now, not at the first fit: on the wall clock
        # that would be a burst of late ticks
        self._fit(np.zeros((1, 4, 10)), np.zeros((1, 8, 2)), 4, 3, 0.5, np.ones(5), 0)

    @property
    def full(self) -> bool:
        """``True`` once ``W`` periods have been pushed."""
        return self._n >= self.W

    def push(self, r1, r2, u_last: tuple[float, float]) -> None:
        """Add period ``[t_{k-1}, t_k)``: its regressor rows (physical, N*m*s per parameter)
        and the newest command ``u[k - 1]`` (N*m)."""
        i = self._n % self.W
        self._rows[i, 0] = r1
        self._rows[i, 1] = r2
        self._rows[i] *= self._nom
        self._cmds[self._n % (self.W + self.D)] = u_last
        self._n += 1

    @property
    def periods(self) -> int:
        """Periods in the window now (``min(pushed, W)``)."""
        return min(self._n, self.W)

    def fit(self, start: np.ndarray, age: int, a: float) -> AppliedCommandFit:
        """Alternate from the normalised model ``start``; ``age`` is the single dead time the
        result is compared with; ``a`` the filter pole (``exp(-h / T_f)``). The batched
        afdsmc's kernel with one member
        (:func:`~ros_fdsmc.core.applied_command_kernels.classified_fit`)."""
        return self._fit(self._rows.reshape(1, self.W, 10), self._cmds[None], self._n, self.D,
                         a, start, age)

    def _fit(self, rows, cmds, n, D, a, start, age) -> AppliedCommandFit:
        # numba loads here, not with the module (the player and recorder import this package)
        from ros_fdsmc.core.applied_command_kernels import classified_fit

        p = np.empty((5, 1))
        ages = np.empty((1, D + 1))
        ok = np.zeros(1, dtype=bool)
        costs = np.empty((1, 2))
        classified_fit(*self._stage, rows, cmds, n, np.array([D], dtype=np.int64), self.h, a,
                       np.asarray(start, dtype=float).reshape(5, 1),
                       np.array([age], dtype=np.int64), self.ratio, EXACT, self.max_iter, p,
                       ages, ok, costs)
        return AppliedCommandFit(p[:, 0], ages[0], mean_age(ages[0]), float(costs[0, 0]),
                                 float(costs[0, 1]), bool(ok[0]))
