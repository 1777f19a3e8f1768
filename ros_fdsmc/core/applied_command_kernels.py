"""Compiled kernel of the classified window fit (numba): which command was applied, with the model.

:meth:`ros_fdsmc.control.applied_command.AppliedCommandEM.fit` (method and acceptance in that
module's docstring) runs here, for the loop controller and, member by member, for the batched
one, so both do the same arithmetic. The window lives in two rings: the normalised period
rows (``W`` slots) and the commands (``W + D`` slots), push ``p`` in slot ``p % size``; the
candidate of age ``j`` for period ``q`` is the command of push ``q - j`` (zero before the first:
nothing was sent). Plain sums in a fixed order, no fast-math; the 5 x 5 normal equations are
solved by their Cholesky factor (it agrees with LAPACK's solve to 2e-13 relative on the model;
an explicit inverse differed by 3e-7, measured).
"""

from __future__ import annotations

import numpy as np

from ros_fdsmc.core.kernels import _jit

__all__ = ["classified_fit"]


@_jit
def _classify(rows, cmds, n, m, D, h, p, age, cls) -> None:
    """``cls[i]`` = age of the candidate nearest ``Phi_i p`` (first minimum; a tie with
    ``age`` goes to ``age``)."""
    W, S = rows.shape[0], cmds.shape[0]
    for i in range(m):
        q = n - m + i
        s = q % W
        L0 = 0.0
        L1 = 0.0
        for c in range(5):
            L0 += rows[s, 0, c] * p[c]
            L1 += rows[s, 1, c] * p[c]
        best, e_best, e_age = 0, np.inf, np.inf
        for j in range(D + 1):
            if q - j >= 0:
                u0 = h * cmds[(q - j) % S, 0]
                u1 = h * cmds[(q - j) % S, 1]
            else:
                u0 = 0.0
                u1 = 0.0
            e = (u0 - L0) ** 2 + (u1 - L1) ** 2
            if e < e_best:
                best, e_best = j, e
            if j == age:
                e_age = e
        cls[i] = age if e_age <= e_best else best


@_jit
def _cholesky(A, Lc) -> None:
    """``A = Lc Lc^T`` (5 x 5, symmetric positive definite; lower triangle of ``Lc``)."""
    for i in range(5):
        for j in range(i + 1):
            v = A[i, j]
            for k in range(j):
                v -= Lc[i, k] * Lc[j, k]
            Lc[i, j] = np.sqrt(v) if i == j else v / Lc[j, j]
        for j in range(i + 1, 5):
            Lc[i, j] = 0.0


@_jit
def _solve(rows_f, cmds, n, m, h, g, a, Lc, lam, cls, yf, p) -> tuple[float, float]:
    """Fit ``p`` to the filtered classified torques; returns (cost, energy) in (N*m)^2."""
    S = cmds.shape[0]
    b = np.zeros(5)
    for i in range(m):
        q = n - m + i - cls[i]
        for r in range(2):
            u = h * cmds[q % S, r] if q >= 0 else 0.0
            prev = a * yf[i - 1, r] if i > 0 else 0.0
            yf[i, r] = g * u + prev
            for c in range(5):
                b[c] += rows_f[i, r, c] * yf[i, r]
    for c in range(5):  # Lc Lc^T p = b + lam
        v = b[c] + lam
        for k in range(c):
            v -= Lc[c, k] * p[k]
        p[c] = v / Lc[c, c]
    for c in range(4, -1, -1):
        v = p[c]
        for k in range(c + 1, 5):
            v -= Lc[k, c] * p[k]
        p[c] = v / Lc[c, c]
    cost = 0.0
    energy = 0.0
    for i in range(m):
        for r in range(2):
            f = 0.0
            for c in range(5):
                f += rows_f[i, r, c] * p[c]
            d = yf[i, r] - f
            cost += d * d
            energy += yf[i, r] * yf[i, r]
    return cost, energy


@_jit
def _alternate(rows, rows_f, cmds, n, m, D, h, g, a, Lc, lam, age, start, max_iter,
               cls, new, yf, p) -> tuple[float, float, int]:
    """Classify and refit from ``start`` until no class changes (``max_iter`` at most);
    ``p`` and ``cls`` hold the result. Returns (cost, energy, iterations)."""
    for c in range(5):
        p[c] = start[c]
    cost, energy, it, first = np.inf, np.inf, 0, True
    while it < max_iter:
        it += 1
        _classify(rows, cmds, n, m, D, h, p, age, new)
        if not first:
            same = True
            for i in range(m):
                if new[i] != cls[i]:
                    same = False
                    break
            if same:
                break
        first = False
        for i in range(m):
            cls[i] = new[i]
        cost, energy = _solve(rows_f, cmds, n, m, h, g, a, Lc, lam, cls, yf, p)
    return cost, energy, it


@_jit
def classified_fit(rows, cmds, n, D, h, a, start, age, ratio, exact, max_iter, p_out,
                   ages_out) -> tuple[float, float, int, bool]:
    """The window's classified fit.

    Parameters
    ----------
    rows : ndarray, shape (W, 2, 5)
        Ring of normalised period rows (N*m*s).
    cmds : ndarray, shape (W + D, 2)
        Ring of commands (N*m), the newest of each period.
    n : int
        Periods pushed so far; the window is the last ``min(n, W)``.
    D : int
        Largest candidate age (periods).
    h, a : float
        Control period (s) and filter pole.
    start : ndarray, shape (5,)
        Normalised model to start from.
    age : int
        The single dead time compared with (periods).
    ratio, exact : float
        Acceptance thresholds (module :mod:`~ros_fdsmc.control.applied_command`).
    max_iter : int
        Alternations per start.
    p_out : ndarray, shape (5,)
        Receives the fitted normalised model.
    ages_out : ndarray, shape (D + 1,)
        Receives the share of the window's periods in each age.

    Returns
    -------
    cost, cost_fixed : float
        Residual sums of squares (N*m)^2 of the fit and of the single dead time.
    iterations : int
    accepted : bool
    """
    W = rows.shape[0]
    m = min(n, W)
    g = (1.0 - a) / h
    rows_f = np.empty((m, 2, 5))
    for i in range(m):
        s = (n - m + i) % W
        for r in range(2):
            for c in range(5):
                prev = a * rows_f[i - 1, r, c] if i > 0 else 0.0
                rows_f[i, r, c] = g * rows[s, r, c] + prev
    A = np.zeros((5, 5))
    for i in range(m):
        for r in range(2):
            for c in range(5):
                for k in range(5):
                    A[c, k] += rows_f[i, r, c] * rows_f[i, r, k]
    tr = 0.0
    for c in range(5):
        tr += A[c, c]
    lam = 1e-9 * tr + 1e-12  # a vanishing pull to the nominal (at rest)
    for c in range(5):
        A[c, c] += lam
    Lc = np.empty((5, 5))
    _cholesky(A, Lc)
    cls = np.full(m, age, dtype=np.int64)
    new = np.empty(m, dtype=np.int64)
    yf = np.empty((m, 2))
    p_fixed = np.empty(5)
    cost_fixed, _ = _solve(rows_f, cmds, n, m, h, g, a, Lc, lam, cls, yf, p_fixed)
    cost, energy, it = _alternate(rows, rows_f, cmds, n, m, D, h, g, a, Lc, lam, age, start,
                                  max_iter, cls, new, yf, p_out)
    good = cost < ratio * cost_fixed or cost < exact * energy
    if not good:  # from the window's own single-dead-time fit instead
        cls2 = np.empty(m, dtype=np.int64)
        p2 = np.empty(5)
        cost2, energy2, it2 = _alternate(rows, rows_f, cmds, n, m, D, h, g, a, Lc, lam, age,
                                         p_fixed, max_iter, cls2, new, yf, p2)
        if cost2 < cost:
            cost = cost2
            good = cost2 < ratio * cost_fixed or cost2 < exact * energy2
            for c in range(5):
                p_out[c] = p2[c]
            for i in range(m):
                cls[i] = cls2[i]
        it += it2
    for j in range(D + 1):
        ages_out[j] = 0.0
    for i in range(m):
        ages_out[cls[i]] += 1.0
    for j in range(D + 1):
        ages_out[j] /= m
    return cost, cost_fixed, it, good
