"""Largest Lyapunov exponent of the delayed robot (the paper's 0.041, Figs. 2-4).

Both loops of docs/semantics.md: ``loop='digital'`` (the node graph's sampled, held PD, below)
and ``loop='continuous'`` (the paper's DDE, :mod:`ros_fdsmc.sim.continuous`, whose state is the
dense history over [t − L, t] on the RK4 grid).

Model-based: :func:`max_lyapunov_delay` runs Benettin's method on the delay system of
docs/semantics.md. Its state is the robot state *and* the whole delay line: for the digital loop
the d = L / h commanded torques still in flight (with a zero-order hold of period h its state is
exactly these 4 + 2d numbers), for the continuous loop the stored history. The reference θ_d(t)
makes the map non-autonomous, so the maps take the step index.

* ``method='tangent'`` (default): the tangent vector is carried by the exact Jacobian of the
  one-step map (:mod:`ros_fdsmc.analysis.tangent`, complex step of the compiled maps of
  :mod:`ros_fdsmc.analysis.tangent_kernels`); for the continuous loop this is the variational
  DDE discretised by the same RK4 and Hermite history. No perturbation size.
* ``method='twin'``: two trajectories ``d0`` apart (:func:`ros_fdsmc.analysis.benettin.benettin`)
  on the same compiled maps (bit for bit the numpy maps :func:`delay_step` /
  :func:`continuous_step`, which remain the readable reference). Kept as a diagnostic only: on
  this system its value depends on d0 (docs/analysis.md shows the scan).

Data-based: :func:`lyapunov_from_series` runs Rosenstein's method on a θ2 series. The notes
(docs/analysis.md, paper-reading) measured it fragile on this system; prefer the model-based
estimate.

Units: exponents are in 1/s. The paper's 0.041 has no unit; λ·Δt, the ln growth per sample at
a sampling interval Δt (0.05 s by default), is reported next to it for comparison.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ros_fdsmc.analysis.benettin import BenettinResult, benettin
from ros_fdsmc.analysis.rosenstein import RosensteinResult, rosenstein
from ros_fdsmc.analysis.tangent import tangent_benettin
from ros_fdsmc.analysis.tangent_kernels import tangent_advance
from ros_fdsmc.core.integrator import rk4_period
from ros_fdsmc.core.robot import NOMINAL, RobotParams
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory
from ros_fdsmc.core.validate import (
    choice,
    non_negative,
    positive,
    positive_int,
    whole_periods,
)
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.continuous import WIDTH, make_dde_step

#: Sampling interval (s) at which the per-sample value λ·Δt is reported beside the paper's
#: unit-less 0.041 (λ ≈ 0.82 /s at this Δt; the measured λ give 0.027-0.029, docs/analysis.md).
SAMPLE_INTERVAL = 0.05
#: Default control periods between renormalisations (0.1 s at h = 1 ms).
RENORM_EVERY = 100
#: Seconds after the transient over which the perturbation aligns (growth discarded).
ALIGN = 20.0
#: Blocks per seed for the standard error.
BLOCKS = 5
#: The two loops (docs/semantics.md).
LOOPS = ("digital", "continuous")
#: Default RK4 step of the continuous loop in the Lyapunov runs (s); docs/analysis.md compares
#: it with 0.5 ms.
DDE_STEP = 1e-3
#: The estimators: tangent dynamics (default) or two trajectories d0 apart (diagnostic).
METHODS = ("tangent", "twin")
#: Perturbation size of the twin estimate when none is given.
TWIN_D0 = 1e-8
#: Size (rad, rad/s) of the random offsets of seeds 1.. from the paper's zero initial state.
INIT_SPREAD = 1e-3


@dataclass(frozen=True)
class DelayLyapunovResult:
    """Outcome of :func:`max_lyapunov_delay`.

    Attributes
    ----------
    L : float
        Dead time (s).
    exponent : float
        Mean over seeds of the largest Lyapunov exponent (1/s).
    stderr : float
        Standard error of :attr:`exponent` across seeds (1/s; NaN for one seed).
    exponents : ndarray, shape (s,)
        Estimate of each seed (1/s).
    sample_interval : float
        Δt (s) of :attr:`per_sample`.
    benettin : BenettinResult
        The raw run: running estimate (1/s) against time after the transient (s).
    settings : dict
        method, loop, duration, transient, align, blocks, control_period, step,
        renorm_every, d0 (None for the tangent), seeds, state_dim.
    """

    L: float
    exponent: float
    stderr: float
    exponents: np.ndarray
    sample_interval: float
    benettin: BenettinResult
    settings: dict[str, Any]

    @property
    def per_sample(self) -> float:
        """λ·Δt: the ln growth per sample at :attr:`sample_interval` (unit-less)."""
        return self.exponent * self.sample_interval

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no running curve)."""
        return {
            "L": self.L, "exponent_per_s": self.exponent, "stderr_per_s": self.stderr,
            "exponents_per_s": [float(v) for v in self.exponents],
            "block_exponents_per_s": np.asarray(self.benettin.block_exponents).tolist(),
            "sample_interval": self.sample_interval, "per_sample": self.per_sample,
            **self.settings,
        }


def delay_step(L: float, *, control_period: float = 1e-3, params: RobotParams = NOMINAL,
               reference: ReferenceTrajectory | None = None, gains: PDGains | None = None,
               substeps: int = 1, progress: Callable[[int, int], None] | None = None,
               total: int = 0) -> tuple[Callable[[np.ndarray], np.ndarray], int]:
    """Batched one-period map of the delayed PD robot, for :func:`benettin`.

    Parameters
    ----------
    L : float
        Dead time (s), a whole number of ``control_period``.
    control_period, params, reference, gains, substeps
        As :func:`ros_fdsmc.sim.batch.simulate_pd_batch`.
    progress : callable, optional
        ``progress(k, total)`` every 1000 calls.
    total : int
        The ``total`` passed to ``progress``.

    Returns
    -------
    step : callable
        ``step(Z) -> Z_next`` on shape (m, 4 + 2 d): columns ``θ1, θ2, θ̇1, θ̇2`` (rad, rad/s)
        then the d pending torque pairs (N·m) as a ring buffer; the n-th call advances from
        ``t = n h`` to ``(n + 1) h`` (all rows share the time). A fresh step starts at t = 0.
    dim : int
        ``4 + 2 d``.

    Notes
    -----
    Call n computes the PD command u[n] from the row's state and θ_d(n h), applies u[n − d]
    (ring slot n mod d, initially zero: the paper's zero history) and stores u[n] there, then
    advances by :func:`~ros_fdsmc.core.integrator.rk4_period` (numpy path). Starting from zeros
    this is robot-for-robot the arithmetic of ``simulate_pd_batch`` (tested bit for bit).
    """
    from ros_fdsmc.core.delay import ring_exchange
    from ros_fdsmc.core.trajectory import pd_torque

    h = positive("control_period", control_period)
    d = whole_periods("L", L, h, minimum=0)
    ref = reference or ReferenceTrajectory()
    g = gains or PDGains()
    coeffs = params.coeffs
    substeps = positive_int("substeps", substeps)
    counter = [0]

    def step(Z: np.ndarray) -> np.ndarray:
        k = counter[0]
        Z = np.array(Z, dtype=float)
        x = (Z[:, 0], Z[:, 1], Z[:, 2], Z[:, 3])
        u = np.stack(pd_torque(k * h, x, ref, g), axis=1)
        ring = np.moveaxis(Z[:, 4:].reshape(len(Z), d, 2), 1, 0)  # view: slot, row, joint
        a = ring_exchange(ring, k, u, d)
        y = rk4_period(x, a[:, 0], a[:, 1], coeffs, h, substeps, np)
        for i in range(4):
            Z[:, i] = y[i]
        counter[0] = k + 1
        if progress is not None and k % 1000 == 0:
            progress(k, total)
        return Z

    return step, 4 + 2 * d


def continuous_step(L: float, *, dt: float = DDE_STEP, params: RobotParams = NOMINAL,
                    progress: Callable[[int, int], None] | None = None,
                    total: int = 0) -> tuple[Callable[[np.ndarray], np.ndarray], int]:
    """Batched one-step map of the continuous loop (:mod:`ros_fdsmc.sim.continuous`).

    Parameters
    ----------
    L : float
        Dead time (s), a positive whole number of ``dt``.
    dt : float
        RK4 step (s).
    params : RobotParams
        Robot model.
    progress : callable, optional
        ``progress(k, total)`` every 1000 calls.
    total : int
        The ``total`` passed to ``progress``.

    Returns
    -------
    step : callable
        ``step(Z) -> Z_next`` on shape (m, 8 (L / dt + 1)): the history over [t − L, t] (θ, θ̇
        and the one-sided accelerations at every grid point, :mod:`ros_fdsmc.sim.continuous`);
        the n-th call advances from ``n dt`` to ``(n + 1) dt``. The zero state is the paper's
        zero history.
    dim : int
        The row length.
    """
    dde, depth = make_dde_step(L, dt=dt, params=params)
    counter = [0]

    def step(Z: np.ndarray) -> np.ndarray:
        k = counter[0]
        out = dde(Z, k)
        counter[0] = k + 1
        if progress is not None and k % 1000 == 0:
            progress(k, total)
        return out

    return step, depth * WIDTH


def max_lyapunov_delay(
    L: float,
    *,
    duration: float = 200.0,
    transient: float = 20.0,
    renorm_every: int = RENORM_EVERY,
    d0: float | None = None,
    seeds: int = 4,
    control_period: float = 1e-3,
    params: RobotParams = NOMINAL,
    sample_interval: float = SAMPLE_INTERVAL,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    loop: str = "digital",
    dde_step: float = DDE_STEP,
    align: float = ALIGN,
    blocks: int = BLOCKS,
    method: str = "tangent",
    substeps: int = 1,
) -> DelayLyapunovResult:
    """Largest Lyapunov exponent (1/s) of the robot under delayed PD, by Benettin's method.

    Parameters
    ----------
    L : float
        Dead time (s), a whole number of ``control_period`` (digital) or a positive whole
        number of ``dde_step`` (continuous).
    duration : float
        Time over which the exponent is averaged, after the transient and the alignment (s).
    transient : float
        Time the reference trajectories run before the tangent (or twin) starts (s); covers
        the start-up from the zero history.
    renorm_every : int
        Control periods between renormalisations (default 100 = 0.1 s at 1 ms; the
        continuous loop renormalises after the same time). For the tangent only a guard
        against over- and underflow; for the twin it bounds the separation (d0 = 1e-8 stays
        below ~1e-5 over a cycle even in a burst, local growth e^7).
    d0 : float, optional
        Twin only: perturbation size, Euclidean norm over the whole state, history included
        (rad, rad/s, N·m for the digital loop's pending torques, rad/s² for the continuous
        loop's stored accelerations); default :data:`TWIN_D0`. Giving it with
        ``method='tangent'`` is an error.
    seeds : int
        Reference trajectories in one batch: seed 0 starts from the paper's zero state, seed
        i >= 1 from it plus random offsets of size :data:`INIT_SPREAD` (rad, rad/s) on θ, θ̇;
        each has its own random initial direction.
    control_period : float
        ``h`` (s) of the digital loop; the time unit of ``renorm_every``.
    params : RobotParams
        Robot model (nominal).
    sample_interval : float
        Δt (s) for the per-sample value λ·Δt.
    seed : int
        Random seed of the offsets and directions.
    progress : callable, optional
        ``progress(k, n)`` in steps (tangent: once per renormalisation; twin: every 1000).
    loop : {'digital', 'continuous'}
        The sampled, held PD of the node graph (:func:`delay_step`) or the paper's DDE
        (:func:`continuous_step`); docs/semantics.md.
    dde_step : float
        RK4 step of the continuous loop (s), a divisor of ``L``.
    align : float
        Time (s) after the transient over which the direction aligns with the most unstable
        one; its growth is discarded.
    blocks : int
        Blocks per seed for :attr:`DelayLyapunovResult.stderr` (standard error of the
        seeds × blocks estimates).
    method : {'tangent', 'twin'}
        Tangent dynamics (exact Jacobian, no d0; the estimate) or two trajectories ``d0``
        apart (a diagnostic whose value depends on d0 on this system, docs/analysis.md).
        Both advance the compiled maps of :mod:`ros_fdsmc.analysis.tangent_kernels`, which
        are bit for bit :func:`delay_step` and :func:`continuous_step`.
    substeps : int
        RK4 steps per control period of the digital loop (its integrator step is h /
        substeps; the continuous loop's is ``dde_step``).

    Returns
    -------
    DelayLyapunovResult
    """
    method = choice("method", method, METHODS)
    if method == "tangent" and d0 is not None:
        raise ParameterError(
            f"`d0` = {d0!r} applies only to method='twin'; the tangent estimate has no "
            "perturbation size")
    loop = choice("loop", loop, LOOPS)
    h = positive("control_period", control_period)
    dt = h if loop == "digital" else positive("dde_step", dde_step)
    n_steps = whole_periods("duration", positive("duration", duration), dt, minimum=1)
    n_tr = whole_periods("transient", non_negative("transient", transient), dt, minimum=0)
    n_al = whole_periods("align", non_negative("align", align), dt, minimum=0)
    seeds = positive_int("seeds", seeds)
    renorm = positive_int("renorm_every", renorm_every) * whole_periods("control_period", h,
                                                                        dt, minimum=1)
    if renorm > n_steps:
        raise ParameterError(
            f"`renorm_every` = {renorm_every} periods exceeds `duration` = {duration!r} s"
        )
    sample_interval = positive("sample_interval", sample_interval)
    total = n_tr + n_al + n_steps
    if loop == "digital":
        L_used = whole_periods("L", L, h) * h
    else:
        L_used = whole_periods("L", L, dt, minimum=1) * dt
    rng = np.random.default_rng(seed)
    advance, dim = tangent_advance(L, loop=loop, dt=dt, params=params,
                                   substeps=positive_int("substeps", substeps))
    if method == "tangent":
        x0 = np.zeros((seeds, dim))
        x0[1:, :4] = INIT_SPREAD * rng.standard_normal((seeds - 1, 4))
        res = tangent_benettin(advance, x0, n_steps=n_steps, renorm_every=renorm,
                               transient=n_tr, dt=dt, seed=seed, align=n_al, blocks=blocks,
                               progress=progress)
    else:
        d0 = positive("d0", TWIN_D0 if d0 is None else d0)
        step = _twin_step(advance, total, progress)
        x0 = np.zeros((seeds, dim))
        x0[1:, :4] = INIT_SPREAD * rng.standard_normal((seeds - 1, 4))
        res = benettin(step, x0, n_steps=n_steps, renorm_every=renorm, d0=d0, transient=n_tr,
                       dt=dt, batched=True, seed=seed, align=n_al, blocks=blocks)
    return DelayLyapunovResult(
        L=L_used, exponent=res.exponent, stderr=res.stderr,
        exponents=res.exponents, sample_interval=sample_interval, benettin=res,
        settings={"method": method, "loop": loop, "duration": n_steps * dt,
                  "transient": n_tr * dt, "align": n_al * dt, "blocks": blocks,
                  "control_period": h, "step": dt, "renorm_every": renorm_every,
                  "d0": d0 if method == "twin" else None, "seeds": seeds,
                  "substeps": substeps if loop == "digital" else None,
                  "state_dim": dim},
    )


def _twin_step(advance: Callable[[np.ndarray, int, int], None], total: int,
               progress: Callable[[int, int], None] | None
               ) -> Callable[[np.ndarray], np.ndarray]:
    """A compiled map as :func:`benettin`'s batched ``step(Z) -> Z_next`` (call n = step n)."""
    counter = [0]

    def step(Z: np.ndarray) -> np.ndarray:
        k = counter[0]
        out = np.array(Z, dtype=float)
        advance(out, k, 1)
        counter[0] = k + 1
        if progress is not None and k % 1000 == 0:
            progress(k, total)
        return out

    return step


@dataclass(frozen=True)
class SeriesLyapunov:
    """Outcome of :func:`lyapunov_from_series`.

    Attributes
    ----------
    exponent : float
        Rosenstein's estimate (1/s).
    per_sample : float
        ``exponent * sample_interval`` (unit-less).
    sample_interval : float
        Δt (s).
    rosenstein : RosensteinResult
        The full result (divergence curve, fit, verdict).
    """

    exponent: float
    per_sample: float
    sample_interval: float
    rosenstein: RosensteinResult


def lyapunov_from_series(theta2: object, dt: float, *,
                         sample_interval: float = SAMPLE_INTERVAL,
                         **kwargs: Any) -> SeriesLyapunov:
    """Rosenstein's exponent of a sampled θ2 series, in 1/s and per sample at Δt.

    Parameters
    ----------
    theta2 : array_like, shape (n,)
        Uniformly sampled angle (rad); typically after the transient, decimated to a few ms.
    dt : float
        Its sampling step (s).
    sample_interval : float
        Δt (s) of the per-sample value.
    **kwargs
        Passed to :func:`~ros_fdsmc.analysis.rosenstein.rosenstein` (emb_dim, lag, ...).

    Returns
    -------
    SeriesLyapunov
    """
    sample_interval = positive("sample_interval", sample_interval)
    r = rosenstein(theta2, dt, **kwargs)
    return SeriesLyapunov(exponent=r.exponent, per_sample=r.exponent * sample_interval,
                          sample_interval=sample_interval, rosenstein=r)
