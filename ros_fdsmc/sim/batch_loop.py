"""Batched master-slave closed loop: B slaves, each with its own parameters, dead time or
uncertain delay (:mod:`ros_fdsmc.sim.batch_delay`: the loop's newest-arrival rule over the
member's seeded delays and losses), controller gains and measurement noise, stepped at once in
numpy (the slaves' RK4 in a compiled kernel, :func:`ros_fdsmc.core.kernels.rk4_batch`).

The order of operations is :func:`ros_fdsmc.sim.oracle.simulate`'s (sample, command, delay
line, RK4 over the held torque). The master does not depend on the slaves, so it runs once, on
floats, exactly as in the loop; its sample is shared by the batch. Member ``b`` equals the loop
run of the same parameters up to rounding of the vectorised arithmetic (``numpy`` instead of
``math`` transcendental functions, the order of the fractional operators' dot products): a
relative 1e-12 on the RMSEs of a tracking run (tests/atlas).

A member *diverges* at the first sample where its tracking error is non-finite or above
:data:`~ros_fdsmc.sim.result.DIVERGED` rad (the rule of the loop's
:func:`~ros_fdsmc.analysis.sync_metrics.sync_metrics`). From then on it is frozen: at every
sample its state, effort and commands are replaced by zeros, so it can neither overflow nor
spread NaN to the others; its RMSEs and total variation are NaN.

The per-sample bookkeeping (divergence, squared errors, delay lines, total variation) runs in
compiled kernels (:func:`~ros_fdsmc.core.kernels.freeze_and_score`,
:func:`~ros_fdsmc.core.kernels.delay_apply`): the loop in Python only sequences them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ros_fdsmc.control.afdsmc import AFDSMCConfig
from ros_fdsmc.control.batch import BatchedFDSMC, BatchedPD, BatchedSMC
from ros_fdsmc.control.batch.batched_afdsmc import BatchedAFDSMC
from ros_fdsmc.control.fdsmc import FDSMCConfig
from ros_fdsmc.control.smc import SMCConfig
from ros_fdsmc.core.delay import DelayLine
from ros_fdsmc.core.delay_model import DelayModel
from ros_fdsmc.core.integrator import rk4_period
from ros_fdsmc.core.kernels import freeze_and_score, rk4_batch
from ros_fdsmc.core.robot import NOMINAL, RobotParams
from ros_fdsmc.core.trajectory import pd_torque
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.batch_delay import BatchedSlaveLine
from ros_fdsmc.sim.controllers import predictor_delays
from ros_fdsmc.sim.noise import NoiseSpec
from ros_fdsmc.sim.result import DIVERGED, RMSE_WINDOWS
from ros_fdsmc.sim.scenario import Scenario

#: Noise is drawn in blocks of this many periods.
NOISE_BLOCK = 1024


@dataclass(frozen=True)
class Member:
    """One scenario of a batch.

    Parameters
    ----------
    slave : RobotParams
        The slave's physical parameters.
    dead_time_steps : int
        The slave's dead time (control periods): the delay of a fixed model, the nominal one
        (the predictor's, unless told bounds) of an uncertain model.
    config : FDSMCConfig, AFDSMCConfig, SMCConfig or None
        The resolved controller configuration (``None``: the slave's PD).
    noise : NoiseSpec
        Measurement noise on the slave's sample.
    delay : DelayModel, optional
        The slave relay's delay model (the loop's ``Scenario.slave_delay``); ``None`` or a
        fixed lossless model = ``dead_time_steps`` (:mod:`ros_fdsmc.sim.batch_delay`).
    """

    slave: RobotParams
    dead_time_steps: int
    config: FDSMCConfig | SMCConfig | None = None
    noise: NoiseSpec = field(default_factory=NoiseSpec)
    delay: DelayModel | None = None


@dataclass
class BatchOutcome:
    """Metrics of a batch.

    Attributes
    ----------
    rmse : ndarray, shape (B, len(RMSE_WINDOWS), 2)
        Tracking RMSE (rad) per window of :data:`RMSE_WINDOWS` and link; NaN for a window
        shorter than 10 periods and for a diverged member.
    tv_per_s : ndarray, shape (B,)
        Total variation of the applied torque per second (N*m/s), both joints; NaN if diverged.
    diverged : ndarray of bool, shape (B,)
    max_error : ndarray, shape (B,)
        Largest tracking error (rad) of either link over the run, up to divergence.
    diverged_at_s : ndarray, shape (B,)
        Time of the first diverged sample (s), NaN if none.
    theta : ndarray, shape (n + 1, B, 2) or None
        The slaves' joint angles (rad), when recorded.
    master_theta : ndarray, shape (n + 1, 2) or None
    estimate : ndarray, shape (B, 5) or None
        An adaptive controller's model ``(J1, J2, beta, D1, D2)`` at the end of the run.
    dead_time_hat : ndarray, shape (B,) or None
        Its identified dead time at the end (s).
    """

    rmse: np.ndarray
    tv_per_s: np.ndarray
    diverged: np.ndarray
    diverged_at_s: np.ndarray
    max_error: np.ndarray | None = None
    theta: np.ndarray | None = None
    master_theta: np.ndarray | None = None
    estimate: np.ndarray | None = None
    dead_time_hat: np.ndarray | None = None


def member_predictor(scenario: Scenario, member: Member) -> tuple[int, tuple[int, int] | None]:
    """The FDSMC predictor's delay and told bounds for ``member`` (periods), as
    ``make_controller`` chooses them (:func:`~ros_fdsmc.sim.controllers.predictor_delays`)."""
    at_act = scenario.controller.get("delay_placement", "through-relay") == "at-actuator"
    return predictor_delays(member.config, 0 if at_act else member.dead_time_steps,
                            scenario.control_period)


def _controller(scenario: Scenario, members: list[Member]):
    cfgs = [m.config for m in members]
    kinds = {type(c) for c in cfgs}
    if len(kinds) != 1:
        raise ValueError("a batch runs one controller family")
    if cfgs[0] is None:
        return BatchedPD(scenario.reference, scenario.master_pd)
    if isinstance(cfgs[0], SMCConfig):
        return BatchedSMC(cfgs, NOMINAL, scenario.master.params)
    plans = [member_predictor(scenario, m) for m in members]
    if isinstance(cfgs[0], AFDSMCConfig):
        if any(p[1] is not None for p in plans):
            raise ParameterError("controller 'afdsmc' assumes a fixed dead time: it takes no "
                                 "`delay_min`/`delay_max` (use 'fdsmc' or 'dsmc' with bounds)")
        return BatchedAFDSMC(cfgs, scenario.control_period, scenario.reference,
                             scenario.master_pd, model=NOMINAL,
                             master_model=scenario.master.params,
                             delay_steps=[p[0] for p in plans])
    return BatchedFDSMC(cfgs, scenario.control_period, scenario.reference, scenario.master_pd,
                        model=NOMINAL, master_model=scenario.master.params,
                        delay_steps=[p[0] for p in plans], delay_bounds=[p[1] for p in plans])


class _Noise:
    """Per-member noise streams, drawn in blocks; ``at(k)`` is shape (4, B)."""

    def __init__(self, members: list[Member]) -> None:
        self.idx = [b for b, m in enumerate(members) if m.noise.active]
        self.rngs = [members[b].noise.rng() for b in self.idx]
        self.sig = np.array([[m.noise.theta] * 2 + [m.noise.dtheta] * 2 for m in members]).T
        self.block = np.zeros((NOISE_BLOCK, 4, len(members)))

    def at(self, k: int) -> np.ndarray:
        j = k % NOISE_BLOCK
        if j == 0:
            for b, g in zip(self.idx, self.rngs, strict=False):
                self.block[:, :, b] = g.standard_normal((NOISE_BLOCK, 4))
        return self.sig * self.block[j]


def simulate_batch(scenario: Scenario, members: list[Member], *, record: bool = False
                   ) -> BatchOutcome:
    """Run the master and ``len(members)`` slaves of ``scenario`` (see module docstring).

    Parameters
    ----------
    scenario : Scenario
        A ``sync-*`` scenario: time grid, reference, master, delay placement, substeps. Its
        slave and controller configuration are replaced by each member's.
    members : list of Member
        One controller family (PD, SMC or FDSMC/DSMC) for the whole batch.
    record : bool
        Keep the joint angles of every sample (memory ``(n + 1) B 16`` bytes).
    """
    with np.errstate(all="ignore"):
        return _run(scenario, members, record)


def _run(sc: Scenario, members: list[Member], record: bool) -> BatchOutcome:
    h, n, B = sc.control_period, sc.n_steps, len(members)
    ctrl = _controller(sc, members)
    cm = sc.master.params.coeffs
    cs = np.array([m.slave.coeffs for m in members], dtype=float).T.copy()  # (5, B)
    at_act = sc.controller.get("delay_placement", "through-relay") == "at-actuator"
    d = np.array([0 if at_act else m.dead_time_steps for m in members], dtype=np.int64)
    line = BatchedSlaveLine([None if at_act else m.delay for m in members], d, n)
    noise = _Noise(members) if any(m.noise.active for m in members) else None
    t_arr = np.arange(n + 1) * h
    end = float(t_arr[-1])
    wins = [(t0, min(t1, end)) for t0, t1 in RMSE_WINDOWS]
    masks = [(t_arr >= t0) & (t_arr <= t1) for t0, t1 in wins]
    counts = np.array([mk.sum() for mk in masks], dtype=float)
    sq = np.zeros((len(wins), 2, B))
    tv = np.zeros(B)
    alive, div_at = np.ones(B, dtype=bool), np.full(B, np.nan)
    emax, mcol = np.zeros(B), np.zeros((2, 1))
    th = np.empty((n + 1, B, 2)) if record else None
    thm = np.empty((n + 1, 2)) if record else None
    line_m = DelayLine(sc.master.delay_steps)
    xm, em = (0.0, 0.0, 0.0, 0.0), (0.0, 0.0)
    X = np.zeros((4, B))  # the slaves' states
    app = np.zeros((2, B))  # the torques applied over the last period (the effort)
    S = np.empty((6, B))  # the controller's sample: measured state and effort
    in_window = np.ascontiguousarray(np.array(masks).T)  # (n + 1, W)
    for k in range(n + 1):
        t = k * h
        um = pd_torque(t, xm, sc.reference, sc.master_pd)
        am = line_m.push(um)
        mcol[0, 0], mcol[1, 0] = xm[0], xm[1]
        np.fmax(emax, np.abs(X[:2] - mcol).max(axis=0), out=emax)  # before any freeze
        freeze_and_score(X, app, xm[0], xm[1], alive, div_at, t, DIVERGED, sq, in_window[k])
        if record:
            th[k] = X[:2].T
            thm[k] = xm[:2]
        S[:4] = X
        if noise is not None:
            S[:4] += noise.at(k)
        S[4:] = app
        u = np.asarray(ctrl.step(k, t, (*xm, *em), S), dtype=float)
        line.apply(k, u, alive, app, tv)
        if k == n:
            break
        xm = rk4_period(xm, am[0], am[1], cm, h, sc.master.substeps, math)
        em = am
        X = rk4_batch(X, app[0], app[1], cs, h, sc.slave.substeps)
    rmse = np.sqrt(sq / counts[:, None, None]).transpose(2, 0, 1)
    short = np.array([t1 - t0 < 10 * h for t0, t1 in wins])
    rmse[:, short, :] = np.nan
    rmse[~alive] = np.nan
    tvs = np.where(alive, tv / (end - float(t_arr[0])), np.nan)
    est = getattr(ctrl, "estimate", None)
    return BatchOutcome(rmse=rmse, tv_per_s=tvs, diverged=~alive, diverged_at_s=div_at,
                        max_error=emax, theta=th, master_theta=thm,
                        estimate=None if est is None else est.T.copy(),
                        dead_time_hat=getattr(ctrl, "dead_time_hat", None))
