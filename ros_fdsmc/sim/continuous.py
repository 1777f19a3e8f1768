"""The paper's continuous loop: the robot under a PD acting on the delayed state (a DDE).

The digital loop of :mod:`ros_fdsmc.sim.oracle` samples the PD every control period ``h``,
holds it and applies it ``L`` later. The paper's Eq. 17 is instead the delay-differential
equation

    M(θ) θ̈ + H(θ, θ̇) + D θ̇ = τ(t),   τ(t) = K_p (θ_d(t−L) − θ(t−L)) + K_d (θ̇_d(t−L) − θ̇(t−L))

for ``t >= L`` and ``τ = 0`` on ``[0, L)`` (zero past, docs/semantics.md). It is integrated
here by classical RK4 with a step ``dt = L / N`` (a divisor of ``L``), the PD evaluated on the
delayed state at *every* RK4 stage. The stages fall on ``t − L + {0, dt/2, dt}``: grid points
of the stored history and midpoints between them, where the delayed state is the cubic Hermite
interpolant of the stored θ, θ̇ and θ̈ (error O(dt⁴) in θ and θ̇, so the scheme stays fourth
order). The torque jumps at ``t = L`` (from 0 to the PD of the zero state); ``L`` is a grid
point and every grid point stores the acceleration from the right (``a+``, used for the interval
that starts there) and from the left (``a−``, for the one that ends there), so the jump and the
kinks it propagates to ``2L, 3L, ...`` all lie on interval ends and are integrated exactly.

State layout (one row per robot, shape (B, depth·8), ``depth = N + 1``): a ring buffer of the
``depth`` grid points ``t_{n−N} .. t_n``, grid point ``j`` in slot ``j mod depth`` as
``θ1, θ2, θ̇1, θ̇2, a1+, a2+, a1−, a2−`` (rad, rad/s, rad/s²). The whole history over
``[t − L, t]`` is in the row, which is what Benettin's method perturbs. Pure numpy; no rclpy.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ros_fdsmc.core.robot import NOMINAL, RobotParams, acceleration
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory
from ros_fdsmc.core.validate import positive, positive_int, whole_periods
from ros_fdsmc.errors import ParameterError

#: Default RK4 step of the continuous loop (s): 0.25 ms, a divisor of every whole-ms L.
DEFAULT_STEP = 0.25e-3
#: Values per stored grid point: θ1, θ2, θ̇1, θ̇2, a1+, a2+, a1−, a2−.
WIDTH = 8

Step = Callable[[np.ndarray], np.ndarray]


def delay_counts(L: object, dt: float) -> np.ndarray:
    """Dead times as whole RK4 steps ``N = L / dt >= 1``, shape (B,).

    Raises ParameterError naming ``L`` if a value is not a positive whole number of ``dt``.
    """
    L = np.atleast_1d(np.asarray(L, dtype=float))
    if L.ndim != 1 or L.size == 0:
        raise ParameterError("`L` must be a non-empty 1-D array of dead times (s)")
    return np.array([whole_periods("L", v, dt, minimum=1) for v in L], dtype=np.int64)


def _acc(q: np.ndarray, v: np.ndarray, tau: np.ndarray, coeffs: tuple) -> np.ndarray:
    """Joint accelerations (B, 2) (rad/s²) at angles q, rates v and torque tau, each (B, 2)."""
    out = np.empty_like(v)
    out[:, 0], out[:, 1] = acceleration(q[:, 1], v[:, 0], v[:, 1], tau[:, 0], tau[:, 1],
                                        coeffs, np)
    return out


def _pd(t: float, q: np.ndarray, v: np.ndarray, ref: ReferenceTrajectory,
        g: PDGains) -> np.ndarray:
    """PD torque (B, 2) at reference time ``t`` on angles q and rates v (B, 2)."""
    qd, dqd, _ = ref.at(t)
    return g.K_p * (qd - q) + g.K_d * (dqd - v)


def _hermite_mid(P0: np.ndarray, P1: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """θ, θ̇ (B, 2) at the midpoint of [t_j, t_j+1] from grid points P0, P1 (B, 8).

    Cubic Hermite at s = 1/2: ``(y0 + y1) / 2 + dt (y0' − y1') / 8``, with θ̇ as the slope of
    θ and the one-sided accelerations ``a+(t_j)``, ``a−(t_j+1)`` as the slope of θ̇.
    """
    q = 0.5 * (P0[:, 0:2] + P1[:, 0:2]) + (0.125 * dt) * (P0[:, 2:4] - P1[:, 2:4])
    v = 0.5 * (P0[:, 2:4] + P1[:, 2:4]) + (0.125 * dt) * (P0[:, 4:6] - P1[:, 6:8])
    return q, v


def make_dde_step(L: object, *, dt: float = DEFAULT_STEP, params: RobotParams = NOMINAL,
                  reference: ReferenceTrajectory | None = None, gains: PDGains | None = None
                  ) -> tuple[Callable[[np.ndarray, int], np.ndarray], int]:
    """One RK4 step of the continuous loop for a batch of robots.

    Parameters
    ----------
    L : float or array_like, shape (B,)
        Dead time (s) of every row (one value) or of each row, whole multiples of ``dt``.
    dt : float
        RK4 step (s).
    params, reference, gains : optional
        Robot model, desired trajectory and PD gains (the paper's by default).

    Returns
    -------
    step : callable
        ``step(Z, n) -> Z_next``: advances rows of shape (B, depth·8) (module layout) from
        ``t_n = n dt`` to ``t_{n+1}`` (on a copy of Z). With one dead time for all rows any
        number of rows is accepted; with one per row, B must match.
    depth : int
        ``max(N) + 1`` grid points per row.
    """
    dt = positive("dt", dt)
    N = delay_counts(L, dt)
    depth = int(N.max()) + 1
    ref = reference or ReferenceTrajectory()
    g = gains or PDGains()
    coeffs = params.coeffs
    h2, h6 = 0.5 * dt, dt / 6.0
    rows = np.arange(N.size)
    n_one = int(N[0]) if np.all(N == N[0]) else None

    def torques(R: np.ndarray, n: int):
        """Delayed PD at the stage times, and the slots of the delayed interval's ends."""
        if n_one is not None:
            j = n - n_one
            P0, P1 = R[:, j % depth], R[:, (j + 1) % depth]
            qm, vm = _hermite_mid(P0, P1, dt)
            t0 = j * dt
            u = (_pd(t0, P0[:, 0:2], P0[:, 2:4], ref, g), _pd(t0 + h2, qm, vm, ref, g),
                 _pd(t0 + dt, P1[:, 0:2], P1[:, 2:4], ref, g))
            if j < 0:  # zero past: no torque before t = L (the step ending at L included)
                u = tuple(0.0 * x for x in u)
            return u, j == 0
        if R.shape[0] != N.size:
            raise ParameterError(f"a batch of {R.shape[0]} rows for {N.size} dead times")
        j = n - N
        P0, P1 = R[rows, j % depth], R[rows, (j + 1) % depth]
        qm, vm = _hermite_mid(P0, P1, dt)
        u = tuple(_pd_rows(j * dt + c, q, v, ref, g, j >= 0) for c, q, v in (
            (0.0, P0[:, 0:2], P0[:, 2:4]), (h2, qm, vm), (dt, P1[:, 0:2], P1[:, 2:4])))
        return u, bool(np.any(j == 0))

    def step(Z: np.ndarray, n: int) -> np.ndarray:
        R = np.array(Z, dtype=float).reshape(Z.shape[0], depth, WIDTH)
        (u0, um, u1), jump = torques(R, n)
        sn = n % depth
        q, v = R[:, sn, 0:2], R[:, sn, 2:4]
        # k1 is a+(t_n); it equals the stored a−(t_n) except where the torque jumps (t = L)
        a1 = _acc(q, v, u0, coeffs) if jump or n == 0 else R[:, sn, 6:8]
        R[:, sn, 4:6] = a1
        q2, v2 = q + h2 * v, v + h2 * a1
        a2 = _acc(q2, v2, um, coeffs)
        q3, v3 = q + h2 * v2, v + h2 * a2
        a3 = _acc(q3, v3, um, coeffs)
        q4, v4 = q + dt * v3, v + dt * a3
        a4 = _acc(q4, v4, u1, coeffs)
        s1 = (n + 1) % depth  # the slot of grid point n − N, no longer needed
        qn = q + h6 * (v + 2.0 * (v2 + v3) + v4)
        vn = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
        R[:, s1, 0:2], R[:, s1, 2:4] = qn, vn
        R[:, s1, 6:8] = _acc(qn, vn, u1, coeffs)
        return R.reshape(Z.shape)

    return step, depth


def _pd_rows(t: np.ndarray, q: np.ndarray, v: np.ndarray, ref: ReferenceTrajectory,
             g: PDGains, active: np.ndarray) -> np.ndarray:
    """PD (B, 2) at per-row reference times t (B,), zero where not ``active`` (zero past)."""
    A, w = ref.amplitude, ref.omega
    qd, dqd = A * np.sin(w * t), A * w * np.cos(w * t)
    u = g.K_p * (qd[:, None] - q) + g.K_d * (dqd[:, None] - v)
    return np.where(active[:, None], u, 0.0)


def zero_history(rows: int, depth: int) -> np.ndarray:
    """The paper's zero initial history, shape (rows, depth·8)."""
    return np.zeros((rows, depth * WIDTH))


def current_state(Z: np.ndarray, n: int, depth: int) -> np.ndarray:
    """``θ1, θ2, θ̇1, θ̇2`` (B, 4) at grid point ``n`` of rows Z (B, depth·8)."""
    return Z.reshape(Z.shape[0], depth, WIDTH)[:, n % depth, 0:4]


def simulate_continuous_batch(L: object, duration: float, *, dt: float = DEFAULT_STEP,
                              params: RobotParams = NOMINAL,
                              reference: ReferenceTrajectory | None = None,
                              gains: PDGains | None = None, record_every: int = 1,
                              record_from: float = 0.0,
                              progress: Callable[[int, int], None] | None = None):
    """Simulate ``len(L)`` robots of the continuous loop from the zero history.

    Parameters
    ----------
    L : array_like, shape (B,)
        Dead times (s), each a positive whole number of ``dt``.
    duration : float
        Simulated time (s), a whole number of ``dt``.
    dt : float
        RK4 step (s).
    params, reference, gains : optional
        As :func:`make_dde_step`.
    record_every : int
        Keep every ``record_every``-th grid point (sample spacing ``record_every · dt``).
    record_from : float
        Keep samples from this time on (s).
    progress : callable, optional
        ``progress(k, n)`` every 1000 steps.

    Returns
    -------
    ros_fdsmc.sim.batch.BatchResult
        ``theta``, ``dtheta`` of shape (m, B, 2) at the kept grid points.
    """
    from ros_fdsmc.sim.batch import BatchResult

    dt = positive("dt", dt)
    N = delay_counts(L, dt)
    n = whole_periods("duration", positive("duration", duration), dt, minimum=1)
    every = positive_int("record_every", record_every)
    k0 = int(np.ceil(record_from / dt - 1e-9))
    keep = np.arange(k0, n + 1, every)
    step, depth = make_dde_step(N * dt, dt=dt, params=params, reference=reference, gains=gains)
    Z = zero_history(N.size, depth)
    out = np.empty((keep.size, N.size, 4))
    j = 0
    for k in range(n + 1):
        if j < keep.size and keep[j] == k:
            out[j] = current_state(Z, k, depth)
            j += 1
        if k == n:
            break
        Z = step(Z, k)
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    return BatchResult(t=keep * dt, L=N * dt, theta=out[:, :, 0:2], dtheta=out[:, :, 2:4])


def simulate_continuous(scenario, *, dt: float | None = None,
                        progress: Callable[[int, int], None] | None = None):
    """The ``chaos`` scenario (one robot under PD, no slave) in the continuous loop.

    Parameters
    ----------
    scenario : ros_fdsmc.sim.scenario.Scenario
        A scenario without a slave (the slave's controllers are digital by design).
    dt : float, optional
        RK4 step (s), a divisor of the control period; default a quarter of it.
    progress : callable, optional
        ``progress(k, n)`` in RK4 steps.

    Returns
    -------
    ros_fdsmc.sim.result.SimResult
        Sampled at the control period: ``tau_cmd`` is the PD at ``t_k`` on the current state,
        ``tau_app`` the torque at the joints at ``t_k`` (from the right; zero for ``t_k < L``).
    """
    from ros_fdsmc.sim.result import RobotTrace, SimResult

    if scenario.slave is not None:
        raise ParameterError(
            f"`loop` = 'continuous' needs a scenario without a slave (chaos); "
            f"{scenario.name!r} has one"
        )
    h = scenario.control_period
    dt = h / 4.0 if dt is None else positive("dt", dt)
    per = whole_periods("control_period", h, dt, minimum=1)
    m = scenario.master
    L = m.delay_steps * h
    if m.delay_steps == 0:
        raise ParameterError("`L` = 0 s: the continuous loop needs a dead time >= one step")
    r = simulate_continuous_batch([L], scenario.duration, dt=dt, params=m.params,
                                  reference=scenario.reference, gains=scenario.master_pd,
                                  record_every=per, progress=progress)
    q, dq = r.theta[:, 0], r.dtheta[:, 0]
    g, ref = scenario.master_pd, scenario.reference
    tau_cmd = _pd_rows(r.t, q, dq, ref, g, np.ones(r.t.size, bool))
    tau_app = np.zeros_like(tau_cmd)
    tau_app[m.delay_steps:] = tau_cmd[:tau_cmd.shape[0] - m.delay_steps]
    n = r.t.size
    return SimResult(t=r.t, master=RobotTrace(theta=q, dtheta=dq, tau_cmd=tau_cmd,
                                              tau_app=tau_app),
                     slave=None, diagnostics=np.zeros((n, 0)),
                     scenario={**scenario.to_dict(), "loop": "continuous", "dde_step": dt})
