"""The paper's continuous loop: the robot under a PD acting on the delayed state (a DDE).

The digital loop of :mod:`ros_fdsmc.sim.reference` samples the PD every control period ``h``,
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

from ros_fdsmc.core.reference import PDGains, ReferenceTrajectory
from ros_fdsmc.core.robot import NOMINAL, RobotParams, acceleration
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


def _rhs(y: np.ndarray, tau: np.ndarray, coeffs: tuple) -> np.ndarray:
    """``dy/dt`` of the robot, y shape (B, 4), tau shape (B, 2) -> (B, 4)."""
    a1, a2 = acceleration(y[:, 1], y[:, 2], y[:, 3], tau[:, 0], tau[:, 1], coeffs, np)
    return np.column_stack((y[:, 2], y[:, 3], a1, a2))


def _pd(t: float, q: np.ndarray, ref: ReferenceTrajectory, g: PDGains) -> np.ndarray:
    """PD torque (B, 2) at reference time ``t`` on the state q (B, 4)."""
    qd, dqd, _ = ref.at(t)
    return g.K_p * (qd - q[:, 0:2]) + g.K_d * (dqd - q[:, 2:4])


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
        ``t_n = n dt`` to ``t_{n+1}``, in place on a copy.
    depth : int
        ``max(N) + 1`` grid points per row.
    """
    dt = positive("dt", dt)
    N = delay_counts(L, dt)
    depth = int(N.max()) + 1
    scalar = bool(np.all(N == N[0]))
    ref = reference or ReferenceTrajectory()
    g = gains or PDGains()
    coeffs = params.coeffs
    h2, h6 = 0.5 * dt, dt / 6.0
    rows = np.arange(N.size)

    def step(Z: np.ndarray, n: int) -> np.ndarray:
        R = np.array(Z, dtype=float).reshape(Z.shape[0], depth, WIDTH)
        if R.shape[0] != N.size and not scalar:
            raise ParameterError(f"a batch of {R.shape[0]} rows for {N.size} dead times")
        j = n - N  # the delayed interval [t_j, t_j+1]
        sn = n % depth
        if scalar:
            P0, P1 = R[:, j[0] % depth], R[:, (j[0] + 1) % depth]
        else:
            P0, P1 = R[rows, j % depth], R[rows, (j + 1) % depth]
        y = R[:, sn, 0:4]
        # delayed state at the stages: grid point j, Hermite midpoint, grid point j + 1
        mid = np.empty_like(y)
        mid[:, 0:2] = 0.5 * (P0[:, 0:2] + P1[:, 0:2]) + 0.125 * dt * (P0[:, 2:4] - P1[:, 2:4])
        mid[:, 2:4] = 0.5 * (P0[:, 2:4] + P1[:, 2:4]) + 0.125 * dt * (P0[:, 4:6] - P1[:, 6:8])
        tj = (n - N) * dt
        if scalar:
            t0 = float(tj[0])
            u0 = _pd(t0, P0[:, 0:4], ref, g)
            um = _pd(t0 + h2, mid, ref, g)
            u1 = _pd(t0 + dt, P1[:, 0:4], ref, g)
            if j[0] < 0:  # zero past: no torque before t = L (the step ending at L included)
                u0, um, u1 = 0.0 * u0, 0.0 * um, 0.0 * u1
        else:
            u0, um, u1 = (_pd_rows(tj + c, q, ref, g, j >= 0)
                          for c, q in ((0.0, P0[:, 0:4]), (h2, mid), (dt, P1[:, 0:4])))
        if np.any(j == 0) or n == 0:  # torque jumps at t = L: a+ differs from a−
            k1 = _rhs(y, u0, coeffs)
        else:
            k1 = np.column_stack((y[:, 2:4], R[:, sn, 6:8]))
        R[:, sn, 4:6] = k1[:, 2:4]
        k2 = _rhs(y + h2 * k1, um, coeffs)
        k3 = _rhs(y + h2 * k2, um, coeffs)
        k4 = _rhs(y + dt * k3, u1, coeffs)
        y1 = y + h6 * (k1 + 2.0 * (k2 + k3) + k4)
        s1 = (n + 1) % depth  # the slot of grid point n − N, no longer needed
        R[:, s1, 0:4] = y1
        R[:, s1, 6:8] = _rhs(y1, u1, coeffs)[:, 2:4]
        return R.reshape(Z.shape)

    return step, depth


def _pd_rows(t: np.ndarray, q: np.ndarray, ref: ReferenceTrajectory, g: PDGains,
             active: np.ndarray) -> np.ndarray:
    """PD (B, 2) at per-row reference times t (B,), zero where not ``active`` (zero past)."""
    A, w = ref.amplitude, ref.omega
    qd, dqd = A * np.sin(w * t), A * w * np.cos(w * t)
    u = g.K_p * (qd[:, None] - q[:, 0:2]) + g.K_d * (dqd[:, None] - q[:, 2:4])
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
    tau_cmd = _pd_rows(r.t, np.hstack([q, dq]), ref, g, np.ones(r.t.size, bool))
    tau_app = np.zeros_like(tau_cmd)
    tau_app[m.delay_steps:] = tau_cmd[:tau_cmd.shape[0] - m.delay_steps]
    n = r.t.size
    return SimResult(t=r.t, master=RobotTrace(theta=q, dtheta=dq, tau_cmd=tau_cmd,
                                              tau_app=tau_app),
                     slave=None, diagnostics=np.zeros((n, 0)),
                     scenario={**scenario.to_dict(), "loop": "continuous", "dde_step": dt})
