"""Compiled one-period maps of the delayed PD robot, real or complex (numba).

The tangent Benettin estimate (:mod:`ros_fdsmc.analysis.tangent`) needs the Jacobian-vector
product of the loops' discrete maps along a long trajectory. It takes it by the *complex step*:
for a map F that is real-analytic in its state, ``F(x + i ε v) = F(x) + i ε J(x) v + O(ε²)``, so
with ε = 1e-30 the imaginary part over ε is ``J v`` exact to rounding (no subtraction, hence
no cancellation) and the real part is ``F(x)`` itself. The kernels below are written once and
compiled twice by numba: for float64 rows (the trajectory) and for complex128 rows (trajectory
and tangent together). The maps contain no branch, ``abs`` or comparison on the state, so they
are analytic and the complex step applies.

They are the arithmetic of the numpy maps, in the same order of operations:

* :func:`digital_advance` — :func:`ros_fdsmc.analysis.delay_lyapunov.delay_step`: PD of
  :func:`ros_fdsmc.core.trajectory.pd_torque` on the current state, the ring exchange of
  :func:`ros_fdsmc.core.delay.ring_exchange`, RK4 of
  :func:`ros_fdsmc.core.integrator.rk4_period` with the torque held;
* :func:`continuous_advance` — :func:`ros_fdsmc.sim.continuous.make_dde_step`: RK4 of the DDE
  with the delayed state at the stages from the stored history (cubic Hermite at midpoints).

On float rows they reproduce the numpy maps bit for bit (tests/analysis/test_tangent.py); the
real part of a complex run equals the float run whenever the state has no component below
~1e-40 (the ε² terms then round away). Compiled on first use and cached.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

from ros_fdsmc.core.kernels import _acc_cs
from ros_fdsmc.core.robot import NOMINAL, RobotParams
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory
from ros_fdsmc.core.validate import choice, positive, positive_int, whole_periods
from ros_fdsmc.errors import DataError
from ros_fdsmc.sim.continuous import WIDTH

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _acc(th2, dth1, dth2, tau1, tau2, J1, J2, beta, D1, D2):  # noqa: ANN001, ANN202
    """Joint accelerations (rad/s²), real or complex: ``acceleration`` of core.robot."""
    return _acc_cs(np.cos(th2), np.sin(th2), dth1, dth2, tau1, tau2, J1, J2, beta, D1, D2)


@_jit
def digital_advance(Z: np.ndarray, k0: int, n: int, d: int, h: float, substeps: int,
                    coeffs: np.ndarray, A: float, w: float, Kp: float, Kd: float) -> None:
    """Advance rows of the digital loop's state by ``n`` control periods, in place.

    Parameters
    ----------
    Z : ndarray, shape (m, 4 + 2 d), float64 or complex128
        ``θ1, θ2, θ̇1, θ̇2`` (rad, rad/s), then the ring of the d pending torque pairs (N·m),
        pair ``u[j]`` in slot ``j mod d`` (the layout of ``delay_step``).
    k0 : int
        Index of the first period (its start time is ``k0 h``).
    n : int
        Periods to advance.
    d : int
        Dead time in periods (``L / h``).
    h : float
        Control period (s).
    substeps : int
        RK4 steps per period.
    coeffs : ndarray, shape (5,)
        ``RobotParams.coeffs``.
    A, w : float
        Reference amplitude (rad) and angular frequency (rad/s).
    Kp, Kd : float
        PD gains.
    """
    J1, J2, beta, D1, D2 = coeffs[0], coeffs[1], coeffs[2], coeffs[3], coeffs[4]
    kk = h / substeps
    k2 = 0.5 * kk
    k6 = kk / 6.0
    for r in range(Z.shape[0]):
        a, b, u, v = Z[r, 0], Z[r, 1], Z[r, 2], Z[r, 3]
        for k in range(k0, k0 + n):
            t = k * h
            qd = A * math.sin(w * t)
            dqd = A * w * math.cos(w * t)
            c1 = Kp * (qd - a) + Kd * (dqd - u)
            c2 = Kp * (qd - b) + Kd * (dqd - v)
            if d == 0:
                t1, t2 = c1, c2
            else:
                j = 4 + 2 * (k % d)
                t1, t2 = Z[r, j], Z[r, j + 1]
                Z[r, j], Z[r, j + 1] = c1, c2
            for _ in range(substeps):
                p1, q1 = _acc(b, u, v, t1, t2, J1, J2, beta, D1, D2)
                u2, v2 = u + k2 * p1, v + k2 * q1
                p2, q2 = _acc(b + k2 * v, u2, v2, t1, t2, J1, J2, beta, D1, D2)
                u3, v3 = u + k2 * p2, v + k2 * q2
                p3, q3 = _acc(b + k2 * v2, u3, v3, t1, t2, J1, J2, beta, D1, D2)
                u4, v4 = u + kk * p3, v + kk * q3
                p4, q4 = _acc(b + kk * v3, u4, v4, t1, t2, J1, J2, beta, D1, D2)
                a = a + k6 * (u + 2.0 * u2 + 2.0 * u3 + u4)
                b = b + k6 * (v + 2.0 * v2 + 2.0 * v3 + v4)
                u = u + k6 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
                v = v + k6 * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
        Z[r, 0], Z[r, 1], Z[r, 2], Z[r, 3] = a, b, u, v


@_jit
def continuous_advance(Z: np.ndarray, n0: int, n: int, N: int, dt: float,
                       coeffs: np.ndarray, A: float, w: float, Kp: float, Kd: float) -> None:
    """Advance rows of the continuous loop's history by ``n`` RK4 steps, in place.

    Parameters
    ----------
    Z : ndarray, shape (m, depth, 8), float64 or complex128
        History ring of :mod:`ros_fdsmc.sim.continuous` (``depth = N + 1`` grid points, each
        ``θ1, θ2, θ̇1, θ̇2, a1+, a2+, a1−, a2−``).
    n0 : int
        Index of the first step (it starts at ``t = n0 dt``).
    n : int
        Steps to advance.
    N : int
        Dead time in steps (``L / dt >= 1``).
    dt : float
        RK4 step (s).
    coeffs, A, w, Kp, Kd
        As :func:`digital_advance`.
    """
    J1, J2, beta, D1, D2 = coeffs[0], coeffs[1], coeffs[2], coeffs[3], coeffs[4]
    depth = N + 1
    h2 = 0.5 * dt
    h6 = dt / 6.0
    e = 0.125 * dt
    for r in range(Z.shape[0]):
        for m in range(n0, n0 + n):
            j = m - N
            s0 = j % depth
            s1 = (j + 1) % depth
            P0 = Z[r, s0]
            P1 = Z[r, s1]
            qm1 = 0.5 * (P0[0] + P1[0]) + e * (P0[2] - P1[2])
            qm2 = 0.5 * (P0[1] + P1[1]) + e * (P0[3] - P1[3])
            vm1 = 0.5 * (P0[2] + P1[2]) + e * (P0[4] - P1[6])
            vm2 = 0.5 * (P0[3] + P1[3]) + e * (P0[5] - P1[7])
            t0 = j * dt
            qd0, dqd0 = A * math.sin(w * t0), A * w * math.cos(w * t0)
            tm = t0 + h2
            qdm, dqdm = A * math.sin(w * tm), A * w * math.cos(w * tm)
            t1 = t0 + dt
            qd1, dqd1 = A * math.sin(w * t1), A * w * math.cos(w * t1)
            u01 = Kp * (qd0 - P0[0]) + Kd * (dqd0 - P0[2])
            u02 = Kp * (qd0 - P0[1]) + Kd * (dqd0 - P0[3])
            um1 = Kp * (qdm - qm1) + Kd * (dqdm - vm1)
            um2 = Kp * (qdm - qm2) + Kd * (dqdm - vm2)
            u11 = Kp * (qd1 - P1[0]) + Kd * (dqd1 - P1[2])
            u12 = Kp * (qd1 - P1[1]) + Kd * (dqd1 - P1[3])
            if j < 0:  # zero past: no torque before t = L
                u01, u02, um1, um2, u11, u12 = (0.0 * u01, 0.0 * u02, 0.0 * um1, 0.0 * um2,
                                                0.0 * u11, 0.0 * u12)
            sn = m % depth
            x = Z[r, sn]
            q1, q2, v1, v2 = x[0], x[1], x[2], x[3]
            if j == 0 or m == 0:
                a11, a12 = _acc(q2, v1, v2, u01, u02, J1, J2, beta, D1, D2)
            else:
                a11, a12 = x[6], x[7]
            x[4], x[5] = a11, a12  # θ1 stages are not needed: θ1 does not enter M, H
            q22, v21, v22 = q2 + h2 * v2, v1 + h2 * a11, v2 + h2 * a12
            a21, a22 = _acc(q22, v21, v22, um1, um2, J1, J2, beta, D1, D2)
            q32, v31, v32 = q2 + h2 * v22, v1 + h2 * a21, v2 + h2 * a22
            a31, a32 = _acc(q32, v31, v32, um1, um2, J1, J2, beta, D1, D2)
            q42, v41, v42 = q2 + dt * v32, v1 + dt * a31, v2 + dt * a32
            a41, a42 = _acc(q42, v41, v42, u11, u12, J1, J2, beta, D1, D2)
            y = Z[r, (m + 1) % depth]
            y[0] = q1 + h6 * (v1 + 2.0 * (v21 + v31) + v41)
            y[1] = q2 + h6 * (v2 + 2.0 * (v22 + v32) + v42)
            y[2] = v1 + h6 * (a11 + 2.0 * (a21 + a31) + a41)
            y[3] = v2 + h6 * (a12 + 2.0 * (a22 + a32) + a42)
            y[6], y[7] = _acc(y[1], y[2], y[3], u11, u12, J1, J2, beta, D1, D2)


@_jit
def continuous_samples(Z: np.ndarray, N: int, n_steps: int, keep: np.ndarray, dt: float,
                       coeffs: np.ndarray, A: float, w: float, Kp: float, Kd: float,
                       out: np.ndarray) -> None:
    """Run one row of the continuous loop ``n_steps`` steps from step 0, recording states.

    Parameters
    ----------
    Z : ndarray, shape (1, N + 1, 8)
        The row's history ring (normally the zero history), advanced in place.
    N : int
        Dead time in steps.
    n_steps : int
        Steps to run.
    keep : ndarray of int, shape (p,)
        Increasing grid points 0 .. n_steps whose ``θ1, θ2, θ̇1, θ̇2`` are recorded.
    dt, coeffs, A, w, Kp, Kd
        As :func:`continuous_advance`.
    out : ndarray, shape (p, 4)
        Receives the recorded states.
    """
    depth = N + 1
    j = 0
    for m in range(n_steps + 1):
        if j < keep.size and keep[j] == m:
            for c in range(4):
                out[j, c] = Z[0, m % depth, c]
            j += 1
        if m == n_steps:
            break
        continuous_advance(Z, m, 1, N, dt, coeffs, A, w, Kp, Kd)


def simulate_continuous_compiled(L: object, duration: float, *, dt: float,
                                 params: RobotParams = NOMINAL, record_every: int = 1,
                                 record_from: float = 0.0,
                                 progress: Callable[[int, int], None] | None = None):
    """:func:`ros_fdsmc.sim.continuous.simulate_continuous_batch`, compiled, robot by robot.

    Same arguments (the paper's reference and gains) and the same
    :class:`~ros_fdsmc.sim.batch.BatchResult`, bit for bit (tests/analysis/test_tangent.py);
    one robot at a time, so the cost is per robot-step (≈ 0.5 µs) instead of numpy's
    per-batch-step overhead. ``progress(k, n)`` after each robot, in steps of ``n_steps``.
    """
    from ros_fdsmc.sim.batch import BatchResult
    from ros_fdsmc.sim.continuous import delay_counts

    dt = positive("dt", dt)
    Ns = delay_counts(L, dt)
    n = whole_periods("duration", positive("duration", duration), dt, minimum=1)
    every = positive_int("record_every", record_every)
    k0 = int(np.ceil(record_from / dt - 1e-9))
    keep = np.arange(k0, n + 1, every).astype(np.int64)
    ref, g = ReferenceTrajectory(), PDGains()
    coeffs = np.array(params.coeffs, dtype=float)
    out = np.empty((keep.size, Ns.size, 4))
    buf = np.empty((keep.size, 4))
    for b, N in enumerate(Ns):
        Z = np.zeros((1, int(N) + 1, WIDTH))
        continuous_samples(Z, int(N), n, keep, dt, coeffs, float(ref.amplitude),
                           float(ref.omega), float(g.K_p), float(g.K_d), buf)
        out[:, b] = buf
        if progress is not None:
            progress(int(n * (b + 1) / Ns.size), n)
    return BatchResult(t=keep * dt, L=Ns * dt, theta=out[:, :, 0:2], dtheta=out[:, :, 2:4])


@_jit
def digital_samples(Z: np.ndarray, d: int, n_steps: int, keep: np.ndarray, h: float,
                    substeps: int, coeffs: np.ndarray, A: float, w: float, Kp: float,
                    Kd: float, out: np.ndarray) -> None:
    """Run one row of the digital loop ``n_steps`` periods from step 0, recording states.

    ``Z`` (1, 4 + 2 d) is advanced in place; ``keep``, ``out`` as
    :func:`continuous_samples`; the other arguments as :func:`digital_advance`.
    """
    j = 0
    for m in range(n_steps + 1):
        if j < keep.size and keep[j] == m:
            for c in range(4):
                out[j, c] = Z[0, c]
            j += 1
        if m == n_steps:
            break
        digital_advance(Z, m, 1, d, h, substeps, coeffs, A, w, Kp, Kd)


def simulate_pd_compiled(L: object, duration: float, *, params: RobotParams = NOMINAL,
                         control_period: float = 1e-3, record_every: int = 1,
                         record_from: float = 0.0,
                         progress: Callable[[int, int], None] | None = None):
    """:func:`ros_fdsmc.sim.batch.simulate_pd_batch`, compiled, robot by robot.

    Same arguments (the paper's reference and gains, one RK4 step per period) and the same
    :class:`~ros_fdsmc.sim.batch.BatchResult`, bit for bit (tests/analysis/test_tangent.py).
    """
    from ros_fdsmc.sim.batch import BatchResult

    h = positive("control_period", control_period)
    Lv = np.atleast_1d(np.asarray(L, dtype=float))
    ds = np.array([whole_periods("L", v, h, minimum=0) for v in Lv], dtype=np.int64)
    n = whole_periods("duration", positive("duration", duration), h, minimum=1)
    every = positive_int("record_every", record_every)
    k0 = int(np.ceil(record_from / h - 1e-9))
    keep = np.arange(k0, n + 1, every).astype(np.int64)
    ref, g = ReferenceTrajectory(), PDGains()
    coeffs = np.array(params.coeffs, dtype=float)
    out = np.empty((keep.size, ds.size, 4))
    buf = np.empty((keep.size, 4))
    for b, d in enumerate(ds):
        Z = np.zeros((1, 4 + 2 * int(d)))
        digital_samples(Z, int(d), n, keep, h, 1, coeffs, float(ref.amplitude),
                        float(ref.omega), float(g.K_p), float(g.K_d), buf)
        out[:, b] = buf
        if progress is not None:
            progress(int(n * (b + 1) / ds.size), n)
    return BatchResult(t=keep * h, L=ds * h, theta=out[:, :, 0:2], dtheta=out[:, :, 2:4])


def tangent_advance(L: float, *, loop: str = "digital", dt: float = 1e-3,
                    params: RobotParams = NOMINAL, reference: ReferenceTrajectory | None = None,
                    gains: PDGains | None = None, substeps: int = 1
                    ) -> tuple[Callable[[np.ndarray, int, int], None], int]:
    """The compiled map of a loop as ``advance(Z, k0, n)`` for the tangent estimate.

    Parameters
    ----------
    L : float
        Dead time (s), whole steps of ``dt`` (at least one for the continuous loop).
    loop : {'digital', 'continuous'}
        Which map (the layouts of ``delay_step`` and ``continuous_step`` of
        :mod:`ros_fdsmc.analysis.delay_lyapunov`).
    dt : float
        Control period (digital) or RK4 step (continuous), s.
    params, reference, gains : optional
        Robot model, desired trajectory and PD gains (the paper's by default).
    substeps : int
        RK4 steps per control period (digital only).

    Returns
    -------
    advance : callable
        ``advance(Z, k0, n)``: rows Z of shape (m, dim), float64 or complex128, advanced in
        place by n steps from step k0 (:mod:`ros_fdsmc.analysis.tangent_kernels`).
    dim : int
        The row length.
    """
    loop = choice("loop", loop, ("digital", "continuous"))
    dt = positive("dt", dt)
    ref = reference or ReferenceTrajectory()
    g = gains or PDGains()
    coeffs = np.array(params.coeffs, dtype=float)
    A, w, Kp, Kd = float(ref.amplitude), float(ref.omega), float(g.K_p), float(g.K_d)
    if loop == "digital":
        d = whole_periods("L", L, dt, minimum=0)
        sub = positive_int("substeps", substeps)

        def advance(Z: np.ndarray, k0: int, n: int) -> None:
            digital_advance(Z, k0, n, d, dt, sub, coeffs, A, w, Kp, Kd)

        return advance, 4 + 2 * d
    N = whole_periods("L", L, dt, minimum=1)

    def advance_c(Z: np.ndarray, k0: int, n: int) -> None:
        if not Z.flags.c_contiguous:
            raise DataError("the continuous loop's rows must be C-contiguous (advanced in place)")
        continuous_advance(Z.reshape(Z.shape[0], N + 1, WIDTH), k0, n, N, dt, coeffs, A, w,
                           Kp, Kd)

    return advance_c, (N + 1) * WIDTH
