"""Compiled batch kernels of the adaptive FDSMC (numba): its estimator with the dead-time bank,
its predictor and its law with a model per member.

:class:`ros_fdsmc.control.batch.batched_afdsmc.BatchedAFDSMC` steps B adaptive FDSMCs at once. These
kernels are the loop controller's arithmetic (:class:`ros_fdsmc.control.afdsmc.AFDSMCController`,
:class:`ros_fdsmc.control.dead_time_id.DeadTimeIdentifier` with ``arrival='fixed'``,
:func:`ros_fdsmc.core.regressor.period_regressor`) member by member, in the same order of
operations, without fast-math or fused multiply-adds. The loop's small matrix products
(``F^T F``, ``F^T Y``, ``B^T P B``, ``P B w``) and its inverse run in BLAS/LAPACK, whose
kernels sum in their own order (and may fuse); here they are plain sums and a Gauss-Jordan
inverse with partial pivoting, so a member differs from the loop by rounding (~1e-16
relative per operation; tests/atlas/test_batch_afdsmc.py bounds what the closed loop makes
of it). Only the diagonal of the residual matrix ``Q = G - B^T P B`` is kept: the ``fixed``
arrival scores candidate ``d`` by ``Q_dd`` alone.
"""

from __future__ import annotations

import math

import numpy as np

from ros_fdsmc.core.kernels import _acc, _jit, torque_rate_member


@_jit
def regressor_filter(x0: np.ndarray, x1: np.ndarray, h: float, a: float, nom: np.ndarray,
                     phi: np.ndarray, ring: np.ndarray, slot: int, u: np.ndarray,
                     rows: np.ndarray, wslot: int, cmds: np.ndarray, cslot: int) -> None:
    """One sample of the estimator's filters for B members (``_identify_bank``'s first half).

    Parameters
    ----------
    x0, x1 : ndarray, shape (>= 4, B)
        Measured states at the period's ends (rad, rad/s).
    h : float
        Control period (s).
    a : float
        Filter pole ``exp(-h / T_f)``.
    nom : ndarray, shape (5,)
        Nominal base parameters (the normalisation).
    phi : ndarray, shape (10, B)
        Filtered regressor rows (normalised parameters); updated in place.
    ring : ndarray, shape (n, 2, B)
        Filtered command channel by sample modulo ``n``; row ``slot`` is written from row
        ``slot - 1``.
    slot : int
        ``k % n``.
    u : ndarray, shape (2, B)
        The command of sample ``k - 1`` (N*m).
    rows : ndarray, shape (E, B, 10)
        The classified fit's pushes since its last fit (``arrival='classify'``; ``E = 0``:
        not kept): slot ``wslot`` gets the period's rows times ``nom``
        (``AppliedCommandEM.push``).
    wslot : int
        Slot of this period in ``rows``.
    cmds : ndarray, shape (E, B, 2)
        Their commands: slot ``cslot`` gets ``u`` (unused when ``E = 0``).
    cslot : int
        Slot of this period in ``cmds``.
    """
    n, B = ring.shape[0], x0.shape[1]
    prev = slot - 1 if slot > 0 else n - 1
    hh = 0.5 * h
    for b in range(B):
        p1, p2, p3 = x0[1, b], x0[2, b], x0[3, b]
        q1, q2, q3 = x1[1, b], x1[2, b], x1[3, b]
        c0, c1 = math.cos(p1), math.cos(q1)
        z0, z1 = 0.0 * p2, 0.0 * q2
        # momentum_regressor(x0), (x1): rows (v1 + z, v12, c (2 v1 + v2), z, z), (z, v12, c v1,
        # z, z)
        v0, v1 = p2 + p3, q2 + q3
        r10 = (q2 + z1) - (p2 + z0)
        r11 = v1 - v0
        r12 = c1 * (2.0 * q2 + q3) - c0 * (2.0 * p2 + p3)
        r14 = z1 - z0
        r20 = z1 - z0
        r22 = c1 * q2 - c0 * p2
        s0 = math.sin(p1) * p2 * (p2 + p3)
        s1 = math.sin(q1) * q2 * (q2 + q3)
        z = r14
        row1 = (r10, r11, r12, x1[0, b] - x0[0, b] + z, z)
        row2 = (r20, r11, r22 + hh * (s0 + s1), z, q1 - p1 + z)
        for j in range(5):
            phi[j, b] = a * phi[j, b] + row1[j] * nom[j]
            phi[5 + j, b] = a * phi[5 + j, b] + row2[j] * nom[j]
        if rows.shape[0] > 0:
            for j in range(5):
                rows[wslot, b, j] = row1[j] * nom[j]
                rows[wslot, b, 5 + j] = row2[j] * nom[j]
            cmds[cslot, b, 0] = u[0, b]
            cmds[cslot, b, 1] = u[1, b]
        ring[slot, 0, b] = a * ring[prev, 0, b] + h * u[0, b]
        ring[slot, 1, b] = a * ring[prev, 1, b] + h * u[1, b]


@_jit
def _inverse(A: np.ndarray, out: np.ndarray, work: np.ndarray) -> None:
    """``out = A^-1`` (5 x 5) by Gauss-Jordan elimination with partial pivoting."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            work[i, j] = A[i, j]
            out[i, j] = 1.0 if i == j else 0.0
    for col in range(n):
        piv, big = col, abs(work[col, col])
        for r in range(col + 1, n):
            if abs(work[r, col]) > big:
                piv, big = r, abs(work[r, col])
        if piv != col:
            for j in range(n):
                work[col, j], work[piv, j] = work[piv, j], work[col, j]
                out[col, j], out[piv, j] = out[piv, j], out[col, j]
        d = work[col, col]
        for j in range(n):
            work[col, j] = work[col, j] / d
            out[col, j] = out[col, j] / d
        for r in range(n):
            if r != col:
                f = work[r, col]
                if f != 0.0:
                    for j in range(n):
                        work[r, j] = work[r, j] - f * work[col, j]
                        out[r, j] = out[r, j] - f * out[col, j]


@_jit
def _best_candidate(P: np.ndarray, Bs: np.ndarray, Gd: np.ndarray, D: int, q: np.ndarray,
                    PB: np.ndarray) -> int:
    """``argmin_d Q_dd`` over ``d < D``, ``Q = G - B^T P B`` (``np.argmin``: the first
    minimum, or the first NaN); ``q`` and ``PB`` (length >= D) are work arrays. Each sum runs
    in the order of the scalar one (``s = 0; s += ...`` over the index), the candidates side by
    side (independent sums, so the CPU overlaps them)."""
    for d in range(D):
        q[d] = 0.0
    for i in range(5):
        for d in range(D):
            PB[d] = 0.0
        for j in range(5):
            pij = P[i, j]
            for d in range(D):
                PB[d] = PB[d] + pij * Bs[j, d]
        for d in range(D):
            q[d] = q[d] + Bs[i, d] * PB[d]
    for d in range(D):
        q[d] = Gd[d] - q[d]
    best = 0
    for d in range(1, D):
        if q[best] != q[best]:
            break
        if q[d] < q[best] or q[d] != q[d]:
            best = d
    return best


@_jit
def _project(pn: np.ndarray, chat: np.ndarray, b: int, nom: np.ndarray, lo: float,
             hi: float) -> None:
    """Member ``b``'s model: ``pn[:, b]`` on the box ``[lo, hi]``, then ``beta^2 <= 3/4 J1
    J2`` (``afdsmc._project``), in physical units into ``chat[:, b]``."""
    u = np.empty(5)
    for i in range(5):
        v = pn[i, b]
        v = lo if v < lo else v
        u[i] = hi if v > hi else v
    bmax = math.sqrt(0.75 * u[0] * nom[0] * u[1] * nom[1]) / nom[2]
    if u[2] > bmax:
        u[2] = bmax
    for i in range(5):
        chat[i, b] = u[i] * nom[i]


@_jit
def estimator_update(phi: np.ndarray, ring: np.ndarray, slot: int, g: float, excitation: float,
                     forgetting: float, p_max: float, keep: float, R: np.ndarray,
                     Bs: np.ndarray, Gd: np.ndarray, P: np.ndarray, excited: np.ndarray,
                     dhat: np.ndarray, depth: np.ndarray, delay_every: int, warmup: int,
                     pn: np.ndarray, chat: np.ndarray, dist: np.ndarray, nom: np.ndarray,
                     lo: float, hi: float, adapt: bool, disturbance: bool, use: np.ndarray,
                     fitp: np.ndarray) -> None:
    """One estimator update of B members (``_identify_bank``'s second half, ``update``,
    ``rescore`` with ``arrival='fixed'``, ``parameters``, ``_project``; where ``use``, the
    accepted classified fit's parameters and no torque offset).

    Parameters
    ----------
    phi : ndarray, shape (10, B)
        Filtered regressor rows (normalised parameters).
    ring : ndarray, shape (n, 2, B)
        Filtered command channel; candidate ``d`` is row ``(slot - d) % n``.
    slot : int
        Row of the newest sample.
    g : float
        The filter's DC gain ``(1 - a) / h`` (to N*m).
    excitation, forgetting, p_max : float
        The estimator's freeze threshold (N*m), forgetting factor and covariance bound.
    keep : float
        ``1 - HYSTERESIS``: a new dead time needs a residual below ``keep`` times the current's.
    R : ndarray, shape (B, 5, 5)
        Information matrices; updated.
    Bs : ndarray, shape (B, 5, n)
        ``sum F^T Y``; updated.
    Gd : ndarray, shape (B, n)
        Diagonal of ``sum Y^T Y``; updated.
    P : ndarray, shape (B, 5, 5)
        ``R^-1``; updated.
    excited : ndarray of int64, shape (B,)
        Excited updates so far; updated.
    dhat : ndarray of int64, shape (B,)
        The dead time in use (periods); updated.
    depth : ndarray of int64, shape (B,)
        Largest candidate per member.
    delay_every, warmup : int
        Rescore every this many excited updates, from ``warmup`` on.
    pn : ndarray, shape (5, B)
        Unprojected normalised estimate; updated when excited.
    chat : ndarray, shape (5, B)
        The model the law uses (projected, physical units); updated when excited and ``adapt``.
    dist : ndarray, shape (2, B)
        Torque offset of the predictor (N*m); updated when ``disturbance``.
    nom : ndarray, shape (5,)
        Nominal base parameters.
    lo, hi : float
        Physical box (multiples of the nominal parameters).
    adapt, disturbance : bool
    use : ndarray of bool, shape (B,)
        Members whose classified fit is accepted (``arrival='classify'``).
    fitp : ndarray, shape (5, B)
        Their fits' normalised parameters (read where ``use``).
    """
    n, B = ring.shape[0], phi.shape[1]
    F = np.empty(10)
    Y = np.empty((2, n))
    q = np.empty(n)
    PB = np.empty(n)
    work = np.empty((5, 5))
    for b in range(B):
        for i in range(10):
            F[i] = phi[i, b] * g
        D = depth[b] + 1
        for d in range(D):
            r = slot - d
            if r < 0:
                r += n
            Y[0, d] = ring[r, 0, b] * g
            Y[1, d] = ring[r, 1, b] * g
        # numpy's pairwise sum of the 10 squares: 8 partial sums, then the tail
        ss = (((F[0] * F[0] + F[1] * F[1]) + (F[2] * F[2] + F[3] * F[3]))
              + ((F[4] * F[4] + F[5] * F[5]) + (F[6] * F[6] + F[7] * F[7])))
        ss = ss + F[8] * F[8]
        ss = ss + F[9] * F[9]
        if math.sqrt(ss) > excitation:
            Rb, Bb, Gb, Pb = R[b], Bs[b], Gd[b], P[b]
            for i in range(5):
                for j in range(5):
                    Rb[i, j] = Rb[i, j] + (F[i] * F[j] + F[5 + i] * F[5 + j])
                for d in range(D):
                    Bb[i, d] = Bb[i, d] + (F[i] * Y[0, d] + F[5 + i] * Y[1, d])
            for d in range(D):
                Gb[d] = Gb[d] + (Y[0, d] * Y[0, d] + Y[1, d] * Y[1, d])
            _inverse(Rb, Pb, work)
            tr = Pb[0, 0] + Pb[1, 1] + Pb[2, 2] + Pb[3, 3] + Pb[4, 4]
            if tr < p_max * forgetting:
                for i in range(5):
                    for j in range(5):
                        Rb[i, j] = Rb[i, j] * forgetting
                        Pb[i, j] = Pb[i, j] / forgetting
                    for d in range(D):
                        Bb[i, d] = Bb[i, d] * forgetting
                for d in range(D):
                    Gb[d] = Gb[d] * forgetting
            excited[b] += 1
            if excited[b] % delay_every == 0 and excited[b] >= warmup:
                best = _best_candidate(Pb, Bb, Gb, D, q, PB)
                now = dhat[b]
                if not q[best] >= keep * q[now]:
                    dhat[b] = best
            db = dhat[b]
            for i in range(5):
                s = 0.0
                for j in range(5):
                    s = s + Pb[i, j] * Bb[j, db]
                pn[i, b] = fitp[i, b] if use[b] else s
            if adapt:
                _project(pn, chat, b, nom, lo, hi)
        if disturbance and use[b]:  # the classified fit explains the window
            dist[0, b] = 0.0
            dist[1, b] = 0.0
        elif disturbance:
            db = dhat[b]
            for i in range(2):
                s = 0.0
                for j in range(5):
                    s = s + F[5 * i + j] * (pn[j, b] if adapt else 1.0)
                dist[i, b] = Y[i, db] - s


@_jit
def midpoint_step(x0: float, x1: float, ub: float, vb: float, t1: float, t2: float, JJ: float,
                  J2: float, beta: float, D1: float, D2: float, h: float,
                  h2: float) -> tuple[float, float, float, float]:
    """One explicit-midpoint period of the model (torques ``t1``, ``t2`` held, ``JJ = J1 +
    J2``, ``h2 = h / 2``): ``rk2_flight``'s step of :mod:`ros_fdsmc.control.flight`, in its
    order of operations. Returns the new ``(theta1, theta2, dtheta1, dtheta2)``."""
    c, sn = math.cos(x1), math.sin(x1)
    M11, M12 = JJ + 2.0 * beta * c, J2 + beta * c
    q1 = t1 + beta * (2.0 * ub * vb + vb * vb) * sn - D1 * ub
    q2 = t2 - beta * ub * ub * sn - D2 * vb
    det = M11 * J2 - M12 * M12
    bm = x1 + h2 * vb
    um = ub + h2 * (J2 * q1 - M12 * q2) / det
    vm = vb + h2 * (M11 * q2 - M12 * q1) / det
    c, sn = math.cos(bm), math.sin(bm)
    M11, M12 = JJ + 2.0 * beta * c, J2 + beta * c
    q1 = t1 + beta * (2.0 * um * vm + vm * vm) * sn - D1 * um
    q2 = t2 - beta * um * um * sn - D2 * vm
    det = M11 * J2 - M12 * M12
    return (x0 + h * um, x1 + h * vm, ub + h * (J2 * q1 - M12 * q2) / det,
            vb + h * (M11 * q2 - M12 * q1) / det)


@_jit
def flight_rk2(s: np.ndarray, a_s: np.ndarray, hist: np.ndarray, k: int, d: np.ndarray,
               h: float, coeffs: np.ndarray, dist: np.ndarray, out: np.ndarray) -> None:
    """The adaptive FDSMC's prediction (``_predict_slave`` with ``rk2_flight``) for B members.

    Member ``b`` integrates its model ``coeffs[:, b]`` by the explicit midpoint rule over the
    commands of samples ``k - d[b] .. k - 1`` (rows ``% R`` of ``hist``) plus the offset
    ``dist[:, b]``, then takes the acceleration under the last command plus the offset. A
    member with ``d[b] = 0`` keeps its measurement ``(s[:4], a_s)``.

    Parameters
    ----------
    s : ndarray, shape (>= 4, B)
        Measured states (rad, rad/s).
    a_s : ndarray, shape (2, B)
        Measured accelerations (rad/s^2).
    hist : ndarray, shape (R, 2, B)
        Commands by sample modulo R (N*m).
    k : int
        Sample index.
    d : ndarray of int64, shape (B,)
        Horizons (periods).
    h : float
        Control period (s).
    coeffs : ndarray, shape (5, B)
        Each member's model ``(J1, J2, beta, D1, D2)``.
    dist : ndarray, shape (2, B)
        Torque offsets (N*m).
    out : ndarray, shape (6, B)
        Filled with the predicted state and acceleration.
    """
    R, B = hist.shape[0], s.shape[1]
    h2 = 0.5 * h
    x0, x1, u, v = s[0].copy(), s[1].copy(), s[2].copy(), s[3].copy()
    row = np.empty(B, dtype=np.int64)
    dmax = 0
    for b in range(B):
        row[b] = (k - d[b]) % R
        dmax = max(dmax, d[b])
    # flight item i of every member in turn: the members' chains of periods overlap in the CPU
    for i in range(dmax):
        for b in range(B):
            if i >= d[b]:
                continue
            J1, J2, beta, D1, D2 = (coeffs[0, b], coeffs[1, b], coeffs[2, b], coeffs[3, b],
                                    coeffs[4, b])
            JJ = J1 + J2
            r = row[b] + i
            r = r - R if r >= R else r
            t1, t2 = hist[r, 0, b] + dist[0, b], hist[r, 1, b] + dist[1, b]
            x0[b], x1[b], u[b], v[b] = midpoint_step(x0[b], x1[b], u[b], v[b], t1, t2, JJ, J2,
                                                     beta, D1, D2, h, h2)
    last = (k - 1) % R
    for b in range(B):
        if d[b] <= 0:
            for i in range(4):
                out[i, b] = s[i, b]
            out[4, b], out[5, b] = a_s[0, b], a_s[1, b]
            continue
        a1, a2 = _acc(x1[b], u[b], v[b], hist[last, 0, b] + dist[0, b],
                      hist[last, 1, b] + dist[1, b], coeffs[0, b], coeffs[1, b], coeffs[2, b],
                      coeffs[3, b], coeffs[4, b])
        out[0, b], out[1, b], out[2, b], out[3, b] = x0[b], x1[b], u[b], v[b]
        out[4, b], out[5, b] = a1, a2


@_jit
def torque_rate_each(T: np.ndarray, x: np.ndarray, a: np.ndarray, P: np.ndarray,
                     dde: np.ndarray, W: np.ndarray, gains: np.ndarray, jm1: float, jm2: float,
                     h: float, coeffs: np.ndarray) -> np.ndarray:
    """:func:`ros_fdsmc.core.kernels.torque_rate_step` with a model per member
    (``coeffs`` shape (5, B)); the other arguments and the result are the same."""
    B = x.shape[1]
    out = np.empty((2, B))
    for b in range(B):
        torque_rate_member(T, x, a, P, dde, W, gains, jm1, jm2, h, coeffs[0, b], coeffs[1, b],
                           coeffs[2, b], coeffs[3, b], coeffs[4, b], b, out)
    return out
