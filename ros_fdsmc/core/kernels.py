"""Compiled batch kernels of the robot model and the FDSMC (numba): the inner loops of the
batched closed loop.

The batched simulator (:mod:`ros_fdsmc.sim.batch_loop`) steps B members at once. In numpy each
period cost about 600 array operations (the plant's RK4, the FDSMC's dead-time predictor with
its 15 sequential model evaluations, the law): at B = 256 the per-call overhead, and at larger
B the memory traffic of the temporaries, held it at about 3-5e5 scenario-steps per second
whatever B (docs/atlas.md). These kernels run the same arithmetic member by member in compiled
loops — the plant, the FDSMC's law and predictor, and the loop's per-sample bookkeeping (divergence,
squared errors, delay lines) — on (rows, B) arrays; the fractional operators stay BLAS products
(:mod:`ros_fdsmc.fractional.batch_streaming`).

They are the scalar formulas of :mod:`ros_fdsmc.core.robot`, :mod:`ros_fdsmc.core.integrator`
and :class:`ros_fdsmc.control.fdsmc.FDSMCController` in the same order of operations, without
fast-math or fused multiply-adds, and numba's ``math.cos``/``math.sin`` are the libm functions
Python's ``math`` calls: a member's result equals the scalar path on floats bit for bit
(tests/core/test_kernels.py). Compiled on first use and cached (``__pycache__``, or numba's
user cache directory when the package is read-only): about 2 s once per machine, then ~0.3 s
per process.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: IEEE division (x / 0 -> inf or NaN, as numpy), not Python's ZeroDivisionError.
_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _acc(th2: float, dth1: float, dth2: float, tau1: float, tau2: float, J1: float, J2: float,
         beta: float, D1: float, D2: float) -> tuple[float, float]:
    """:func:`ros_fdsmc.core.robot.acceleration` for floats (same order of operations)."""
    return _acc_cs(math.cos(th2), math.sin(th2), dth1, dth2, tau1, tau2, J1, J2, beta, D1, D2)


@_jit
def _acc_cs(c: float, s: float, dth1: float, dth2: float, tau1: float, tau2: float, J1: float,
            J2: float, beta: float, D1: float, D2: float) -> tuple[float, float]:
    """:func:`_acc` given ``c = cos(theta2)``, ``s = sin(theta2)``."""
    M11 = J1 + J2 + 2.0 * beta * c
    M12 = J2 + beta * c
    r1 = tau1 + beta * (2.0 * dth1 * dth2 + dth2 * dth2) * s - D1 * dth1
    r2 = tau2 - beta * dth1 * dth1 * s - D2 * dth2
    det = M11 * J2 - M12 * M12
    return (J2 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det


@_jit
def rk4_batch(x: np.ndarray, tau1: np.ndarray, tau2: np.ndarray, coeffs: np.ndarray, h: float,
              substeps: int) -> np.ndarray:
    """:func:`ros_fdsmc.core.integrator.rk4_period` of B robots with their own coefficients.

    Parameters
    ----------
    x : ndarray, shape (4, B)
        ``(theta1, theta2, dtheta1, dtheta2)`` per member (rad, rad/s).
    tau1, tau2 : ndarray, shape (B,)
        Torques held over the period (N*m).
    coeffs : ndarray, shape (5, B)
        ``(J1, J2, beta, D1, D2)`` per member.
    h : float
        Control period (s).
    substeps : int
        RK4 steps per period.

    Returns
    -------
    ndarray, shape (4, B)
        The states at the end of the period (a blown-up member gives NaN or inf, no error).
    """
    B = x.shape[1]
    out = np.empty((4, B))
    k = h / substeps
    k2 = 0.5 * k
    k6 = k / 6.0
    for b in range(B):
        J1, J2, beta, D1, D2 = coeffs[0, b], coeffs[1, b], coeffs[2, b], coeffs[3, b], coeffs[4, b]
        a, bb, u, v = x[0, b], x[1, b], x[2, b], x[3, b]
        t1, t2 = tau1[b], tau2[b]
        for _ in range(substeps):
            p1, q1 = _acc(bb, u, v, t1, t2, J1, J2, beta, D1, D2)
            u2, v2 = u + k2 * p1, v + k2 * q1
            p2, q2 = _acc(bb + k2 * v, u2, v2, t1, t2, J1, J2, beta, D1, D2)
            u3, v3 = u + k2 * p2, v + k2 * q2
            p3, q3 = _acc(bb + k2 * v2, u3, v3, t1, t2, J1, J2, beta, D1, D2)
            u4, v4 = u + k * p3, v + k * q3
            p4, q4 = _acc(bb + k * v3, u4, v4, t1, t2, J1, J2, beta, D1, D2)
            a = a + k6 * (u + 2.0 * u2 + 2.0 * u3 + u4)
            bb = bb + k6 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            u = u + k6 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
            v = v + k6 * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
        out[0, b], out[1, b], out[2, b], out[3, b] = a, bb, u, v
    return out


@_jit
def model_acceleration(s: np.ndarray, coeffs: np.ndarray) -> np.ndarray:
    """The model's joint accelerations at B samples (``acceleration`` of
    :mod:`ros_fdsmc.core.robot` member by member).

    Parameters
    ----------
    s : ndarray, shape (6, B)
        ``(theta1, theta2, dtheta1, dtheta2, tau1, tau2)`` per member (rad, rad/s, N*m).
    coeffs : ndarray, shape (5,)
        ``(J1, J2, beta, D1, D2)``.

    Returns
    -------
    ndarray, shape (2, B)
        rad/s^2.
    """
    B = s.shape[1]
    J1, J2, beta, D1, D2 = coeffs[0], coeffs[1], coeffs[2], coeffs[3], coeffs[4]
    out = np.empty((2, B))
    for b in range(B):
        out[0, b], out[1, b] = _acc(s[1, b], s[2, b], s[3, b], s[4, b], s[5, b], J1, J2, beta,
                                    D1, D2)
    return out


@_jit
def flight_ahead(x: np.ndarray, a: np.ndarray, u: np.ndarray, closed: bool,
                 torques: np.ndarray, start: np.ndarray, d: np.ndarray, h: float,
                 coeffs: np.ndarray) -> np.ndarray:
    """The FDSMC predictor's flight (``FDSMCController._predict_slave``) for B members.

    Member ``b`` first takes the acceleration residual ``a - a_hat`` (``a_hat``: the model's
    acceleration under ``u``) as a torque offset ``o = M r`` (zero unless ``closed``),
    then runs ``d[b]`` semi-implicit Euler periods of the model under the torques of rows
    ``(start[b] + i) % R`` of ``torques`` plus ``o``, and takes the acceleration under row
    ``(start[b] + d[b] - 1) % R`` (the horizon's last torque, without the offset). A member
    with ``d[b] = 0`` keeps its measurement ``(x, a)``.

    Parameters
    ----------
    x : ndarray, shape (>= 4, B)
        Rows 0-3: the measured state the flight starts from ``(theta1, theta2, dtheta1,
        dtheta2)`` (rad, rad/s).
    a : ndarray, shape (2, B)
        The measured acceleration (rad/s^2).
    u : ndarray, shape (2, B)
        The torque applied at the measurement, ``effort`` (N*m).
    closed : bool
        Use the offset (``compensation`` 'predictor'; False: 'predictor-open').
    torques : ndarray, shape (R, 2, B)
        The commands in flight (a ring of R rows, or R given rows with ``start`` 0).
    start : ndarray of int64, shape (B,)
        Row of each member's first flight item (any integer; taken modulo R).
    d : ndarray of int64, shape (B,)
        Horizon of each member (periods).
    h : float
        Control period (s).
    coeffs : ndarray, shape (5,)
        ``(J1, J2, beta, D1, D2)`` of the model.

    Returns
    -------
    ndarray, shape (6, B)
        The predicted ``(theta1, theta2, dtheta1, dtheta2, ddtheta1, ddtheta2)``.
    """
    R, B = torques.shape[0], x.shape[1]
    J1, J2, beta, D1, D2 = coeffs[0], coeffs[1], coeffs[2], coeffs[3], coeffs[4]
    out = np.empty((6, B))
    q1, q2, v1, v2 = x[0].copy(), x[1].copy(), x[2].copy(), x[3].copy()
    o1, o2 = np.zeros(B), np.zeros(B)
    c0, s0 = np.empty(B), np.empty(B)  # cos, sin of the measured theta2 (used 3 times)
    for b in range(B):
        c0[b], s0[b] = math.cos(q2[b]), math.sin(q2[b])
        if closed and d[b] > 0:
            c = c0[b]
            h1, h2 = _acc_cs(c, s0[b], v1[b], v2[b], u[0, b], u[1, b], J1, J2, beta, D1, D2)
            r1, r2 = a[0, b] - h1, a[1, b] - h2
            M11, M12 = J1 + J2 + 2.0 * beta * c, J2 + beta * c
            o1[b], o2[b] = M11 * r1 + M12 * r2, M12 * r1 + J2 * r2
    # flight item i of every member in turn (members are independent: their model
    # evaluations overlap in the CPU, where one member's chain of periods would wait on each)
    row = start % R  # one integer division per member, not per period
    for i in range(d.max() if B else 0):
        for b in range(B):
            if i < d[b]:
                r = row[b] + i
                r = r - R if r >= R else r
                if i == 0:
                    cs, sn = c0[b], s0[b]
                else:
                    cs, sn = math.cos(q2[b]), math.sin(q2[b])
                b1, b2 = _acc_cs(cs, sn, v1[b], v2[b], torques[r, 0, b] + o1[b],
                                 torques[r, 1, b] + o2[b], J1, J2, beta, D1, D2)
                v1[b], v2[b] = v1[b] + h * b1, v2[b] + h * b2
                q1[b], q2[b] = q1[b] + h * v1[b], q2[b] + h * v2[b]
    for b in range(B):
        if d[b] > 0:
            r = (start[b] + d[b] - 1) % R
            a1, a2 = _acc(q2[b], v1[b], v2[b], torques[r, 0, b], torques[r, 1, b], J1, J2,
                          beta, D1, D2)
        else:
            a1, a2 = a[0, b], a[1, b]
        out[0, b], out[1, b], out[2, b], out[3, b] = q1[b], q2[b], v1[b], v2[b]
        out[4, b], out[5, b] = a1, a2
    return out


@_jit
def tracking_errors(x: np.ndarray, m: np.ndarray, position: bool, errors: np.ndarray,
                    lead: np.ndarray) -> None:
    """The FDSMC's errors of B members against the master (``FDSMCController._law``).

    Parameters
    ----------
    x : ndarray, shape (6, B)
        Slave ``(theta1, theta2, dtheta1, dtheta2, ddtheta1, ddtheta2)``.
    m : ndarray, shape (6, B) or (6, 1)
        The master's, per member or shared by the batch.
    position : bool
        The surface leads with the position error ``e`` (True) or with ``de`` (False).
    errors : ndarray, shape (4, B)
        Filled with ``(de1, de2, dde1, dde2)``: the input of the surface's operator.
    lead : ndarray, shape (2, B)
        Filled with the surface's leading term ``e`` or ``de``.
    """
    B, shared = x.shape[1], m.shape[1] == 1
    for b in range(B):
        c = 0 if shared else b
        for j in range(2):
            de = x[2 + j, b] - m[2 + j, c]
            errors[j, b] = de
            errors[2 + j, b] = x[4 + j, b] - m[4 + j, c]
            lead[j, b] = x[j, b] - m[j, c] if position else de


@_jit
def torque_rate_step(T: np.ndarray, x: np.ndarray, a: np.ndarray, P: np.ndarray,
                     dde: np.ndarray, W: np.ndarray, gains: np.ndarray, jm1: float, jm2: float,
                     h: float, coeffs: np.ndarray) -> np.ndarray:
    """The FDSMC's dynamic law after its fractional terms: ``T + h dT/dt`` with
    ``dT/dt = M (jm + e3) + dM/dt a + dh/dt`` (``FDSMCController._law``, same order).

    Parameters
    ----------
    T : ndarray, shape (2, B)
        The torques of the previous period (N*m).
    x : ndarray, shape (4, B)
        The (predicted) slave states (rad, rad/s).
    a : ndarray, shape (2, B)
        Their accelerations (rad/s^2).
    P, dde, W : ndarray, shape (2, B)
        The law's terms per link: the position term ``P`` (``D^-lam de`` or ``D^(1-lam) de``),
        the acceleration error ``dde`` and the fractional integral ``W`` of the switching
        function (any strides).
    gains : ndarray, shape (3, B)
        ``(K_p, K_d, K_s) / K_f`` per member; the jerk correction is
        ``e3 = -kp P - kd dde - ks W`` (rad/s^3).
    jm1, jm2 : float
        The master's jerk (rad/s^3), shared by the batch.
    h : float
        Control period (s).
    coeffs : ndarray, shape (5,)
        ``(J1, J2, beta, D1, D2)`` of the model.

    Returns
    -------
    ndarray, shape (2, B)
    """
    B = x.shape[1]
    J1, J2, beta, D1, D2 = coeffs[0], coeffs[1], coeffs[2], coeffs[3], coeffs[4]
    out = np.empty((2, B))
    for b in range(B):
        torque_rate_member(T, x, a, P, dde, W, gains, jm1, jm2, h, J1, J2, beta, D1, D2, b, out)
    return out


@_jit
def torque_rate_member(T, x, a, P, dde, W, gains, jm1, jm2, h, J1, J2, beta, D1, D2, b, out):
    """Member ``b`` of :func:`torque_rate_step` (model ``J1 .. D2``) into ``out[:, b]``."""
    th2, dth1, dth2, dd1, dd2 = x[1, b], x[2, b], x[3, b], a[0, b], a[1, b]
    kp, kd, ks = gains[0, b], gains[1, b], gains[2, b]
    e31 = -kp * P[0, b] - kd * dde[0, b] - ks * W[0, b]
    e32 = -kp * P[1, b] - kd * dde[1, b] - ks * W[1, b]
    j1, j2 = jm1 + e31, jm2 + e32
    c = math.cos(th2)
    s = math.sin(th2)
    M11, M12 = J1 + J2 + 2.0 * beta * c, J2 + beta * c
    dM = -beta * s * dth2
    q = 2.0 * dth1 * dth2 + dth2 * dth2
    dq = 2.0 * (dd1 * dth2 + dth1 * dd2 + dth2 * dd2)
    dh1 = -beta * (dq * s + q * c * dth2) + D1 * dd1
    dh2 = beta * (2.0 * dth1 * dd1 * s + dth1 * dth1 * c * dth2) + D2 * dd2
    dT1 = M11 * j1 + M12 * j2 + 2.0 * dM * dd1 + dM * dd2 + dh1
    dT2 = M12 * j1 + J2 * j2 + dM * dd1 + dh2
    out[0, b] = T[0, b] + h * dT1
    out[1, b] = T[1, b] + h * dT2


@_jit
def switching(lead: np.ndarray, fr: np.ndarray, gains: np.ndarray, sgn: bool,
              out: np.ndarray) -> None:
    """The FDSMC's switching function of its surface ``S = K_p lead + K_d fr_v + K_f fr_a``
    (``FDSMCController._law``): ``sign(S)`` or ``sat(S / phi)``.

    Parameters
    ----------
    lead : ndarray, shape (2, B)
        The surface's leading term per link (``e`` or ``de``).
    fr : ndarray, shape (4, B)
        ``(D^lam de1, D^lam de2, D^lam dde1, D^lam dde2)``.
    gains : ndarray, shape (4, B)
        ``(K_p, K_d, K_f, phi)`` per member.
    sgn : bool
        ``sign`` (True) or the saturation of boundary layer ``phi`` (False).
    out : ndarray, shape (2, B)
        Filled with the switching function (any strides).
    """
    B = lead.shape[1]
    for j in range(2):
        for b in range(B):
            S = gains[0, b] * lead[j, b] + gains[1, b] * fr[j, b] + gains[2, b] * fr[j + 2, b]
            if sgn:
                out[j, b] = 1.0 if S > 0.0 else (-1.0 if S < 0.0 else (S if S != S else 0.0))
            else:
                v = S / gains[3, b]
                out[j, b] = 1.0 if v > 1.0 else (-1.0 if v < -1.0 else v)


@_jit
def freeze_and_score(x: np.ndarray, effort: np.ndarray, xm1: float, xm2: float,
                     alive: np.ndarray, diverged_at: np.ndarray, t: float, limit: float,
                     sq: np.ndarray, windows: np.ndarray) -> None:
    """The batched loop's bookkeeping at a sample (:mod:`ros_fdsmc.sim.batch_loop`): divergence,
    freezing, squared tracking errors.

    A live member whose tracking error is non-finite or above ``limit`` on either link
    diverges at ``t``. Every diverged member is frozen: its state and effort are set to zero
    (and its error to zero). The squared errors of every member are added to the windows
    that contain the sample.

    Parameters
    ----------
    x : ndarray, shape (4, B)
        The slaves' states (rad, rad/s); modified in place.
    effort : ndarray, shape (2, B)
        The torques applied over the last period (N*m); modified in place.
    xm1, xm2 : float
        The master's joint angles (rad).
    alive : ndarray of bool, shape (B,)
        Modified in place.
    diverged_at : ndarray, shape (B,)
        Time of divergence (s), set here.
    t : float
        Time of the sample (s).
    limit : float
        Divergence threshold (rad).
    sq : ndarray, shape (W, 2, B)
        Sums of squared errors per window and link (rad^2); added to.
    windows : ndarray of bool, shape (W,)
        Whether the sample is in each window.
    """
    B = x.shape[1]
    for b in range(B):
        e1, e2 = x[0, b] - xm1, x[1, b] - xm2
        if alive[b] and not (abs(e1) <= limit and abs(e2) <= limit):
            diverged_at[b] = t
            alive[b] = False
        if not alive[b]:
            x[0, b] = x[1, b] = x[2, b] = x[3, b] = 0.0
            effort[0, b] = effort[1, b] = 0.0
            e1 = e2 = 0.0
        for w in range(windows.size):
            if windows[w]:
                sq[w, 0, b] += e1 * e1
                sq[w, 1, b] += e2 * e2


@_jit
def delay_apply(k: int, u: np.ndarray, alive: np.ndarray, ring: np.ndarray, d: np.ndarray,
                ucol: np.ndarray, table_row: np.ndarray, applied: np.ndarray, tv: np.ndarray,
                accumulate: bool) -> None:
    """The slaves' delay lines at sample ``k``
    (:class:`ros_fdsmc.sim.batch_delay.BatchedSlaveLine`): store the commands, take the
    applied torques, add their total variation.

    Parameters
    ----------
    k : int
        Sample index.
    u : ndarray, shape (2, B)
        The commands of sample ``k`` (N*m); a diverged member's are stored as zero.
    alive : ndarray of bool, shape (B,)
    ring : ndarray, shape (R, 2, B)
        The commands, slot ``j % R`` = command of sample ``j``; modified in place.
    d : ndarray of int64, shape (B,)
        Fixed dead time per member (periods).
    ucol : ndarray of int64, shape (B,)
        Column of ``table_row`` for a member with an uncertain delay, -1 for a fixed one.
    table_row : ndarray of int32, shape (U,)
        The index of the command applied at ``k`` of each uncertain member (< 0: none yet).
    applied : ndarray, shape (2, B)
        In: the torques applied at ``k - 1``; out: those applied at ``k`` (zero before the
        first arrival).
    tv : ndarray, shape (B,)
        Total variation of the applied torques (N*m), added to when ``accumulate``.
    accumulate : bool
    """
    R, B = ring.shape[0], u.shape[1]
    slot = k % R
    for b in range(B):
        live = alive[b]
        ring[slot, 0, b] = u[0, b] if live else 0.0
        ring[slot, 1, b] = u[1, b] if live else 0.0
        j = k - d[b] if ucol[b] < 0 else np.int64(table_row[ucol[b]])
        a1 = a2 = 0.0
        if j >= 0:
            r = j % R
            a1, a2 = ring[r, 0, b], ring[r, 1, b]
        if accumulate:
            tv[b] += abs(a1 - applied[0, b]) + abs(a2 - applied[1, b])
        applied[0, b], applied[1, b] = a1, a2
