"""Batched adaptive FDSMC (``afdsmc``) for B slaves at once, its dead time identified online.

Line for line :class:`ros_fdsmc.control.afdsmc.AFDSMCController` with ``identify_delay`` on and
``arrival='classify'`` (the default) or ``'fixed'``: per member the filtered period regressor
and the filtered command bank of the candidate dead times ``0 .. delay_search``, the
sufficient statistics of the least-squares fit
(:class:`~ros_fdsmc.control.dead_time_id.DeadTimeIdentifier`), the dead time of least residual
(with the loop's hysteresis), the projected estimate ``pi^`` in the law and in the predictor
(explicit midpoint over the commands in flight plus the filtered torque residual), the
master's Taylor prediction over each member's horizon. With ``'classify'`` also the window of
the last ``classify_window`` periods' regressor rows and commands, and every
``classify_every`` the fit of the model together with which command was applied in each
period (:class:`~ros_fdsmc.control.applied_command.AppliedCommandEM`), accepted as in the
loop; while a member's fit is accepted its ``pi^`` at each excited update is the fit's, its
torque offset zero, and its predictor runs over the expected torques of the fit's age
histogram (horizon its mean age, rounded down), so the bank's dead time and the horizon are
separate per-member arrays. The estimator, the classified fit, the predictor and the law's
torque rate run in compiled kernels (:mod:`ros_fdsmc.core.afdsmc_kernels`,
:mod:`ros_fdsmc.core.applied_command_kernels`, :mod:`ros_fdsmc.core.age_flight_kernels`),
the fractional operators and the rest of the law are the batched FDSMC's
(:class:`~ros_fdsmc.control.batch.batched_fdsmc.BatchedFDSMC`).

Gains, the start guess (``assumed_dead_time`` or the slave's dead time) and ``delay_search``
may differ per member; the estimator's options (:data:`SHARED_AFDSMC`) are shared by a batch.
Not batched (refused with one line): ``identify_delay`` off or a zero start guess (the plain
RLS of the loop), ``arrival='pattern'``, ``predictor='rk4'``, ``slave_accel='model'`` and the
controller's own measurement noise (the atlas adds its noise to the sample instead).

As in the batched FDSMC, the loop controller's guards for a failed step (hold the last command
on a math domain error or a non-finite result, reject a non-finite sample) are not reproduced:
a member whose model or prediction blows up sends NaN and is frozen by the batched simulator
when its error does; the loop run blows up within a few samples of it (tested: both diverge,
trajectories equal up to the first divergence).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ros_fdsmc.control.afdsmc import AFDSMCConfig
from ros_fdsmc.control.applied_command import EXACT, MAX_ITER, RATIO
from ros_fdsmc.control.batch.batched_fdsmc import BatchedFDSMC
from ros_fdsmc.control.dead_time_id import HYSTERESIS, mean_age
from ros_fdsmc.control.fdsmc import taylor_ahead
from ros_fdsmc.core.afdsmc_kernels import (
    estimator_update,
    flight_rk2,
    regressor_filter,
    torque_rate_each,
)
from ros_fdsmc.core.age_flight_kernels import age_weights, flight_rk2_weighted
from ros_fdsmc.core.applied_command_kernels import classified_fit
from ros_fdsmc.core.robot import NOMINAL, RobotParams
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory
from ros_fdsmc.core.validate import whole_periods
from ros_fdsmc.errors import ParameterError

#: The estimator's options a batch shares.
SHARED_AFDSMC = ("filter_time", "forgetting", "p0", "p_max", "excitation", "bound_low",
                 "bound_high", "adapt", "disturbance", "predictor", "update_every",
                 "identify_delay", "arrival", "delay_every", "delay_warmup",
                 "classify_window", "classify_every")
#: Options the batched form does not have, with the values it runs.
BATCHED_ONLY = {"identify_delay": True, "predictor": "rk2", "slave_accel": "difference",
                "noise_theta": 0.0, "noise_dtheta": 0.0}
#: The arrival models the batched form runs.
BATCHED_ARRIVALS = ("classify", "fixed")


class BatchedAFDSMC(BatchedFDSMC):
    """Adaptive FDSMC for B slaves.

    Parameters
    ----------
    configs : sequence of AFDSMCConfig, length B
    h : float
        Control period (s).
    reference : ReferenceTrajectory
    pd : PDGains
    model, master_model : RobotParams
        The start of the estimate (and the scale of its bounds) and the master's model.
    delay_steps : array_like of int, shape (B,)
        Each member's start guess of the dead time (periods, > 0).
    """

    def __init__(self, configs: Sequence[AFDSMCConfig], h: float,
                 reference: ReferenceTrajectory, pd: PDGains, model: RobotParams = NOMINAL,
                 master_model: RobotParams = NOMINAL, delay_steps=0) -> None:
        first = configs[0]
        for name in SHARED_AFDSMC:
            vals = {getattr(c, name) for c in configs}
            if len(vals) != 1:
                raise ParameterError(f"a batch shares one `{name}`; got {sorted(map(str, vals))}")
        for name, val in BATCHED_ONLY.items():
            bad = [getattr(c, name) for c in configs if getattr(c, name) != val]
            if bad:
                raise ParameterError(f"the batched afdsmc runs `{name}` = {val!r} only; got "
                                     f"{bad[0]!r} (use `ros-fdsmc simulate` for it)")
        if first.arrival not in BATCHED_ARRIVALS:
            raise ParameterError(f"the batched afdsmc runs `arrival` in {BATCHED_ARRIVALS} "
                                 f"only; got {first.arrival!r} (use `ros-fdsmc simulate` for "
                                 "it)")
        B = len(configs)
        guess = np.broadcast_to(np.asarray(delay_steps, dtype=np.int64), (B,)).copy()
        if (guess <= 0).any():
            raise ParameterError("the batched afdsmc identifies the dead time from a start "
                                 "guess >= one period; got a dead time of 0 (give "
                                 "assumed_dead_time > 0, or use `ros-fdsmc simulate`)")
        super().__init__(configs, h, reference, pd, model=model, master_model=master_model,
                         delay_steps=guess)
        self._id_depth = np.array([max(whole_periods("delay_search", c.delay_search, h), int(g))
                                   for c, g in zip(configs, guess, strict=True)],
                                  dtype=np.int64)
        n = int(self._id_depth.max()) + 1
        self._depth = n + 1  # commands by sample: the flight (<= n - 1 old) and u[k - 1]
        self._hist = np.zeros((self._depth, 2, B))
        self._nom = np.array(model.coeffs, dtype=float)
        self._alpha = math.exp(-h / first.filter_time)
        self._g = (1.0 - self._alpha) / h
        self._warm = math.ceil(first.delay_warmup / (h * first.update_every))
        self._keep = 1.0 - HYSTERESIS
        p0 = first.p0
        eye = np.eye(5) / p0
        self._R = np.repeat(eye[None], B, axis=0)
        self._Bs = np.repeat((eye @ np.ones(5))[None, :, None], n, axis=2).repeat(B, axis=0)
        self._Gd = np.full((B, n), 5.0 / p0)
        self._P = np.repeat((np.eye(5) * p0)[None], B, axis=0)
        self._excited = np.zeros(B, dtype=np.int64)
        self._dhat = guess  # the bank's dead time (periods)
        self._hor = self._dhat  # the predictor's horizon (its own array with 'classify')
        self._classify = first.arrival == "classify"
        self._use = np.zeros(B, dtype=bool)  # members whose classified fit is accepted
        self._costs = np.zeros((B, 2))  # its cost and the single dead time's
        self._fitp = np.zeros((5, B))
        W = 0
        if self._classify:
            W = whole_periods("classify_window", first.classify_window, h)
            self._every = whole_periods("classify_every", first.classify_every, h)
            self._ages = np.zeros((B, n))
            self._hor = guess.copy()
            self._w0 = np.zeros((n, B))  # the predictor's weights (age_weights)
            self._aw = np.zeros((n, B))
            self._top = np.zeros(B, dtype=np.int64)
            self._weights(np.ones(B, dtype=bool))
        E = self._every if W else 0
        self._rows = np.zeros((B, W, 10))  # the classified fit's window (push j: slot j % W)
        self._cmds = np.zeros((B, W + n - 1 if W else 0, 2))  # its commands (j % C)
        self._stage_rows = np.zeros((E, B, 10))  # the pushes since the last fit (j % E)
        self._stage_cmds = np.zeros((E, B, 2))
        self.d = self._hor
        self._pn = np.ones((5, B))
        self._chat = np.repeat(self._nom[:, None], B, axis=1)
        self._dist = np.zeros((2, B))
        self._phi = np.zeros((10, B))
        self._yring = np.zeros((n, 2, B))  # filtered command channel by sample % n
        self._x_prev: np.ndarray | None = None
        self._n_id = 0
        self._predict = first.compensation != "none"

    @property
    def estimate(self) -> np.ndarray:
        """``pi^ = (J1, J2, beta, D1, D2)`` of every member now, shape (5, B)."""
        return self._chat.copy()

    @property
    def dead_time_hat(self) -> np.ndarray:
        """The dead time each member uses now (s), shape (B,), the loop's ``diagnostics[-1]``:
        the bank's, or with an accepted classified fit the mean age of its classes (the
        predictor's horizon is then :attr:`horizon`, that mean rounded down)."""
        L = self._dhat.astype(float)
        if self._classify:
            for b in np.flatnonzero(self._use):  # the loop's arithmetic, member by member
                n = int(self._id_depth[b]) + 1
                L[b] = mean_age(self._ages[b, :n])
        return L * self.h

    @property
    def horizon(self) -> np.ndarray:
        """The predictor's horizon of each member now (periods), shape (B,)."""
        return self._hor.copy()

    def _torque_step(self, x, pterm, dde, lw, jm) -> np.ndarray:
        return torque_rate_each(self._T, x[:4], x[4:], pterm, dde, lw, self._law_gains,
                                float(jm[0]), float(jm[1]), self.h, self._chat)

    def _identify(self, k: int, s: np.ndarray) -> None:
        """The estimator on ``[t_{k-1}, t_k)``: filters every sample, an update every
        ``update_every`` (the loop's ``_identify_bank``)."""
        c = self.cfg
        slot = k % self._yring.shape[0]
        j = self._n_id  # this period's push into the classified fit's window
        regressor_filter(self._x_prev, s, self.h, self._alpha, self._nom, self._phi,
                         self._yring, slot, self._hist[(k - 1) % self._depth],
                         self._stage_rows, j % max(self._stage_rows.shape[0], 1),
                         self._stage_cmds, j % max(self._stage_cmds.shape[0], 1))
        self._n_id += 1
        if self._classify and self._n_id % self._every == 0:
            classified_fit(self._stage_rows, self._stage_cmds, self._rows, self._cmds,
                           self._n_id, self._id_depth, self.h,
                           self._alpha, self._pn, self._dhat, RATIO, EXACT, MAX_ITER,
                           self._fitp, self._ages, self._use, self._costs)
            self._weights(np.ones(self.B, dtype=bool))
        if self._n_id % c.update_every:
            return
        before = self._dhat.copy() if self._classify else None
        estimator_update(self._phi, self._yring, slot, self._g, c.excitation, c.forgetting,
                         c.p_max, self._keep, self._R, self._Bs, self._Gd, self._P,
                         self._excited, self._dhat, self._id_depth, c.delay_every, self._warm,
                         self._pn, self._chat, self._dist, self._nom, c.bound_low,
                         c.bound_high, c.adapt, c.disturbance, self._use, self._fitp)
        if before is not None:
            moved = (before != self._dhat) & ~self._use  # a new dead time of the bank in use
            if moved.any():
                self._weights(moved)

    def _weights(self, todo: np.ndarray) -> None:
        """The loop's ``_set_weights`` for the members ``todo``: horizon and torque weights
        of the accepted fit's ages, else of the bank's dead time."""
        age_weights(self._use, self._ages, self._dhat, self._hor, self._w0, self._aw,
                    self._top, todo)

    def _step(self, k: int, t: float, m: tuple, s: np.ndarray) -> np.ndarray:
        h = self.h
        if self._x_prev is not None:
            self._identify(k, s)
        self._x_prev = s[:4].copy()
        am, jm, a_s = self._rates(m, s, True)
        if (pd := self._before_activation(k, t, s)) is not None:
            return pd
        x = self._x
        now = np.array([*m[:4], *am])[:, None]
        d = self._hor
        if not self._predict:
            x[:4], x[4:] = s[:4], a_s
            return self._law(x, now, jm)
        if self._classify:
            flight_rk2_weighted(s, a_s, self._hist, k, d, self._w0, self._aw, self._top, h,
                                self._chat, self._dist, x)
        else:
            flight_rk2(s, a_s, self._hist, k, d, h, self._chat, self._dist, x)
        if (d == d[0]).all():  # one horizon (the common case)
            return self._law(x, self._master_ahead(int(d[0]), m, am, jm, now), jm)
        mp = np.empty((6, self.B))  # the master on floats per distinct horizon, as the loop
        for dv in np.unique(d):
            mp[:, d == dv] = self._master_ahead(int(dv), m, am, jm, now)
        return self._law(x, mp, jm)

    def _master_ahead(self, d: int, m, am, jm, now: np.ndarray) -> np.ndarray:
        """The master's Taylor prediction over ``d`` periods (6, 1); ``now`` for ``d = 0``."""
        if d <= 0:
            return now
        xm_p, am_p = taylor_ahead(m[:4], am, jm, d * self.h)
        return np.array([*xm_p, *am_p])[:, None]
