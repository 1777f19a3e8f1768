"""Batched FDSMC (and its integer-order limit, the DSMC) for B slaves at once.

Line for line :class:`ros_fdsmc.control.fdsmc.FDSMCController`: the same surface, switching
function, dynamic law, forward-Euler torque and dead-time predictor, with the gains ``K_s, K_p,
K_d, K_f, lam, phi`` and the predictor's horizon ``delay_steps`` per member (arrays of shape
(B,)). The fractional operators are
:class:`~ros_fdsmc.fractional.batch_streaming.BatchedStreamingGL`
over ``4 B`` channels (layout ``[de1, de2, dde1|sw1, dde2|sw2]`` by rows of B). The options that
change the code path (``surface``, ``switch``, ``slave_accel``, ``compensation``, ``integer``,
``activation_time``) are shared by the batch; ``method`` must be ``'fast'``. A member told delay
bounds ``d_min < d_max`` predicts over the expected torques of the newest-arrival rule, as the
loop controller does (:mod:`ros_fdsmc.control.batch.batched_arrival`). The model acceleration, the
predictor's flight, the tracking errors, the switching function and the torque rate run member
by member in compiled kernels (:mod:`ros_fdsmc.core.kernels`, bit for bit the scalar formulas)
on (rows, B) work arrays kept from step to step; the fractional operators and the master's
Taylor prediction stay numpy.

The loop controller's guards for non-finite input (hold the last output) are not reproduced: the
batched simulator freezes a member as soon as its error is non-finite or above the divergence
threshold, so a live member never sees such input.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ros_fdsmc.control.arrival import predictor_plan
from ros_fdsmc.control.batch.batched_arrival import BatchedArrivalTorques
from ros_fdsmc.control.fdsmc import FDSMCConfig, taylor_ahead
from ros_fdsmc.core.kernels import (
    flight_ahead,
    model_acceleration,
    switching,
    torque_rate_step,
    tracking_errors,
)
from ros_fdsmc.core.robot import (
    NOMINAL,
    RobotParams,
    acceleration,
)
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory, pd_torque
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.fractional.batch_streaming import BatchedStreamingGL

#: Options a batch must share (they select code paths, not numbers).
SHARED = ("surface", "switch", "slave_accel", "compensation", "integer", "activation_time",
          "method")
GAINS = ("K_s", "K_p", "K_d", "K_f", "lam", "phi")


class BatchedFDSMC:
    """FDSMC for B slaves.

    Parameters
    ----------
    configs : sequence of FDSMCConfig, length B
        One configuration per member (gains may differ; :data:`SHARED` options may not).
    h : float
        Control period (s).
    reference : ReferenceTrajectory
        For the PD phase before activation.
    pd : PDGains
        Gains of that PD.
    model, master_model : RobotParams
        The controller's nominal model of the slave (hats) and the master's model.
    delay_steps : array_like of int, shape (B,)
        Predictor delay of each member (control periods): its horizon unless told bounds.
    delay_bounds : sequence of (int, int) or None, length B, optional
        Delay bounds (periods) each member is told; with ``d_min < d_max`` its predictor
        works over the newest-arrival rule, with the horizon and weights of
        :func:`~ros_fdsmc.control.arrival.predictor_plan` (:mod:`.arrival`).
    """

    def __init__(self, configs: Sequence[FDSMCConfig], h: float, reference: ReferenceTrajectory,
                 pd: PDGains, model: RobotParams = NOMINAL,
                 master_model: RobotParams = NOMINAL, delay_steps=0,
                 delay_bounds: Sequence[tuple[int, int] | None] | None = None) -> None:
        first = configs[0]
        for name in SHARED:
            vals = {getattr(c, name) for c in configs}
            if len(vals) != 1:
                raise ParameterError(f"a batch shares one `{name}`; got {sorted(map(str, vals))}")
        if first.method != "fast":
            raise ParameterError("the batched FDSMC needs `method` = 'fast'")
        self.cfg, self.h, self.ref, self.pd = first, h, reference, pd
        self.B = B = len(configs)
        g = {n: np.array([getattr(c, n) for c in configs], dtype=float) for n in GAINS}
        # the kernels' gain tables: (K_p, K_d, K_s) / K_f for the law, (K_p, K_d, K_f, phi)
        # for the switching function
        self._law_gains = np.array([g["K_p"], g["K_d"], g["K_s"]]) / g["K_f"]
        self._sw_gains = np.array([g["K_p"], g["K_d"], g["K_f"], g["phi"]])
        self.c_hat, self.c_m = model.coeffs, master_model.coeffs
        self._c_hat = np.array(self.c_hat)
        steps = np.broadcast_to(np.asarray(delay_steps, dtype=np.int64), (B,))
        bounds = list(delay_bounds) if delay_bounds is not None else [None] * B
        cache: dict = {}  # one plan (and weight table) per distinct delay and bounds
        plans = [cache.setdefault((int(d), bd), predictor_plan(int(d), bd, first.compensation))
                 for d, bd in zip(steps, bounds, strict=True)]
        self.d = np.array([p[0] for p in plans], dtype=np.int64)  # horizons
        self._arrival = (BatchedArrivalTorques(plans) if any(p[2] is not None for p in plans)
                         else None)
        self._depth = max(int(self.d.max()), max(p[1] for p in plans)) + 1
        self._L = float(self.d[0] * h) if (self.d == self.d[0]).all() else None
        self._hist = np.zeros((self._depth, 2, B))  # the commands in flight, by k % depth
        lam = g["lam"]
        if first.integer:
            if first.surface != "position":
                raise ParameterError("`integer` = True needs `surface` = 'position'")
            q_s = q_law = np.zeros(B)
            q_p = np.ones(B)
        else:
            q_s, q_law, q_p = lam, -lam, 1.0 - lam
        self._op_s = BatchedStreamingGL(np.tile(q_s, 4), h)
        self._op_law = BatchedStreamingGL(np.tile(q_law, 4), h)
        self._op_p = (BatchedStreamingGL(np.tile(q_p, 2), h) if first.surface == "paper"
                      else None)
        self._active = False
        self._T = np.zeros((2, B))
        self._out = np.zeros((2, B))
        self._prev_acc_m: tuple[float, float] | None = None
        self._prev_dq_s = None
        # work arrays of the law (see _law)
        self._x = np.empty((6, B))
        self._err, self._lead, self._law_in = np.empty((4, B)), np.empty((2, B)), np.empty((4, B))
        self._zeros = np.zeros(B, dtype=np.int64)

    def step(self, k: int, t: float, m: tuple, s: np.ndarray) -> np.ndarray:
        """Torque commands (N*m) for sample ``k``, shape (2, B).

        ``m`` is the master's sample (six floats), ``s`` the slaves' (shape (6, B): state and
        effort; only read during the call).
        """
        out = self._step(k, t, m, s)
        self._out = out
        self._hist[k % self._depth] = out
        return out

    def _rates(self, m: tuple, s: np.ndarray, difference: bool) -> tuple:
        """The master's acceleration ``am`` and jerk ``jm`` (its model, a backward difference
        of ``am``) and the slave's acceleration (backward difference of the rates, or the
        model); updates the previous values."""
        h = self.h
        am = acceleration(m[1], m[2], m[3], m[4], m[5], self.c_m)
        jm = ((am[0] - self._prev_acc_m[0]) / h, (am[1] - self._prev_acc_m[1]) / h
              ) if self._prev_acc_m is not None else (0.0, 0.0)
        self._prev_acc_m = am
        if difference:
            a_s = ((s[2:4] - self._prev_dq_s) / h if self._prev_dq_s is not None
                   else np.zeros((2, self.B)))
        else:
            a_s = model_acceleration(s, self._c_hat)
        self._prev_dq_s = s[2:4].copy()
        return am, jm, a_s

    def _before_activation(self, k: int, t: float, s: np.ndarray) -> np.ndarray | None:
        """The PD torque before the activation time (``None`` once active; the switch-over
        seeds the law's hold ``_T``)."""
        if not self._active:
            if t + 1e-12 < self.cfg.activation_time:
                return np.array(pd_torque(t, s[:4], self.ref, self.pd))
            self._active = True
            self._T = self._out if k > 0 else np.zeros((2, self.B))
        return None

    def _step(self, k: int, t: float, m: tuple, s: np.ndarray) -> np.ndarray:
        c = self.cfg
        am, jm, a_s = self._rates(m, s, c.slave_accel == "difference")
        if (pd := self._before_activation(k, t, s)) is not None:
            return pd
        x = self._x
        if c.compensation != "none" and self.d.max() > 0:
            x, mp = self._predicted(k, s, a_s, m[:4], am, jm)
        else:
            x[:4], x[4:] = s[:4], a_s
            mp = np.array([*m[:4], *am])[:, None]
        return self._law(x, mp, jm)

    def _law(self, x: np.ndarray, mp: np.ndarray, jm: tuple) -> np.ndarray:
        """The law on the (predicted) slave ``x`` (6, B) and master ``mp`` ((6, B), or (6, 1)
        when shared): state and acceleration."""
        c, B = self.cfg, self.B
        err, lead, law_in = self._err, self._lead, self._law_in
        tracking_errors(x, mp, c.surface == "position", err, lead)  # err: de, dde
        fr = self._op_s.update(err.reshape(-1)).reshape(4, B)
        law_in[:2] = err[:2]
        switching(lead, fr, self._sw_gains, c.switch == "sgn", law_in[2:])
        lw = self._op_law.update(law_in.reshape(-1)).reshape(4, B)
        if c.surface == "position":
            pterm = lw[:2]  # D^-lam de
        else:
            pterm = self._op_p.update(err[:2].reshape(-1)).reshape(2, B)
        self._T = self._torque_step(x, pterm, err[2:], lw[2:], jm)
        return self._T

    def _torque_step(self, x, pterm, dde, lw, jm) -> np.ndarray:
        """``T + h dT/dt`` of the dynamic law (the model: the nominal one, shared)."""
        return torque_rate_step(self._T, x[:4], x[4:], pterm, dde, lw, self._law_gains,
                                float(jm[0]), float(jm[1]), self.h, self._c_hat)

    def _predicted(self, k, s, a_s, xm, am, jm):
        """Predicted slave (6, B) and master ((6, B), or (6, 1) for one horizon): state and
        acceleration; a member with horizon 0 keeps its measurement and the master's."""
        closed = self.cfg.compensation != "predictor-open"
        if self._arrival is not None:  # the expected torques of each horizon, from row 0
            E = self._arrival.torques(self._hist, k, (s[4], s[5]))
            x = flight_ahead(s, a_s, s[4:], closed, E, self._zeros, self.d, self.h,
                             self._c_hat)
        else:  # flight item i: the command of sample k - d + i (the last: the previous output)
            x = flight_ahead(s, a_s, s[4:], closed, self._hist, k - self.d, self.d, self.h,
                             self._c_hat)
        # one horizon for the whole batch (the common case): the master's prediction on floats
        L = self.d * self.h if self._L is None else self._L
        xm_p, am_p = taylor_ahead(xm, am, jm, L)
        if self._L is not None:
            return x, np.array([*xm_p, *am_p])[:, None]
        mp = np.array(np.broadcast_arrays(*xm_p, *am_p))
        on = self.d > 0
        if not on.all():
            now = np.array([*xm, *am])[:, None]
            mp = np.where(on, mp, now)
        return x, mp
