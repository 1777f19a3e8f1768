"""Batched reference simulation of many single robots under delayed PD (the chaos study).

All robots share the model and the reference; each has its own dead time ``L_b = d_b h``. The
arithmetic is the scalar path's (the same :func:`~ros_fdsmc.core.trajectory.pd_torque`,
:class:`~ros_fdsmc.core.delay.DelayLine` and :func:`ros_fdsmc.core.integrator.rk4_period` with
``xp=numpy``), so robot ``b`` of a batch equals a single run with ``L = L_b`` to rounding.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ros_fdsmc.core.delay import DelayLine
from ros_fdsmc.core.integrator import rk4_period
from ros_fdsmc.core.robot import NOMINAL, RobotParams
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory, pd_torque
from ros_fdsmc.core.validate import positive, positive_int, whole_periods
from ros_fdsmc.errors import ParameterError


@dataclass
class BatchResult:
    """Samples of a batch of robots.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Recorded sample times (s).
    L : ndarray, shape (B,)
        Dead time of each robot (s).
    theta, dtheta : ndarray, shape (m, B, 2)
        Joint angles (rad) and velocities (rad/s).
    """

    t: np.ndarray
    L: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray


def simulate_pd_batch(L, duration: float, *, params: RobotParams = NOMINAL,
                      control_period: float = 1e-3, substeps: int = 1,
                      reference: ReferenceTrajectory | None = None, gains: PDGains | None = None,
                      record_every: int = 1, record_from: float = 0.0,
                      progress: Callable[[int, int], None] | None = None) -> BatchResult:
    """Simulate ``len(L)`` robots, each under PD through its own dead time.

    Parameters
    ----------
    L : array_like, shape (B,)
        Dead times (s), each a whole number of control periods.
    duration : float
        Simulated time (s).
    params : RobotParams
        The robots' model (shared).
    control_period : float
        ``h`` (s).
    substeps : int
        RK4 steps per period.
    reference, gains : optional
        Desired trajectory and PD gains (the paper's by default).
    record_every : int
        Keep every ``record_every``-th sample.
    record_from : float
        Keep samples from this time on (s), e.g. after a transient.
    progress : callable, optional
        ``progress(k, n)`` every 1000 steps.
    """
    h = positive("control_period", control_period)
    L = np.atleast_1d(np.asarray(L, dtype=float))
    if L.ndim != 1 or L.size == 0:
        raise ParameterError("`L` must be a non-empty 1-D array of dead times (s)")
    d = np.array([whole_periods("L", v, h, minimum=0) for v in L], dtype=np.int64)
    n = whole_periods("duration", positive("duration", duration), h, minimum=1)
    every = positive_int("record_every", record_every)
    k0 = int(np.ceil(record_from / h - 1e-9))
    ref = reference or ReferenceTrajectory()
    gains = gains or PDGains()
    coeffs = params.coeffs
    B = L.size
    line = DelayLine(d, 2, batch=B)
    u = np.empty((B, 2))
    x = (np.zeros(B), np.zeros(B), np.zeros(B), np.zeros(B))
    keep = [k for k in range(n + 1) if k >= k0 and (k - k0) % every == 0]
    out_q = np.empty((len(keep), B, 2))
    out_dq = np.empty((len(keep), B, 2))
    j = 0
    for k in range(n + 1):
        if j < len(keep) and keep[j] == k:
            out_q[j, :, 0], out_q[j, :, 1] = x[0], x[1]
            out_dq[j, :, 0], out_dq[j, :, 1] = x[2], x[3]
            j += 1
        if k == n:
            break
        u[:, 0], u[:, 1] = pd_torque(k * h, x, ref, gains)
        applied = line.push(u)  # zero history before the first command
        x = rk4_period(x, applied[:, 0], applied[:, 1], coeffs, h, substeps, np)
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    return BatchResult(t=np.asarray(keep) * h, L=d * h, theta=out_q, dtheta=out_dq)
