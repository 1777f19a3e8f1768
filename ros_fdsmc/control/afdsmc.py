"""Adaptive FDSMC (``afdsmc``): the FDSMC whose model is identified online.

The law and the dead-time predictor of :class:`~ros_fdsmc.control.fdsmc.FDSMCController` use
the model's five base parameters ``pi = (J1, J2, beta, D1, D2)``
(:mod:`ros_fdsmc.core.regressor`). Here they are the current estimate ``pi^``, identified
from what a real controller knows:

* the slave's measured state ``x_k = (theta, dtheta)`` at every sample (never differentiated);
* its own commands, and the torque applied over ``[t_{k-1}, t_k)`` = the command it sent
  ``d`` samples before (``d`` = the dead time it assumes).

Estimator (filtered integral form, recursive least squares with forgetting)
---------------------------------------------------------------------------
Over one period the model integrates to ``Phi_k pi = h tau_{k-1-d}`` with ``Phi_k = W(x_k) -
W(x_{k-1}) + int N dt`` (generalised momentum ``W pi = M dtheta``, velocity terms ``N``; exact
but for the trapezoidal rule on one Coriolis term,
:func:`~ros_fdsmc.core.regressor.period_regressor`). Both sides are low-pass filtered, ``z_k =
a z_{k-1} + (Phi_k, h tau)`` with ``a = exp(-h / T_f)`` (any linear combination of exact
equations is exact; the filter turns a one-period equation, whose signal ``h tau`` is 1000x
below its velocity noise, into one over ~``T_f``). The filtered pair feeds a two-output RLS in
parameters normalised by the nominal ones, with exponential forgetting and a covariance bounded
by ``p_max`` (no wind-up), updated every ``update_every`` samples (the filters run every
sample); the update is frozen while the filtered regressor is below ``excitation`` (robot at
rest: no information). The model the law and the predictor use is the RLS estimate projected on
physical values: each parameter in ``[bound_low, bound_high] x nominal`` and ``beta^2 <= 3/4 J1
J2`` (true of every robot of Eq. 22, and keeps ``M^`` positive definite: ``det M^ >= J1 J2 /
4``). The RLS itself runs unprojected: clipping its state during the first violent transient
biased it by 1.5 % for seconds (measured), since its covariance does not know the clip; the
unconstrained RLS estimate is the least-squares solution of exact equations. Both start at the
nominal model.

Prediction through the dead time
--------------------------------
The slave state ``d`` periods ahead is the estimated model integrated (explicit midpoint or
RK4, one step per period) over the commands in flight, plus a torque offset: the
filtered equation residual ``(y_f - Phi_f pi^) / (h / (1 - a))`` (N*m), the part of the
applied torque the current model does not explain (``disturbance=True``). With ``pi^ = pi``
the prediction is exact, and the remaining error is the law's own tracking error of the
predicted error, set by the gains (the ``AFDSMC`` preset is retuned for it; see
docs/controller.md, "Adaptive FDSMC").

Dead time identified, not assumed (``identify_delay``, default on)
----------------------------------------------------------------
The controller is never told the realised delays. With ``identify_delay`` the torque the
estimator pairs with each period is not "the command sent ``d`` samples before" for an assumed
``d``: the least-squares fit runs over a bank of candidate dead times ``0 .. delay_search``
(:mod:`ros_fdsmc.control.dead_time_id`), and the age distribution ``w`` of the applied
command (one dead time, ``arrival='fixed'``, or a distribution under jitter, ``'pattern'``)
is the one whose best-fit model explains the measured motion with the least residual. The
model used is then the fit for that ``w``; the predictor's horizon is its mean dead time
(rounded down) and its torques over the horizon their expectation under ``w``
(:func:`~ros_fdsmc.control.dead_time_id.torque_weights`). The configured (or assumed) dead
time is only the start guess.

Measurement noise (``noise_theta``, ``noise_dtheta``, rad and rad/s, seeded by
``noise_seed``) can be added to the slave's sample as the controller sees it, to study
sensor noise; the draw order is one 4-vector per sample, so graph and reference agree.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ros_fdsmc.control.applied_command import AppliedCommandEM
from ros_fdsmc.control.dead_time_id import (
    ARRIVALS,
    DeadTimeIdentifier,
    mean_age,
    torque_weights,
)
from ros_fdsmc.control.fdsmc import FDSMCConfig, FDSMCController, config_from
from ros_fdsmc.control.flight import rk2_flight, rk4_flight
from ros_fdsmc.core.regressor import BASE_NAMES, period_regressor
from ros_fdsmc.core.robot import NOMINAL, RobotParams, acceleration
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory
from ros_fdsmc.core.validate import (
    choice,
    in_open_interval,
    non_negative,
    positive,
    positive_int,
    whole_periods,
)
from ros_fdsmc.errors import ParameterError


@dataclass(frozen=True)
class AFDSMCConfig(FDSMCConfig):
    """The FDSMC's options (:class:`FDSMCConfig`) and the estimator's.

    Parameters
    ----------
    filter_time : float
        ``T_f`` (s) of the regressor/torque low-pass filter (> 0).
    forgetting : float
        RLS forgetting factor per sample, in (0, 1]; memory ``~h / (1 - forgetting)``.
    p0 : float
        Initial covariance of the normalised parameters (> 0).
    p_max : float
        Bound on the trace of the covariance (no wind-up).
    excitation : float
        Freeze threshold (N*m) on the Frobenius norm of the filtered regressor (normalised
        parameters, scaled by the filter's DC gain ``(1 - a) / h`` to N*m).
    bound_low, bound_high : float
        Physical box of each parameter, as multiples of the nominal one.
    adapt : bool
        ``False`` keeps the nominal model (the retuned FDSMC with the RK4 predictor).
    disturbance : bool
        Add the filtered torque residual to the predictor.
    predictor : {'rk2', 'rk4'}
        Integrator of the predictor, one step per period: explicit midpoint (default; as
        accurate here, measured, at half the cost) or RK4 (the slave simulator's own
        arithmetic: with ``pi^ = pi`` the prediction is then exact to the last bit).
    update_every : int
        RLS update every this many samples (the filters run every sample).
    noise_theta, noise_dtheta : float
        Standard deviation of the measurement noise on the slave's theta (rad) and dtheta
        (rad/s) as the controller sees them (0 = none).
    noise_seed : int
        Seed of that noise.
    identify_delay : bool
        Identify the dead time (and the arrival pattern) online; ``False`` trusts the
        configured (or ``assumed_dead_time``) one, the estimator then a plain RLS.
    delay_search : float
        Largest candidate dead time (s), a whole number of periods; at least the start guess.
    arrival : {'classify', 'fixed', 'pattern'}
        ``'classify'`` (default): the bank's single dead time, and over a sliding window the
        model fitted together with which command was applied in each period
        (:mod:`ros_fdsmc.control.applied_command`), used when it explains the window better;
        ``'fixed'``: one dead time only; ``'pattern'``: an age distribution from the bank.
    delay_every : int
        Re-identify the delay every this many estimator updates.
    delay_warmup : float
        Moving time (s, counted in excited estimator updates) before the identified delay
        replaces the start guess.
    classify_window : float
        Window (s) of the classified fit, a whole number of periods (> 0).
    classify_every : float
        The classified fit is redone every this many seconds, a whole number of periods.
    """

    K_p: float = 100.0
    K_d: float = 2.0
    K_f: float = 0.05
    filter_time: float = 0.02
    forgetting: float = 0.9995
    p0: float = 1.0
    p_max: float = 10.0
    excitation: float = 0.01
    bound_low: float = 0.02
    bound_high: float = 10.0
    adapt: bool = True
    disturbance: bool = True
    predictor: str = "rk2"
    update_every: int = 5
    noise_theta: float = 0.0
    noise_dtheta: float = 0.0
    noise_seed: int = 0
    identify_delay: bool = True
    delay_search: float = 0.05
    arrival: str = "classify"
    delay_every: int = 1
    delay_warmup: float = 0.0
    classify_window: float = 2.0
    classify_every: float = 0.2

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("filter_time", "p0", "p_max", "bound_low", "bound_high"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        for name in ("excitation", "noise_theta", "noise_dtheta"):
            object.__setattr__(self, name, non_negative(name, getattr(self, name)))
        f = self.forgetting
        if f != 1.0:
            f = in_open_interval("forgetting", f, 0.0, 1.0)
        object.__setattr__(self, "forgetting", f)
        object.__setattr__(self, "update_every", positive_int("update_every",
                                                               self.update_every))
        choice("predictor", self.predictor, ("rk2", "rk4"))
        choice("arrival", self.arrival, ARRIVALS)
        object.__setattr__(self, "delay_every", positive_int("delay_every", self.delay_every))
        for name in ("classify_window", "classify_every"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        for name in ("delay_search", "delay_warmup"):
            object.__setattr__(self, name, non_negative(name, getattr(self, name)))
        if self.bound_low >= 1.0 or self.bound_high <= 1.0:
            raise ParameterError(f"`bound_low` = {self.bound_low} must be < 1 and "
                                 f"`bound_high` = {self.bound_high} > 1 (the nominal model "
                                 "is the start)")
        if self.noise_seed != int(self.noise_seed) or self.noise_seed < 0:
            raise ParameterError(f"`noise_seed` = {self.noise_seed!r} must be an integer >= 0")
        object.__setattr__(self, "noise_seed", int(self.noise_seed))


#: The project's adaptive FDSMC (gains retuned for the exact predictor, docs/controller.md).
AFDSMC = AFDSMCConfig()


class AFDSMCController(FDSMCController):
    """The adaptive FDSMC as a :class:`~ros_fdsmc.control.base.SlaveController`.

    Same arguments as :class:`FDSMCController`; ``model`` is the starting estimate (the
    nominal robot) and the scale of the physical bounds.
    """

    diagnostic_labels = (*FDSMCController.diagnostic_labels,
                         *(f"{n}_hat" for n in BASE_NAMES), "dist1", "dist2", "dead_time_hat")

    def __init__(self, config: AFDSMCConfig, h: float, reference: ReferenceTrajectory,
                 pd: PDGains, model: RobotParams = NOMINAL, master_model: RobotParams = NOMINAL,
                 delay_steps: int = 0, keep_history: bool = False) -> None:
        self._nominal = np.asarray(model.coeffs, dtype=float)
        self._guess = delay_steps
        self._id_depth = 0
        if config.identify_delay and delay_steps > 0:
            self._id_depth = max(whole_periods("delay_search", config.delay_search, h),
                                 delay_steps)
        super().__init__(config, h, reference, pd, model=model, master_model=master_model,
                         delay_steps=delay_steps, keep_history=keep_history)

    def retune(self, config: AFDSMCConfig) -> None:
        """:meth:`FDSMCController.retune`, and the estimator's gains: a new ``filter_time``
        changes the filter pole from the next sample on (its state is kept); ``forgetting``,
        ``p_max``, ``excitation`` and the bounds act from the next RLS update."""
        super().retune(config)
        self._alpha = math.exp(-self.h / config.filter_time)

    def _reset_state(self) -> None:
        super()._reset_state()
        c = self.cfg
        self._pn = np.ones(5)  # normalised estimate pi^ / pi_nominal
        self._P = np.eye(5) * c.p0
        self._phi_f = [0.0] * 10
        self._y_f = (0.0, 0.0)
        self._nominal_t = tuple(self._nominal.tolist())
        self._alpha = math.exp(-self.h / c.filter_time)
        self._dist = (0.0, 0.0)
        self._n_id = 0
        self._x_prev: tuple[float, float, float, float] | None = None
        self._u_applied = (0.0, 0.0)  # torque over [t_k, t_{k+1}) (the oldest in flight)
        self._rng = np.random.default_rng(c.noise_seed)
        self.c_hat = tuple(self._nominal.tolist())
        self._dt_id = self._em = self._em_fit = None
        if self._id_depth:
            self.delay_steps = self._guess
            warm = math.ceil(c.delay_warmup / (self.h * c.update_every))
            self._dt_id = DeadTimeIdentifier(self._id_depth, self._guess, c.p0, c.arrival, warm)
            n = self._id_depth + 1
            self._sent = deque([(0.0, 0.0)] * n, maxlen=n)  # commands sent, newest first
            if c.arrival == "classify":
                self._em = AppliedCommandEM(whole_periods("classify_window", c.classify_window,
                                                          self.h), self._id_depth, self.h,
                                            self._nominal)
                self._em_every = whole_periods("classify_every", c.classify_every, self.h)
            self._set_weights()

    @property
    def estimate(self) -> tuple[float, float, float, float, float]:
        """``pi^ = (J1, J2, beta, D1, D2)`` now."""
        return self.c_hat

    @property
    def diagnostics(self) -> tuple[float, ...]:
        """``(S1, S2, dT1, dT2, J1^, J2^, beta^, D1^, D2^, dist1, dist2, L^)`` of the last
        step (``L^`` the dead time, s, the predictor uses: the identified mean; while the
        classified fit is in use the mean age of its classes)."""
        if self._em_fit is not None:  # the classified ages' mean
            L = self._em_fit.mean_age
        else:
            L = self._dt_id.mean_age if self._dt_id is not None else self.delay_steps
        return (*self._diag, *self.c_hat, *self._dist, L * self.h)

    @property
    def arrival_estimate(self) -> np.ndarray | None:
        """Identified age distribution (periods ``0 .. D``); ``None`` without identification."""
        return None if self._dt_id is None else self._dt_id.w.copy()

    def step(self, k, t, master, slave):
        out = super().step(k, t, master, slave)  # with identification: keep what was sent
        if self._dt_id is not None:
            self._sent.appendleft((float(out[0]), float(out[1])))
        return out

    def _measured(self, s):  # the slave sample as the controller sees it (seeded noise)
        c = self.cfg
        if c.noise_theta <= 0.0 and c.noise_dtheta <= 0.0:
            return s
        n = self._rng.standard_normal(4)
        return (s[0] + c.noise_theta * n[0], s[1] + c.noise_theta * n[1],
                s[2] + c.noise_dtheta * n[2], s[3] + c.noise_dtheta * n[3], s[4], s[5])

    def _step(self, k, t, m, s):
        if self._dt_id is not None:
            return self._step_identifying(k, t, m, s)
        s = self._measured(s)
        x = (s[0], s[1], s[2], s[3])
        if self._x_prev is not None:
            self._identify(self._x_prev, x, self._u_applied)
        self._x_prev = x
        self._u_applied = self._flight.pending()[0] if self.delay_steps > 0 else None
        out = super()._step(k, t, m, s)
        if self._u_applied is None:  # no dead time: the command acts at once
            self._u_applied = out
        return out

    def _step_identifying(self, k, t, m, s):
        s = self._measured(s)
        x = (s[0], s[1], s[2], s[3])
        if self._x_prev is not None:
            self._identify_bank(self._x_prev, x)
        self._x_prev = x
        return FDSMCController._step(self, k, t, m, s)

    def _identify_bank(self, x0, x1) -> None:
        """One filtered step of the candidate bank on ``[t_{k-1}, t_k)``; every
        ``update_every`` samples the statistics, every ``delay_every`` updates the delay."""
        c, h, a, nom = self.cfg, self.h, self._alpha, self._nominal_t
        ident = self._dt_id
        r1, r2 = period_regressor(x0, x1, h)
        f = self._phi_f
        self._phi_f = [a * f[j] + r1[j] * nom[j] for j in range(5)] + [
            a * f[5 + j] + r2[j] * nom[j] for j in range(5)]
        ident.filter_step(a, h, self._sent[0])
        self._n_id += 1
        em = self._em
        if em is not None:  # the applied commands classified over the window
            em.push(r1, r2, self._sent[0])
            if self._n_id % self._em_every == 0:
                fit = em.fit(self._pn, int(np.argmax(ident.w)), a)
                had = self._em_fit is not None
                self._em_fit = fit if fit.accepted else None
                if had or fit.accepted:
                    self._set_weights()
        if self._n_id % c.update_every:
            return
        g = (1.0 - a) / h
        F = np.array(self._phi_f).reshape(2, 5) * g
        Y = ident.bank() * g
        if math.sqrt(float(np.sum(F * F))) > c.excitation:
            ident.update(F, Y, c.forgetting, c.p_max)
            if ident.excited % c.delay_every == 0:
                w_old = ident.w
                ident.rescore()
                if not np.array_equal(w_old, ident.w):
                    self._set_weights()
            self._pn = (ident.parameters() if self._em_fit is None
                        else self._em_fit.parameters)
            if c.adapt:
                used = _project(self._pn.copy(), c, self._nominal)
                self.c_hat = tuple((used * self._nominal).tolist())
        if c.disturbance:
            if self._em_fit is not None:  # the classified fit explains the window
                r = np.zeros(2)
            else:
                r = Y @ ident.w - F @ (self._pn if c.adapt else np.ones(5))
            self._dist = (float(r[0]), float(r[1]))

    def _set_weights(self) -> None:
        w = self._dt_id.w  # the predictor's horizon and torque weights for the identified w
        if self._em_fit is not None:  # the classified ages of the window
            w = self._em_fit.ages
        self.delay_steps = int(math.floor(mean_age(w) + 1e-9))
        nz = np.flatnonzero(w)
        self._delta = int(nz[0]) if nz.size == 1 else None  # one dead time: the flight itself
        self._tw = torque_weights(w, self.delay_steps)

    def _identify(self, x0, x1, u) -> None:
        """One filtered RLS step on the period ``[t_{k-1}, t_k)`` (``u`` applied over it)."""
        c, h, a, nom = self.cfg, self.h, self._alpha, self._nominal_t
        r1, r2 = period_regressor(x0, x1, h)
        f = self._phi_f  # 10 floats: the two filtered rows, normalised parameters
        self._phi_f = [a * f[j] + r1[j] * nom[j] for j in range(5)] + [
            a * f[5 + j] + r2[j] * nom[j] for j in range(5)]
        self._y_f = (a * self._y_f[0] + h * u[0], a * self._y_f[1] + h * u[1])
        self._n_id += 1
        if not (c.adapt or c.disturbance) or self._n_id % c.update_every:
            return
        g = (1.0 - a) / h  # filter DC gain: the filtered equation in N*m
        F = np.array(self._phi_f).reshape(2, 5) * g
        y = np.array(self._y_f) * g
        if c.adapt and math.sqrt(float(np.sum(F * F))) > c.excitation:
            P = self._P
            PF = P @ F.T
            S = np.eye(2) * c.forgetting + F @ PF
            K = np.linalg.solve(S, PF.T).T
            self._pn = self._pn + K @ (y - F @ self._pn)
            P = P - K @ PF.T
            if np.trace(P) < c.p_max * c.forgetting:
                P = P / c.forgetting
            self._P = 0.5 * (P + P.T)
            used = _project(self._pn.copy(), c, self._nominal)
            self.c_hat = tuple((used * self._nominal).tolist())
        if c.disturbance:
            r = y - F @ self._pn
            self._dist = (float(r[0]), float(r[1]))

    def _predict_slave(self, xs, a_s, effort):
        """RK4 of the estimated model over the commands in flight, with the torque offset."""
        o1, o2 = self._dist
        cf = self.c_hat
        if self._dt_id is not None:
            sent = self._sent  # u[k-1], u[k-2], ...
            if self._delta is not None:
                flight = [sent[j] for j in range(self._delta - 1, -1, -1)]
            else:
                flight = (self._tw @ np.array(sent)).tolist()
        else:
            flight = self._flight.pending()
        integrate = rk4_flight if self.cfg.predictor == "rk4" else rk2_flight
        x = integrate(xs, flight, o1, o2, cf, self.h)
        last = flight[-1] if flight else self._out
        return x, acceleration(x[1], x[2], x[3], last[0] + o1, last[1] + o2, cf)


def _project(pn: np.ndarray, c: AFDSMCConfig, nominal: np.ndarray) -> np.ndarray:
    """Normalised estimate onto the physical set (box, then ``beta^2 <= 3/4 J1 J2``)."""
    pn = np.clip(pn, c.bound_low, c.bound_high)
    beta_max = math.sqrt(0.75 * pn[0] * nominal[0] * pn[1] * nominal[1]) / nominal[2]
    if pn[2] > beta_max:
        pn[2] = beta_max
    return pn


def afdsmc_config_from(base: AFDSMCConfig, overrides: dict) -> AFDSMCConfig:
    """``base`` with ``overrides`` (unknown names raise ParameterError listing the known)."""
    return config_from(base, overrides, "AFDSMC")

