"""Compiled batch kernels of the adaptive FDSMC's predictor over an age histogram (numba).

With ``arrival='classify'`` an accepted fit gives each member a histogram of the applied
command's age; the loop controller's predictor then runs over the expected torques
(:meth:`AFDSMCController._set_weights <ros_fdsmc.control.afdsmc.AFDSMCController>` with
:func:`~ros_fdsmc.control.dead_time_id.torque_weights`, ``_predict_slave`` with
``_rk2_flight`` and ``self._tw @ np.array(sent)``). These kernels are that arithmetic for B
members (:class:`ros_fdsmc.control.batch.batched_afdsmc.BatchedAFDSMC`), without fast-math or
fused multiply-adds; the loop's ``W @ sent`` runs in BLAS, here each expected torque is a
plain sum in ascending age, so a member differs from the loop by rounding. A member without
an accepted fit gets the weights of its single dead time: its torques are then the commands
in flight exactly.
"""

from __future__ import annotations

import math

import numpy as np

from ros_fdsmc.core.afdsmc_kernels import midpoint_step
from ros_fdsmc.core.kernels import _acc, _jit


@_jit
def age_weights(use: np.ndarray, ages: np.ndarray, fixed: np.ndarray, horizon: np.ndarray,
                w0: np.ndarray, aw: np.ndarray, top: np.ndarray, todo: np.ndarray) -> None:
    """``_set_weights`` of the members ``todo``: the horizon ``floor(mean age + 1e-9)`` and
    the weights of :func:`~ros_fdsmc.control.dead_time_id.torque_weights`, of the fit's
    ``ages`` (B, D + 1) where ``use``, else of the single dead time ``fixed``.

    ``w0[s, b]`` (H, B) weighs the newest command ``u[k - 1]`` at prediction step ``s``: the
    ages ``<= s + 1``, summed in ascending order; ``aw[d, b]`` (D + 1, B) is the weight of age
    ``d``, which weighs ``u[k + s - d]`` at the steps ``s < d - 1`` (torque_weights' column
    ``d - s - 1``, one age each); ``top[b]`` the largest age of weight > 0.
    """
    H, B = w0.shape
    for b in range(B):
        if not todo[b]:
            continue
        for d in range(aw.shape[0]):
            aw[d, b] = 0.0
        if use[b]:
            mean = 0.0
            for d in range(ages.shape[1]):
                aw[d, b] = ages[b, d]
                mean = mean + d * ages[b, d]
            hb = int(math.floor(mean + 1e-9))
        else:
            aw[fixed[b], b] = 1.0
            hb = fixed[b]
        tb = 0
        for d in range(aw.shape[0]):
            if aw[d, b] != 0.0:
                tb = d
        top[b] = tb
        horizon[b] = hb
        for st in range(min(hb, H)):
            acc = 0.0
            for d in range(min(st + 2, aw.shape[0])):
                if aw[d, b] != 0.0:
                    acc = acc + aw[d, b]
            w0[st, b] = acc


@_jit
def flight_rk2_weighted(s: np.ndarray, a_s: np.ndarray, hist: np.ndarray, k: int,
                        horizon: np.ndarray, w0: np.ndarray, aw: np.ndarray, top: np.ndarray,
                        h: float, coeffs: np.ndarray, dist: np.ndarray,
                        out: np.ndarray) -> None:
    """:func:`ros_fdsmc.core.afdsmc_kernels.flight_rk2` over the expected torques of each
    member's weights (:func:`age_weights`; the loop's ``self._tw @ np.array(sent)``), the
    acceleration at the end under the last of them; a member with horizon 0 keeps its
    measurement. Arguments as there, the horizons ``horizon`` (B,) and the weights."""
    R, B = hist.shape[0], s.shape[1]
    h2 = 0.5 * h
    x0, x1, u, v = s[0].copy(), s[1].copy(), s[2].copy(), s[3].copy()
    dmax = 0
    for b in range(B):
        dmax = max(dmax, horizon[b])
    # the expected torques first, member next to member (a loop the compiler vectorises):
    # each step's sum is the newest command's weight, then the older ages in ascending
    # order (an age of weight 0 adds an exact 0), then the periods as in flight_rk2
    T = np.empty((max(dmax, 1), 2, B))
    dtop = 0
    for b in range(B):
        dtop = max(dtop, top[b])
    r1 = (k - 1) % R
    for i in range(dmax):
        for b in range(B):
            T[i, 0, b] = w0[i, b] * hist[r1, 0, b]
            T[i, 1, b] = w0[i, b] * hist[r1, 1, b]
        for d in range(i + 2, dtop + 1):
            r = (k + i - d) % R
            for b in range(B):
                T[i, 0, b] = T[i, 0, b] + aw[d, b] * hist[r, 0, b]
                T[i, 1, b] = T[i, 1, b] + aw[d, b] * hist[r, 1, b]
    for i in range(dmax):
        for b in range(B):
            if i >= horizon[b]:
                continue
            e1, e2 = T[i, 0, b], T[i, 1, b]
            J1, J2, beta, D1, D2 = (coeffs[0, b], coeffs[1, b], coeffs[2, b], coeffs[3, b],
                                    coeffs[4, b])
            JJ = J1 + J2
            t1, t2 = e1 + dist[0, b], e2 + dist[1, b]
            x0[b], x1[b], u[b], v[b] = midpoint_step(x0[b], x1[b], u[b], v[b], t1, t2, JJ, J2,
                                                     beta, D1, D2, h, h2)
    for b in range(B):
        if horizon[b] <= 0:
            for i in range(4):
                out[i, b] = s[i, b]
            out[4, b], out[5, b] = a_s[0, b], a_s[1, b]
            continue
        last = horizon[b] - 1
        a1, a2 = _acc(x1[b], u[b], v[b], T[last, 0, b] + dist[0, b],
                      T[last, 1, b] + dist[1, b],
                      coeffs[0, b], coeffs[1, b], coeffs[2, b], coeffs[3, b], coeffs[4, b])
        out[0, b], out[1, b], out[2, b], out[3, b] = x0[b], x1[b], u[b], v[b]
        out[4, b], out[5, b] = a1, a2
