"""Fractional dynamic sliding mode control (FDSMC), paper Eq. 9-16 and 23-25.

Tracking error ``e = theta_s - theta_m`` per joint. Two sliding surfaces:

``paper``     ``S = K_p de + K_d D^lam de + K_f D^(lam+1) de``  (Eq. 24 integrated)
``position``  ``S = K_p e + K_d D^lam de + K_f D^lam dde``      (adds a position term)

Setting ``dS/dt = -K_s sw(S)`` (Eq. 12; ``sw`` = sgn, or sat(S/phi) with a boundary layer) and
using the composition rules of Table 1 (zero initial conditions at the activation instant)
gives the error jerk the controller asks for:

``paper``     ``e3 = -(K_p/K_f) D^(1-lam) de - (K_d/K_f) dde - (K_s/K_f) D^(-lam) sw(S)``
``position``  ``e3 = -(K_p/K_f) D^(-lam) de  - (K_d/K_f) dde - (K_s/K_f) D^(-lam) sw(S)``

With ``dd theta_s = M^-1 (T - h)`` the dynamic law (Eq. 14/23) is

``dT/dt = M^ (theta_m''' + e3) + dM^/dt dd theta_s + dh^/dt``

and the command is ``T = T(t_a) + integral dT/dt`` from the activation instant ``t_a``, starting
at the torque commanded there, so the command is continuous (no chattering). Hats are the
controller's nominal model. Before ``t_a`` the slave runs its own PD on the reference.

Discretisation at the control period ``h``: the fractional operators are Grünwald-Letnikov
(full memory from ``t_a``, :class:`~ros_fdsmc.fractional.StreamingDifferintegral`); the
master's jerk is the backward difference of its model acceleration (from its measured state and
applied torque); the slave's acceleration is the backward difference of its measured velocity
(``slave_accel='difference'``) or its model acceleration (``'model'``); ``T`` is integrated by
forward Euler, ``T_k = T_{k-1} + h dT/dt_k``.

Dead-time compensation (``compensation='predictor'``): the slave state ``L`` ahead is
predicted by integrating the nominal model over the controller's own commands still in flight,
and the master's by a Taylor expansion; the law then acts on the predicted error. When the
controller is told delay bounds ``d_min < d_max`` (uncertain delay, newest-arrival rule), the
torques over the horizon are their expectation given which command the slave's ``effort``
shows applied (:mod:`ros_fdsmc.control.arrival`) and the horizon is the mean age of the
applied command (:func:`~ros_fdsmc.control.arrival.effective_age`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ros_fdsmc.control.arrival import predictor_plan
from ros_fdsmc.control.base import JointSample
from ros_fdsmc.core.delay import DelayLine
from ros_fdsmc.core.robot import (
    NOMINAL,
    RobotParams,
    acceleration,
    bias_torque_rate,
    mass_matrix,
    mass_matrix_rate,
)
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory, pd_torque
from ros_fdsmc.core.validate import choice, in_open_interval, non_negative, positive
from ros_fdsmc.errors import DataError, ParameterError
from ros_fdsmc.fractional import StreamingDifferintegral
from ros_fdsmc.fractional.variable_order import HistoryOperator

SURFACES = ("paper", "position")
SWITCHES = ("sgn", "sat")
ACCEL_SOURCES = ("difference", "model")
COMPENSATIONS = ("none", "predictor", "predictor-open")


@dataclass(frozen=True)
class FDSMCConfig:
    """Gains and options of the FDSMC (see module docstring).

    Parameters
    ----------
    surface : {'paper', 'position'}
    K_s : float
        Reaching gain (> 0).
    K_p, K_d, K_f : float
        Surface gains (> 0).
    lam : float
        Fractional order ``lambda`` in (0, 1); ``integer=True`` replaces every fractional
        operator by the integer one it generalises (the integer-order DSMC baseline).
    switch : {'sgn', 'sat'}
        ``sgn(S)`` (Eq. 13) or ``sat(S / phi)``.
    phi : float
        Boundary-layer width for ``sat`` (> 0).
    activation_time : float
        ``t_a`` (s); PD on the reference before it.
    slave_accel : {'difference', 'model'}
        How the slave's acceleration is obtained.
    compensation : {'none', 'predictor'}
        Dead-time compensation.
    method : {'fast', 'direct'}
        Fractional-operator algorithm.
    assumed_dead_time : float or None
        Dead time (s) the predictor assumes; ``None`` = the slave's configured dead time. Set
        it to study a mismatch between the model's and the true delay.
    delay_min, delay_max : float or None
        Delay bounds (s) the controller is told (uncertain delay); ``None`` = unknown. With
        ``delay_min < delay_max`` the predictor works over the newest-arrival rule (module
        docstring) and ``assumed_dead_time`` is not used.
    integer : bool
        Integer-order DSMC: the fractional order goes to its integer limit, ``S = K_p e +
        K_d de + K_f dde`` and ``e3 = -(K_p/K_f) de - (K_d/K_f) dde - (K_s/K_f) sw(S)`` (in the
        paper's indexing of Eq. 9, ``D^lam de`` with ``lam = 1``). Position surface only.
    """

    surface: str = "position"
    K_s: float = 10.0
    K_p: float = 30.0
    K_d: float = 1.0
    K_f: float = 0.1
    lam: float = 0.1
    switch: str = "sat"
    phi: float = 0.1
    activation_time: float = 0.0
    slave_accel: str = "difference"
    compensation: str = "predictor"
    method: str = "fast"
    integer: bool = False
    assumed_dead_time: float | None = None
    delay_min: float | None = None
    delay_max: float | None = None

    def __post_init__(self) -> None:
        choice("surface", self.surface, SURFACES)
        choice("switch", self.switch, SWITCHES)
        choice("slave_accel", self.slave_accel, ACCEL_SOURCES)
        choice("compensation", self.compensation, COMPENSATIONS)
        choice("method", self.method, ("fast", "direct"))
        for name in ("K_s", "K_p", "K_d", "K_f", "phi"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, "lam", in_open_interval("lam", self.lam, 0.0, 1.0))
        object.__setattr__(self, "activation_time",
                           non_negative("activation_time", self.activation_time))
        for name in ("assumed_dead_time", "delay_min", "delay_max"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, non_negative(name, getattr(self, name)))
        if (self.delay_min is None) != (self.delay_max is None) or (
                self.delay_min is not None and self.delay_min > self.delay_max):
            raise ParameterError(f"`delay_min` = {self.delay_min!r}, `delay_max` = "
                                 f"{self.delay_max!r}: give both, delay_min <= delay_max")

    def as_dict(self) -> dict:
        """Plain dict of every field."""
        return asdict(self)


#: The literal reading of the paper (Eq. 24-25): its surface, gains, sgn, activation at 0.1 s.
PAPER = FDSMCConfig(surface="paper", K_s=1.0, K_p=2.0, K_d=10.0, K_f=0.1, lam=0.7,
                    switch="sgn", activation_time=0.1)
#: The project's FDSMC: position surface, sliding poles near -3.6 +- 14j, boundary layer,
#: active from t = 0 (see docs/controller.md for how each value was chosen).
PROJECT = FDSMCConfig()


class FDSMCController:
    """The FDSMC as a :class:`~ros_fdsmc.control.base.SlaveController`.

    Parameters
    ----------
    config : FDSMCConfig
        Gains and options.
    h : float
        Control period (s).
    reference : ReferenceTrajectory
        For the PD phase before activation.
    pd : PDGains
        Gains of that PD.
    model : RobotParams
        The controller's nominal model of the slave (hats) — the nominal robot, also when the
        real slave is the uncertain one.
    master_model : RobotParams
        The master's model (for its acceleration and jerk).
    delay_steps : int
        Dead time (periods) between this controller's output and the slave's joints (for the
        predictor).
    delay_bounds : (int, int), optional
        Delay bounds (periods) the controller is told; with ``d_min < d_max`` the predictor
        uses the newest-arrival rule over its commands in flight.
    keep_history : bool
        Keep the fractional operators' input history, so that :meth:`retune` can change
        ``lam`` exactly (:mod:`ros_fdsmc.fractional.variable_order`); the outputs are the same.
    """

    diagnostic_labels = ("surface1", "surface2", "dT1", "dT2")

    def __init__(self, config: FDSMCConfig, h: float, reference: ReferenceTrajectory,
                 pd: PDGains, model: RobotParams = NOMINAL, master_model: RobotParams = NOMINAL,
                 delay_steps: int = 0, delay_bounds: tuple[int, int] | None = None,
                 keep_history: bool = False) -> None:
        self.cfg = config
        self.keep_history = keep_history
        self.h = positive("control_period", h)
        self.ref, self.pd = reference, pd
        self.c_hat = model.coeffs
        self.c_m = master_model.coeffs
        # with bounds: the horizon is the applied command's mean age (predictor_plan)
        self.delay_steps, D, W = predictor_plan(delay_steps, delay_bounds, config.compensation)
        self._flight_depth = D
        self._weights = None
        if W is not None:
            # only the commands newer than the applied one (age c* .. 1) and the held torque
            self._weights = [W[c][:, max(D - c, 0):] for c in range(D + 2)]
        self.events = {"rejected_samples": 0}
        c = config
        if c.integer:
            if c.surface != "position":
                raise ParameterError("`integer` = True needs `surface` = 'position' (the "
                                     "paper surface's integer limit would need d^4 e/dt^4)")
            q_s, q_law_pos = 0.0, 0.0
        else:
            q_s, q_law_pos = c.lam, -c.lam
        # operators (on 4 channels: two joints x two signals)
        self._q_surface = q_s
        self._q_law = q_law_pos
        if c.surface == "paper":  # D^(1-lam) de for the K_p term
            self._q_pterm = 1.0 if c.integer else 1.0 - c.lam
        self._kp, self._kd, self._ks = c.K_p / c.K_f, c.K_d / c.K_f, c.K_s / c.K_f
        self._reset_state()

    def _operator(self, q: float, channels: int):
        cls = HistoryOperator if self.keep_history else StreamingDifferintegral
        return cls(q, dt=self.h, channels=channels, kind="gl", method=self.cfg.method)

    def _reset_state(self) -> None:
        c = self.cfg
        self._op_s = self._operator(self._q_surface, 4)  # [de, dde]
        self._op_law = self._operator(self._q_law, 4)  # [de|?, sw]
        self._op_p = self._operator(self._q_pterm, 2) if c.surface == "paper" else None
        self._active = False
        self._T = (0.0, 0.0)
        self._out = (0.0, 0.0)
        self._prev_acc_m: tuple[float, float] | None = None
        self._prev_dq_s: tuple[float, float] | None = None
        self._diag = (0.0, 0.0, 0.0, 0.0)
        self._flight = DelayLine(self._flight_depth)

    @property
    def diagnostics(self) -> tuple[float, ...]:
        """``(S1, S2, dT1, dT2)`` of the last step."""
        return self._diag

    def retune(self, config: FDSMCConfig) -> None:
        """Run with ``config`` from the next :meth:`step` on (a live gain change).

        The state (torque integral, operators' memory, predictor) is kept. A new ``lam``
        replaces each fractional operator by the one of the new order over the same input
        history since activation (:meth:`HistoryOperator.with_order`), which needs
        ``keep_history``. Only :data:`ros_fdsmc.control.tuning.TUNABLE` fields may differ.

        Raises
        ------
        ParameterError
            A ``lam`` change without ``keep_history`` or on the integer-order law.
        """
        c = config
        if c.lam != self.cfg.lam:
            if self.cfg.integer:
                raise ParameterError(f"`lam` = {c.lam!r}: the integer-order law (dsmc) has "
                                     "no fractional order to change")
            if not self.keep_history:
                raise ParameterError(f"`lam` = {c.lam!r}: this controller keeps no operator "
                                     "history, so a new order cannot be exact (keep_history)")
            self._q_surface, self._q_law = c.lam, -c.lam
            self._op_s = self._op_s.with_order(c.lam)
            self._op_law = self._op_law.with_order(-c.lam)
            if self._op_p is not None:
                self._q_pterm = 1.0 - c.lam
                self._op_p = self._op_p.with_order(1.0 - c.lam)
        self.cfg = c
        self._kp, self._kd, self._ks = c.K_p / c.K_f, c.K_d / c.K_f, c.K_s / c.K_f

    def step(self, k: int, t: float, master: JointSample, slave: JointSample
             ) -> tuple[float, float]:
        """Torque command (N*m) for sample ``k``; holds the last output on bad input."""
        if not math.isfinite(sum(master) + sum(slave)):  # any NaN or inf
            self.events["rejected_samples"] += 1
            return self._out
        try:
            out = self._step(k, t, master, slave)
        except DataError:
            self.events["rejected_samples"] += 1
            return self._out
        except (ValueError, OverflowError, ZeroDivisionError):  # overflow inside the law
            self.events["numerical_error"] = self.events.get("numerical_error", 0) + 1
            return self._out
        if not (math.isfinite(out[0]) and math.isfinite(out[1])):
            self.events["non_finite_output"] = self.events.get("non_finite_output", 0) + 1
            return self._out
        self._out = out
        self._flight.push(out)
        return out

    def _step(self, k: int, t: float, m: JointSample, s: JointSample) -> tuple[float, float]:
        h = self.h
        # Eq. 17, 19-22: master acceleration from its model and the torque its joints felt
        # (left limit at t); its jerk theta_m''' (Eq. 23) by a backward difference
        am = acceleration(m[1], m[2], m[3], m[4], m[5], self.c_m)
        jm = ((am[0] - self._prev_acc_m[0]) / h, (am[1] - self._prev_acc_m[1]) / h
              ) if self._prev_acc_m is not None else (0.0, 0.0)
        self._prev_acc_m = am
        # slave acceleration dd theta_s (Eq. 23's M^-1 (T - h)): measured or from the model
        if self.cfg.slave_accel == "difference":
            a_s = ((s[2] - self._prev_dq_s[0]) / h, (s[3] - self._prev_dq_s[1]) / h
                   ) if self._prev_dq_s is not None else (0.0, 0.0)
        else:
            a_s = acceleration(s[1], s[2], s[3], s[4], s[5], self.c_hat)
        self._prev_dq_s = (s[2], s[3])
        # before t_a: the robot's own PD (Fig. 1b); T starts from the torque commanded there
        if not self._active:
            if t + 1e-12 < self.cfg.activation_time:
                return pd_torque(t, s[:4], self.ref, self.pd)
            self._active = True
            self._T = self._out if k > 0 else (0.0, 0.0)
        xs = (s[0], s[1], s[2], s[3])
        xm = (m[0], m[1], m[2], m[3])
        # dead-time compensation (not in the paper: it assumes tau(t - L) designed at once)
        if self.cfg.compensation != "none" and self.delay_steps > 0:
            xs, a_s = self._predict_slave(xs, a_s, (s[4], s[5]))
            xm, am = taylor_ahead(xm, am, jm, self.delay_steps * h)
        # Eq. 8: tracking error e = y - x (slave minus master) and its derivatives
        e = (xs[0] - xm[0], xs[1] - xm[1])
        de = (xs[2] - xm[2], xs[3] - xm[3])
        dde = (a_s[0] - am[0], a_s[1] - am[1])
        c = self.cfg
        # Eq. 9 / Eq. 24 integrated: the fractional sliding surface S (paper or position form).
        # The operators' outputs become Python floats (.tolist(): the same doubles): numpy
        # scalars would carry into T, the flight and the predictor's model calls, where their
        # per-operation allocation cost more than the arithmetic (graph profile)
        fr = self._op_s.update(np.array([de[0], de[1], dde[0], dde[1]])).tolist()
        if c.surface == "position":
            S = (c.K_p * e[0] + c.K_d * fr[0] + c.K_f * fr[2],
                 c.K_p * e[1] + c.K_d * fr[1] + c.K_f * fr[3])
        else:
            S = (c.K_p * de[0] + c.K_d * fr[0] + c.K_f * fr[2],
                 c.K_p * de[1] + c.K_d * fr[1] + c.K_f * fr[3])
        # Eq. 12-13: the reaching law's switch, sgn(S) or its boundary-layer sat(S / phi)
        if c.switch == "sgn":
            sw = (_sgn(S[0]), _sgn(S[1]))
        else:
            sw = (_sat(S[0] / c.phi), _sat(S[1] / c.phi))
        # Eq. 10 + 12 via Table 1: the error jerk e3 (Eq. 14's bracket, divided by K_f)
        lw = self._op_law.update(np.array([de[0], de[1], sw[0], sw[1]])).tolist()
        if c.surface == "position":
            pterm = (lw[0], lw[1])  # D^-lam de
        else:
            pterm = tuple(self._op_p.update(np.array(de)).tolist())  # D^(1-lam) de
        e3 = (-self._kp * pterm[0] - self._kd * dde[0] - self._ks * lw[2],
              -self._kp * pterm[1] - self._kd * dde[1] - self._ks * lw[3])
        # Eq. 14 / 23: dT/dt = M^ (theta_m''' + e3) + dM^/dt dd theta_s + dh^/dt
        j1, j2 = jm[0] + e3[0], jm[1] + e3[1]
        M11, M12, M22 = mass_matrix(xs[1], self.c_hat)
        dM11, dM12, _ = mass_matrix_rate(xs[1], xs[3], self.c_hat)
        dh = bias_torque_rate(xs[1], xs[2], xs[3], a_s[0], a_s[1], self.c_hat)
        dT1 = M11 * j1 + M12 * j2 + dM11 * a_s[0] + dM12 * a_s[1] + dh[0]
        dT2 = M12 * j1 + M22 * j2 + dM12 * a_s[0] + dh[1]
        # 'control law is the integral of Eq. (14)': forward Euler from T(t_a)
        self._T = (self._T[0] + h * dT1, self._T[1] + h * dT2)
        self._diag = (S[0], S[1], dT1, dT2)
        return self._T

    def _predict_slave(self, xs, a_s, effort):
        """Integrate the nominal model over the commands in flight (``delay_steps`` periods).

        The model's error is estimated as the acceleration residual ``a_s - a^(x, effort)``
        now, turned into an equivalent torque offset ``M^ r`` and held over the horizon (a
        disturbance-observer correction of the Smith-type predictor).
        """
        x = xs
        a_hat = acceleration(xs[1], xs[2], xs[3], effort[0], effort[1], self.c_hat)
        r1, r2 = a_s[0] - a_hat[0], a_s[1] - a_hat[1]
        M11, M12, M22 = mass_matrix(xs[1], self.c_hat)
        o1, o2 = M11 * r1 + M12 * r2, M12 * r1 + M22 * r2
        if self.cfg.compensation == "predictor-open":
            o1 = o2 = 0.0
        h = self.h
        q1, q2, v1, v2 = x
        flight = self._flight.pending()
        if self._weights is not None:
            flight = self._expected_torques(flight, effort)
        for u in flight:  # semi-implicit Euler, one model call per period
            b1, b2 = acceleration(q2, v1, v2, u[0] + o1, u[1] + o2, self.c_hat)
            v1, v2 = v1 + h * b1, v2 + h * b2
            q1, q2 = q1 + h * v1, q2 + h * v2
        x = (q1, q2, v1, v2)
        last = flight[-1] if flight else self._out
        a = acceleration(x[1], x[2], x[3], last[0], last[1], self.c_hat)
        return x, a

    def _expected_torques(self, flight, effort):
        """Expected applied torque over the horizon (newest-arrival rule, known bounds)."""
        D = len(flight)
        cstar = D + 1  # age of the command applied at k - 1: found by its value
        for i in range(D - 1, -1, -1):
            if flight[i] == effort:
                cstar = D - i
                break
        tail = flight[max(D - cstar, 0):]
        tail.append(effort)
        return (self._weights[cstar] @ np.array(tail)).tolist()


def taylor_ahead(x, a, j, L):
    """Master state ``L`` (s; a float, or an array of horizons) ahead by a third-order Taylor
    expansion in its acceleration ``a`` and jerk ``j``: ``((q1, q2, v1, v2), (a1, a2))``."""
    q1 = x[0] + L * x[2] + 0.5 * L * L * a[0] + L**3 / 6.0 * j[0]
    q2 = x[1] + L * x[3] + 0.5 * L * L * a[1] + L**3 / 6.0 * j[1]
    v1 = x[2] + L * a[0] + 0.5 * L * L * j[0]
    v2 = x[3] + L * a[1] + 0.5 * L * L * j[1]
    return (q1, q2, v1, v2), (a[0] + L * j[0], a[1] + L * j[1])


def _sgn(v: float) -> float:
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


def _sat(v: float) -> float:
    return 1.0 if v > 1.0 else (-1.0 if v < -1.0 else v)


def config_from(base: FDSMCConfig, overrides: dict, what: str = "FDSMC") -> FDSMCConfig:
    """``base`` (an FDSMC-family config) with ``overrides``; unknown names raise
    ParameterError listing the known ones, ``what`` names the controller."""
    known = set(base.as_dict())
    unknown = set(overrides) - known
    if unknown:
        raise ParameterError(f"unknown {what} parameter(s) {sorted(unknown)}; known: "
                             f"{sorted(known)}")
    return type(base)(**{**base.as_dict(), **overrides})
