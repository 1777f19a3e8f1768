"""Largest Lyapunov exponent from the tangent dynamics (Benettin et al. 1980), no d0.

A tangent vector ``v`` is carried along the reference trajectory by the exact Jacobian of the
discrete map, ``v ← J(x) v``, and renormalised to unit length every ``renorm_every`` steps; the
exponent is the accumulated ln of its growth over the elapsed time. Unlike the two-trajectory
estimate (:func:`ros_fdsmc.analysis.benettin.benettin`) there is no perturbation size: the
tangent is linear, so the growth over a cycle does not depend on the vector's length and
rounding differences between nearby trajectories (which a finite d0 amplifies, docs/analysis.md)
never enter.

The Jacobian-vector product is the complex step of the compiled maps
(:mod:`ros_fdsmc.analysis.tangent_kernels`): the state is advanced as ``x + i ε v`` with
ε = :data:`EPS`, its real part is the trajectory and its imaginary part over ε the tangent.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ros_fdsmc.analysis.benettin import BenettinResult, summarise
from ros_fdsmc.core.validate import positive, positive_int
from ros_fdsmc.errors import DataError, ParameterError

#: Complex-step size: the tangent is carried as ε times a unit vector, ε² below every rounding.
EPS = 1e-30

#: ``advance(Z, k0, n)``: advance rows Z (real or complex) in place by n steps from step k0.
Advance = Callable[[np.ndarray, int, int], None]


def tangent_benettin(
    advance: Advance,
    x0: object,
    *,
    n_steps: int,
    renorm_every: int = 1,
    transient: int = 0,
    dt: float = 1.0,
    seed: int = 0,
    align: int = 0,
    blocks: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> BenettinResult:
    """Largest Lyapunov exponent of a map from its tangent dynamics.

    Parameters
    ----------
    advance : callable
        ``advance(Z, k0, n)`` advances every row of Z (shape (s, d), float64 or complex128)
        in place by ``n`` steps, the first one being step ``k0`` (the map may depend on time);
        analytic in the state, so that the complex step gives its Jacobian.
    x0 : array_like, shape (d,) or (s, d)
        Initial states; s rows are s seeds.
    n_steps : int
        Steps averaged after the transient and the alignment (whole cycles are used).
    renorm_every : int
        Steps between renormalisations of the tangent vector (only against over- and
        underflow: the estimate does not depend on it beyond rounding).
    transient : int
        Steps the trajectories take before the tangent starts.
    dt : float
        Time per step (s): the exponent is per unit of dt.
    seed : int
        Seed of the random initial tangent directions.
    align : int
        Steps (whole cycles) over which the tangent turns into the most unstable direction; its
        growth is discarded.
    blocks : int
        Consecutive blocks per seed for the standard error
        (:attr:`~ros_fdsmc.analysis.benettin.BenettinResult.stderr`).
    progress : callable, optional
        ``progress(k, total)`` in steps, once per cycle.

    Returns
    -------
    BenettinResult
        With ``d0`` NaN (no perturbation size) and ``method`` 'tangent'.

    Raises
    ------
    DataError
        If the trajectory or the tangent becomes non-finite, or the tangent vanishes.
    """
    X = np.array(x0, dtype=float)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] < 1:
        raise DataError(f"`x0` has shape {np.shape(x0)}; expected (d,) or (s, d)")
    n_steps = positive_int("n_steps", n_steps)
    renorm_every = positive_int("renorm_every", renorm_every)
    if renorm_every > n_steps:
        raise ParameterError(
            f"`renorm_every` = {renorm_every} must not exceed `n_steps` = {n_steps}")
    for name, v in (("transient", transient), ("align", align)):
        if isinstance(v, bool) or int(v) != v or v < 0:
            raise ParameterError(f"`{name}` = {v!r} must be a whole number of steps >= 0")
    dt = positive("dt", dt)
    n_cycles = n_steps // renorm_every
    blocks = positive_int("blocks", blocks)
    if blocks > n_cycles:
        raise ParameterError(f"`blocks` = {blocks} exceeds the {n_cycles} renormalisations")
    n_align = int(align) // renorm_every
    total = int(transient) + (n_align + n_cycles) * renorm_every
    advance(X, 0, int(transient))
    if not np.all(np.isfinite(X)):
        raise DataError("the reference trajectory became non-finite in the transient")
    s, d = X.shape
    u = np.random.default_rng(seed).standard_normal((s, d))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    Z = X + 1j * (EPS * u)
    logs = np.empty((n_align + n_cycles, s))
    k = int(transient)
    for c in range(n_align + n_cycles):
        advance(Z, k, renorm_every)
        k += renorm_every
        g = np.linalg.norm(Z.imag, axis=1) / EPS
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(Z.real))):
            raise DataError(f"the trajectory or its tangent became non-finite in cycle {c}")
        if np.any(g == 0.0):
            raise DataError(f"the tangent vector vanished in cycle {c}")
        logs[c] = np.log(g)
        Z.imag /= g[:, None]
        if progress is not None:
            progress(k, total)
    return summarise(logs[n_align:], renorm_every * dt, blocks, d0=float("nan"),
                     method="tangent")
