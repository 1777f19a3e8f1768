"""Compiled batch kernels of the robot model and the FDSMC (numba): the inner loops of the
batched closed loop.

The batched simulator (:mod:`ros_fdsmc.sim.batch_loop`) steps B members at once. In numpy each
period cost about 600 array operations (the plant's RK4, the FDSMC's dead-time predictor with
its 15 sequential model evaluations, the law): at B = 256 the per-call overhead, and at larger
B the memory traffic of the temporaries, held it at about 3-5e5 scenario-steps per second
whatever B (docs/atlas.md). These kernels run the same arithmetic member by member in compiled
loops; the fractional operators stay BLAS products (:mod:`ros_fdsmc.fractional.batch_streaming`).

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
    c = math.cos(th2)
    s = math.sin(th2)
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
def flight_ahead(meas: np.ndarray, closed: bool, torques: np.ndarray, start: np.ndarray,
                 d: np.ndarray, h: float, coeffs: np.ndarray) -> np.ndarray:
    """The FDSMC predictor's flight (``FDSMCController._predict_slave``) for B members.

    Member ``b`` first takes the acceleration residual ``a_s - a_hat`` (``a_hat``: the model's
    acceleration under ``effort``) as a torque offset ``o = M r`` (zero unless ``closed``),
    then runs ``d[b]`` semi-implicit Euler periods of the model under the torques of rows
    ``(start[b] + i) % R`` of ``torques`` plus ``o``, and takes the acceleration under row
    ``(start[b] + d[b] - 1) % R`` (the horizon's last torque, without the offset).

    Parameters
    ----------
    meas : ndarray, shape (8, B)
        Per member the measured state the flight starts from ``(theta1, theta2, dtheta1,
        dtheta2)`` (rad, rad/s), the measured acceleration ``a_s`` (rad/s^2, rows 4-5) and the
        torque applied at the measurement, ``effort`` (N*m, rows 6-7).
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
    R, B = torques.shape[0], meas.shape[1]
    J1, J2, beta, D1, D2 = coeffs[0], coeffs[1], coeffs[2], coeffs[3], coeffs[4]
    out = np.empty((6, B))
    q1, q2, v1, v2 = meas[0].copy(), meas[1].copy(), meas[2].copy(), meas[3].copy()
    o1, o2 = np.zeros(B), np.zeros(B)
    for b in range(B):
        if closed:
            h1, h2 = _acc(q2[b], v1[b], v2[b], meas[6, b], meas[7, b], J1, J2, beta, D1, D2)
            r1, r2 = meas[4, b] - h1, meas[5, b] - h2
            c = math.cos(q2[b])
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
                b1, b2 = _acc(q2[b], v1[b], v2[b], torques[r, 0, b] + o1[b],
                              torques[r, 1, b] + o2[b], J1, J2, beta, D1, D2)
                v1[b], v2[b] = v1[b] + h * b1, v2[b] + h * b2
                q1[b], q2[b] = q1[b] + h * v1[b], q2[b] + h * v2[b]
    for b in range(B):
        r = (start[b] + d[b] - 1) % R
        a1, a2 = _acc(q2[b], v1[b], v2[b], torques[r, 0, b], torques[r, 1, b], J1, J2, beta,
                      D1, D2)
        out[0, b], out[1, b], out[2, b], out[3, b] = q1[b], q2[b], v1[b], v2[b]
        out[4, b], out[5, b] = a1, a2
    return out


@_jit
def torque_rate_step(T: np.ndarray, x: np.ndarray, a: np.ndarray, terms: np.ndarray,
                     gains: np.ndarray, jm1: float, jm2: float, h: float, coeffs: np.ndarray
                     ) -> np.ndarray:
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
    terms : ndarray, shape (6, B)
        The law's terms per link: ``(P1, P2, dde1, dde2, W1, W2)`` with ``P`` the position
        term (``D^-lam de`` or ``D^(1-lam) de``), ``dde`` the acceleration error and ``W`` the
        fractional integral of the switching function.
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
        th2, dth1, dth2, dd1, dd2 = x[1, b], x[2, b], x[3, b], a[0, b], a[1, b]
        kp, kd, ks = gains[0, b], gains[1, b], gains[2, b]
        e31 = -kp * terms[0, b] - kd * terms[2, b] - ks * terms[4, b]
        e32 = -kp * terms[1, b] - kd * terms[3, b] - ks * terms[5, b]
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
    return out


@_jit
def switching(lead: np.ndarray, fr: np.ndarray, gains: np.ndarray, sgn: bool) -> np.ndarray:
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

    Returns
    -------
    ndarray, shape (2, B)
    """
    B = lead.shape[1]
    out = np.empty((2, B))
    for j in range(2):
        for b in range(B):
            S = gains[0, b] * lead[j, b] + gains[1, b] * fr[j, b] + gains[2, b] * fr[j + 2, b]
            if sgn:
                out[j, b] = 1.0 if S > 0.0 else (-1.0 if S < 0.0 else (S if S != S else 0.0))
            else:
                v = S / gains[3, b]
                out[j, b] = 1.0 if v > 1.0 else (-1.0 if v < -1.0 else v)
    return out
