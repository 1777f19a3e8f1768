"""Maximum Lyapunov exponent of a fixed-step map by two-trajectory renormalisation.

G. Benettin, L. Galgani, A. Giorgilli, J.-M. Strelcyn (1980), Meccanica 15:9–20 (the
renormalisation scheme); here with a finite perturbation d0 instead of the tangent map, so
any step function works, including a delay system whose state holds its history buffer.

The finite perturbation is the estimate's weakness: on a map whose rounding differences are
amplified by transient bursts (the delayed robot, docs/analysis.md) the result depends on d0.
The tangent estimate (:mod:`ros_fdsmc.analysis.tangent`) has no d0; this one is kept as a
diagnostic and for maps without a Jacobian. :func:`summarise` turns per-cycle ln growths into
the result type shared by both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ros_fdsmc.core.validate import positive, positive_int
from ros_fdsmc.errors import DataError, ParameterError

Step = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class BenettinResult:
    """Outcome of :func:`benettin`.

    Attributes
    ----------
    exponent : float
        Mean over seeds of the exponent estimates, per unit of time (``dt`` per step).
    exponents : ndarray, shape (s,)
        Estimate of each seed.
    time : ndarray, shape (r,)
        Elapsed time after each renormalisation (unit of dt), transient excluded.
    running : ndarray, shape (r,)
        Running estimate (mean over seeds): accumulated ln growth / elapsed time.
    running_per_seed : ndarray, shape (r, s)
    d0 : float
        Perturbation size (unit of the state); NaN for the tangent estimate.
    block_exponents : ndarray, shape (b, s), optional
        Estimate of each of b consecutive equal blocks of each seed (``None``: one block, the
        seeds' :attr:`exponents`).
    method : str
        ``'twin'`` (two trajectories d0 apart, :func:`benettin`) or ``'tangent'``
        (:func:`ros_fdsmc.analysis.tangent.tangent_benettin`).
    """

    exponent: float
    exponents: np.ndarray
    time: np.ndarray
    running: np.ndarray
    running_per_seed: np.ndarray
    d0: float
    block_exponents: np.ndarray | None = None
    method: str = "twin"

    def __post_init__(self) -> None:
        if self.running.shape != self.time.shape:
            raise DataError(f"`running` {self.running.shape} and `time` {self.time.shape} differ")

    @property
    def stderr(self) -> float:
        """Standard error of :attr:`exponent`: spread of the block-and-seed estimates over
        the square root of their number (blocks treated as independent: choose them longer
        than the correlation time). NaN for a single estimate."""
        v = (self.exponents if self.block_exponents is None
             else np.ravel(self.block_exponents))
        return float(np.std(v, ddof=1) / np.sqrt(v.size)) if v.size > 1 else float("nan")


def benettin(
    step: Step,
    x0: object,
    *,
    n_steps: int,
    renorm_every: int = 1,
    d0: float = 1e-8,
    transient: int = 0,
    dt: float = 1.0,
    batched: bool = False,
    seed: int = 0,
    align: int = 0,
    blocks: int = 1,
) -> BenettinResult:
    """Largest Lyapunov exponent of ``x -> step(x)`` from the growth of a small perturbation.

    A reference trajectory and a companion started ``d0`` away (in a random direction) are
    advanced together; every ``renorm_every`` steps the ln of their distance over ``d0`` is
    accumulated and the companion is pulled back to distance ``d0`` along the current
    separation. The exponent is the accumulated ln growth over the elapsed time.

    Parameters
    ----------
    step : callable
        ``step(x) -> x_next`` on a flat state of shape (d,); with ``batched=True`` it takes and
        returns shape (m, d) (rows independent), and all trajectories advance in one call.
    x0 : array_like, shape (d,) or (s, d)
        Initial state; s rows are s seeds (independent reference trajectories).
    n_steps : int
        Steps after the transient and the alignment; the estimate uses
        ``n_steps // renorm_every`` cycles.
    renorm_every : int
        Steps between renormalisations. The separation must stay small (linear regime) over
        a cycle: ``d0 * exp(lambda * renorm_every * dt)`` well below the attractor's size.
    d0 : float
        Perturbation size, Euclidean norm in state units. Small enough to be linear, large
        enough to stay above rounding (1e-8 for states of order 1).
    transient : int
        Steps the reference trajectories take before the perturbation starts.
    dt : float
        Time per step (s; 1 for a map): the exponent is per unit of dt.
    batched : bool
        Whether ``step`` accepts a (m, d) batch.
    seed : int
        Seed of the random perturbation directions.
    align : int
        Steps (rounded down to whole cycles) over which the perturbation is renormalised but
        its growth discarded: the random initial direction needs this long to turn into the
        most unstable one, and its ln projection (≈ −ln 2 and worse in many dimensions) would
        otherwise bias a finite run by that amount divided by the run's length.
    blocks : int
        Consecutive equal blocks the cycles are split into (1 .. number of cycles). Each
        block of each seed gives an estimate; :attr:`BenettinResult.stderr` is the standard
        error of their mean.

    Returns
    -------
    BenettinResult

    Raises
    ------
    DataError
        If a state becomes non-finite or the perturbation collapses to zero.
    """
    X0, n_cycles, renorm_every, d0, dt = _check(x0, n_steps, renorm_every, d0, dt, transient)
    blocks = positive_int("blocks", blocks)
    if blocks > n_cycles:
        raise ParameterError(f"`blocks` = {blocks} exceeds the {n_cycles} renormalisations")
    if isinstance(align, bool) or int(align) != align or align < 0:
        raise ParameterError(f"`align` = {align!r} must be a whole number of steps >= 0")
    s, d = X0.shape
    advance = _advancer(step, batched, d)
    ref = X0.copy()
    for k in range(int(transient)):
        ref = advance(ref)
        if not np.all(np.isfinite(ref)):
            raise DataError(f"the reference trajectory became non-finite at transient step {k}")
    u = np.random.default_rng(seed).standard_normal((s, d))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    Z = np.concatenate([ref, ref + d0 * u])
    n_align = int(align) // renorm_every
    logs = _cycles(advance, Z, s, n_align + n_cycles, renorm_every, d0)[n_align:]
    return summarise(logs, renorm_every * dt, blocks, d0=d0)


def summarise(logs: np.ndarray, cycle: float, blocks: int, *, d0: float,
              method: str = "twin") -> BenettinResult:
    """Exponents of per-cycle ln growths.

    Parameters
    ----------
    logs : ndarray, shape (c, s)
        ln growth of each cycle (after the alignment) of each seed.
    cycle : float
        Duration of one cycle (unit of time of the exponent).
    blocks : int
        Consecutive equal blocks the cycles are split into (1 .. c).
    d0 : float
        Perturbation size (NaN for the tangent).
    method : str
        ``'twin'`` or ``'tangent'``.

    Returns
    -------
    BenettinResult
    """
    n_cycles = logs.shape[0]
    time = np.arange(1, n_cycles + 1) * cycle
    running_per_seed = np.cumsum(logs, axis=0) / time[:, None]
    edges = np.linspace(0, n_cycles, blocks + 1).round().astype(int)
    per_block = np.stack([logs[a:b].sum(axis=0) / ((b - a) * cycle)
                          for a, b in zip(edges[:-1], edges[1:], strict=True)])
    exponents = running_per_seed[-1].copy()
    return BenettinResult(
        exponent=float(exponents.mean()), exponents=exponents, time=time,
        running=running_per_seed.mean(axis=1), running_per_seed=running_per_seed, d0=d0,
        block_exponents=per_block, method=method,
    )


def _check(x0: object, n_steps: int, renorm_every: int, d0: float, dt: float,
           transient: int) -> tuple[np.ndarray, int, int, float, float]:
    """Validate :func:`benettin`'s settings; return (X0 (s, d), cycles, renorm, d0, dt)."""
    X0 = np.array(x0, dtype=float)
    if X0.ndim == 1:
        X0 = X0[None, :]
    if X0.ndim != 2 or X0.shape[1] < 1:
        raise DataError(f"`x0` has shape {np.shape(x0)}; expected (d,) or (s, d)")
    n_steps = positive_int("n_steps", n_steps)
    renorm_every = positive_int("renorm_every", renorm_every)
    if renorm_every > n_steps:
        raise ParameterError(
            f"`renorm_every` = {renorm_every} must not exceed `n_steps` = {n_steps}"
        )
    if isinstance(transient, bool) or int(transient) != transient or transient < 0:
        raise ParameterError(f"`transient` = {transient!r} must be a whole number >= 0")
    return X0, n_steps // renorm_every, renorm_every, positive("d0", d0), positive("dt", dt)


def _advancer(step: Step, batched: bool, d: int) -> Step:
    """``step`` applied to every row of a (m, d) batch, its output shape checked."""

    def advance(Z: np.ndarray) -> np.ndarray:
        if batched:
            out = np.asarray(step(Z), dtype=float)
        else:
            out = np.stack([np.asarray(step(z), dtype=float).reshape(d) for z in Z])
        if out.shape != Z.shape:
            raise DataError(f"`step` returned shape {out.shape}; expected {Z.shape}")
        return out

    return advance


def _cycles(advance: Step, Z: np.ndarray, s: int, n_cycles: int, renorm_every: int,
            d0: float) -> np.ndarray:
    """Advance references Z[:s] and companions Z[s:]; ln growth per cycle, shape (c, s)."""
    logs = np.empty((n_cycles, s))
    for c in range(n_cycles):
        for _ in range(renorm_every):
            Z = advance(Z)
        if not np.all(np.isfinite(Z)):
            raise DataError(f"a trajectory became non-finite in cycle {c} of {n_cycles}")
        sep = Z[s:] - Z[:s]
        dist = np.linalg.norm(sep, axis=1)
        if np.any(dist == 0.0):
            raise DataError(
                f"the perturbation collapsed to zero in cycle {c}; increase `d0` = {d0:g}"
            )
        logs[c] = np.log(dist / d0)
        Z[s:] = Z[:s] + sep * (d0 / dist)[:, None]
    return logs
