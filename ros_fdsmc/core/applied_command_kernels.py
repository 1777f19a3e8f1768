"""Compiled batch kernels of the adaptive FDSMC's ``arrival='classify'`` (numba): the
window's fit of the model together with which command was applied in each period.

:class:`ros_fdsmc.control.batch.batched_afdsmc.BatchedAFDSMC` runs these for B members; they
are :class:`ros_fdsmc.control.applied_command.AppliedCommandEM` (``push``, ``fit``) member by
member in the same order of operations, without fast-math or fused multiply-adds. The
filters are :func:`scipy.signal.lfilter`'s recursion (``y = a y_prev + g x``, bit for bit);
the loop's small products (``Rf^T Rf``, ``Rf^T y``, ``Rf p``) run in BLAS and its solve in
LAPACK, here they are plain sums and one LU factorisation with partial pivoting, so a member
differs from the loop by rounding. The predictor over the fit's ages is
:mod:`ros_fdsmc.core.age_flight_kernels`.

Cost: the classification is ``D + 1`` candidates per period and alternation, scanned for
the first minimum (``np.argmin``'s tie rule, kept: at rest every candidate is the same
command, and the loop classifies such periods to age 0); the single dead time's cost is only
computed when the fit is not exact (the acceptance needs it only then).
"""

from __future__ import annotations

import math

import numpy as np

from ros_fdsmc.core.kernels import _jit


@_jit
def _lu(A: np.ndarray, piv: np.ndarray) -> None:
    """In-place LU factorisation of the 5 x 5 ``A`` with partial pivoting (rows swapped
    as recorded in ``piv``)."""
    n = A.shape[0]
    for c in range(n):
        p, big = c, abs(A[c, c])
        for r in range(c + 1, n):
            if abs(A[r, c]) > big:
                p, big = r, abs(A[r, c])
        piv[c] = p
        if p != c:
            for j in range(n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
        d = A[c, c]
        for r in range(c + 1, n):
            f = A[r, c] / d
            A[r, c] = f
            for j in range(c + 1, n):
                A[r, j] = A[r, j] - f * A[c, j]


@_jit
def _lu_solve(LU: np.ndarray, piv: np.ndarray, x: np.ndarray) -> None:
    """``x = A^-1 x`` from :func:`_lu`'s factors (in place)."""
    n = LU.shape[0]
    for c in range(n):
        p = piv[c]
        if p != c:
            x[c], x[p] = x[p], x[c]
    for i in range(n):
        s = x[i]
        for j in range(i):
            s = s - LU[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s = s - LU[i, j] * x[j]
        x[i] = s / LU[i, i]


@_jit
def _solve_classes(Rf, m, hu, cls, g, a, lam, LU, piv, p, yf):
    """The loop's ``solve(cls)``: filtered classified torques ``yf`` (2m), ``p`` (5) from
    ``A p = Rf^T yf + lam``; returns ``(cost, energy)``. ``hu[c, m - 1 - i + j]`` is joint
    ``c``'s candidate of age ``j`` for window period ``i``. Each sum runs over the rows in
    order, the five of ``Rf^T yf`` side by side in one pass."""
    y0 = 0.0
    y1 = 0.0
    s0 = s1 = s2 = s3 = s4 = 0.0
    energy = 0.0
    for i in range(m):
        q = m - 1 - i + cls[i]
        y0 = a * y0 + g * hu[0, q]
        y1 = a * y1 + g * hu[1, q]
        yf[2 * i] = y0
        yf[2 * i + 1] = y1
        r = 2 * i
        s0 = s0 + Rf[r, 0] * y0
        s1 = s1 + Rf[r, 1] * y0
        s2 = s2 + Rf[r, 2] * y0
        s3 = s3 + Rf[r, 3] * y0
        s4 = s4 + Rf[r, 4] * y0
        energy = energy + y0 * y0
        r += 1
        s0 = s0 + Rf[r, 0] * y1
        s1 = s1 + Rf[r, 1] * y1
        s2 = s2 + Rf[r, 2] * y1
        s3 = s3 + Rf[r, 3] * y1
        s4 = s4 + Rf[r, 4] * y1
        energy = energy + y1 * y1
    p[0], p[1], p[2], p[3], p[4] = s0 + lam, s1 + lam, s2 + lam, s3 + lam, s4 + lam
    _lu_solve(LU, piv, p)
    p0, p1, p2, p3, p4 = p[0], p[1], p[2], p[3], p[4]
    cost = 0.0
    for r in range(2 * m):
        e = yf[r] - ((((Rf[r, 0] * p0 + Rf[r, 1] * p1) + Rf[r, 2] * p2) + Rf[r, 3] * p3)
                     + Rf[r, 4] * p4)
        cost = cost + e * e
    return cost, energy


@_jit
def _nearest(hu: np.ndarray, o: int, D: int, L0: float, L1: float) -> int:
    """``np.argmin`` over ``j = 0 .. D`` of ``(hu[0, o + j] - L0)^2 + (hu[1, o + j] -
    L1)^2`` (the first minimum; no NaN, ``D >= 3``): four interleaved scans, each keeping its
    first minimum, then the least value of the four (on a tie the least index). The scans
    are independent chains, so the CPU overlaps them (measured: 53 ns a period at D = 50,
    against 56 for one scan and 71 for the errors into a row then its least bit pattern)."""
    d0, d1 = hu[0, o] - L0, hu[1, o] - L1
    b0, i0 = d0 * d0 + d1 * d1, 0
    d0, d1 = hu[0, o + 1] - L0, hu[1, o + 1] - L1
    b1, i1 = d0 * d0 + d1 * d1, 1
    d0, d1 = hu[0, o + 2] - L0, hu[1, o + 2] - L1
    b2, i2 = d0 * d0 + d1 * d1, 2
    d0, d1 = hu[0, o + 3] - L0, hu[1, o + 3] - L1
    b3, i3 = d0 * d0 + d1 * d1, 3
    j = 4
    while j + 3 <= D:
        d0, d1 = hu[0, o + j] - L0, hu[1, o + j] - L1
        e = d0 * d0 + d1 * d1
        if e < b0:
            b0, i0 = e, j
        d0, d1 = hu[0, o + j + 1] - L0, hu[1, o + j + 1] - L1
        e = d0 * d0 + d1 * d1
        if e < b1:
            b1, i1 = e, j + 1
        d0, d1 = hu[0, o + j + 2] - L0, hu[1, o + j + 2] - L1
        e = d0 * d0 + d1 * d1
        if e < b2:
            b2, i2 = e, j + 2
        d0, d1 = hu[0, o + j + 3] - L0, hu[1, o + j + 3] - L1
        e = d0 * d0 + d1 * d1
        if e < b3:
            b3, i3 = e, j + 3
        j += 4
    while j <= D:  # the tail: larger indices than any of scan 0's so far
        d0, d1 = hu[0, o + j] - L0, hu[1, o + j] - L1
        e = d0 * d0 + d1 * d1
        if e < b0:
            b0, i0 = e, j
        j += 1
    if b1 < b0 or (b1 == b0 and i1 < i0):
        b0, i0 = b1, i1
    if b2 < b0 or (b2 == b0 and i2 < i0):
        b0, i0 = b2, i2
    if b3 < b0 or (b3 == b0 and i3 < i0):
        b0, i0 = b3, i3
    return i0


@_jit
def _window_in(stage_rows, stage_cmds, rows, cmds, n):
    """``AppliedCommandEM.push`` of the staged pushes ``n - E .. n - 1`` (see
    :func:`classified_fit`)."""
    B, W = rows.shape[0], rows.shape[1]
    C, E = cmds.shape[1], stage_rows.shape[0]
    for b in range(B):
        for j in range(max(n - E, 0), n):
            sl, sc, se = j % W, j % C, j % E
            for c in range(10):
                rows[b, sl, c] = stage_rows[se, b, c]
            cmds[b, sc, 0] = stage_cmds[se, b, 0]
            cmds[b, sc, 1] = stage_cmds[se, b, 1]


@_jit
def _filtered_rows(rows, b, n, m, a, g, Rf, z, acc):
    """Member ``b``'s window (oldest first: push ``n - m + i``) filtered from rest into
    ``Rf`` (2m, 5), and the 15 sums of ``Rf^T Rf`` (upper triangle by rows) into ``acc``,
    each over the rows in order."""
    W = rows.shape[1]
    for c in range(10):
        z[c] = 0.0
    for c in range(15):
        acc[c] = 0.0
    for i in range(m):
        sl = (n - m + i) % W
        for c in range(10):
            z[c] = a * z[c] + g * rows[b, sl, c]
        for c in range(5):
            Rf[2 * i, c] = z[c]
            Rf[2 * i + 1, c] = z[5 + c]
        for r in range(2):
            o = 5 * r
            t = 0
            for u in range(5):
                zu = z[o + u]
                for v in range(u, 5):
                    acc[t] = acc[t] + zu * z[o + v]
                    t += 1


@_jit
def _candidates(cmds, b, n, m, h, hu):
    """Member ``b``'s candidates ``h u``, newest first (``hu[:, t]`` = push ``n - 1 - t``,
    zero before the first; period ``i``'s candidate of age ``j`` is ``t = m - 1 - i + j``);
    returns whether all are finite."""
    C = cmds.shape[1]
    fin = True
    for t in range(hu.shape[1]):
        push = n - 1 - t
        if push < 0:
            hu[0, t] = 0.0
            hu[1, t] = 0.0
        else:
            sl = push % C
            hu[0, t] = h * cmds[b, sl, 0]
            hu[1, t] = h * cmds[b, sl, 1]
        fin = fin and math.isfinite(hu[0, t]) and math.isfinite(hu[1, t])
    return fin


@_jit
def _classify(rows, b, n, m, hu, D, fin, p, new, cls, e, age):
    """Each window period to its nearest candidate under ``p`` into ``new`` (a tie with the
    single dead time ``age`` goes to ``age``: equal commands, before the first was sent or a
    torque held); returns whether any differs from ``cls``."""
    W = rows.shape[1]
    changed = False
    for i in range(m):
        sl = (n - m + i) % W
        L0 = rows[b, sl, 0] * p[0]
        L1 = rows[b, sl, 5] * p[0]
        for c in range(1, 5):
            L0 = L0 + rows[b, sl, c] * p[c]
            L1 = L1 + rows[b, sl, 5 + c] * p[c]
        o = m - 1 - i
        if fin and D >= 3 and math.isfinite(L0) and math.isfinite(L1):
            best = _nearest(hu, o, D, L0, L1)
        else:  # np.argmin with NaN: the first NaN
            for j in range(D + 1):
                d0 = hu[0, o + j] - L0
                d1 = hu[1, o + j] - L1
                e[j] = d0 * d0 + d1 * d1
            best = 0
            eb = e[0]
            for j in range(1, D + 1):
                if eb != eb:
                    break
                if e[j] < eb or e[j] != e[j]:
                    best, eb = j, e[j]
        if best != age:
            d0, d1 = hu[0, o + best] - L0, hu[1, o + best] - L1
            eb = d0 * d0 + d1 * d1
            d0, d1 = hu[0, o + age] - L0, hu[1, o + age] - L1
            if d0 * d0 + d1 * d1 <= eb:
                best = age
        new[i] = best
        changed = changed or best != cls[i]
    return changed


@_jit
def _alternate(rows, b, n, m, hu, D, fin, age, Rf, g, a, lam, LU, piv, max_iter, p, new, cls,
               e, yf) -> tuple[float, float]:
    """Classify and refit from ``p`` until no class changes (``max_iter`` at most); ``p`` and
    ``cls`` hold the result. Returns ``(cost, energy)``."""
    it = 0
    have = False
    cost = np.inf
    energy = np.inf
    while it < max_iter:
        it += 1
        changed = _classify(rows, b, n, m, hu, D, fin, p, new, cls, e, age) or not have
        if not changed:
            break
        for i in range(m):
            cls[i] = new[i]
        have = True
        cost, energy = _solve_classes(Rf, m, hu, cls, g, a, lam, LU, piv, p, yf)
    return cost, energy


@_jit
def classified_fit(stage_rows: np.ndarray, stage_cmds: np.ndarray, rows: np.ndarray,
                   cmds: np.ndarray, n: int, depth: np.ndarray, h: float, a: float,
                   start: np.ndarray, fixed: np.ndarray, ratio: float, exact: float,
                   max_iter: int, params: np.ndarray, ages: np.ndarray,
                   accepted: np.ndarray, costs: np.ndarray) -> None:
    """``AppliedCommandEM.push`` of the periods since the last fit, then its ``fit``, of B
    members over their windows.

    Parameters
    ----------
    stage_rows : ndarray, shape (E, B, 10)
        The last ``E`` pushes' rows (push ``j`` in slot ``j % E``; written by
        :func:`~ros_fdsmc.core.afdsmc_kernels.regressor_filter` a sample at a time, member
        next to member, and moved into ``rows`` here: a member's window is then contiguous).
    stage_cmds : ndarray, shape (E, B, 2)
        Their commands likewise.
    rows : ndarray, shape (B, W, 10)
        Period regressor rows (physical: ``r * nominal``, joint 1 then 2), push ``j`` in slot
        ``j % W``; the pushes ``n - E .. n - 1`` are added.
    cmds : ndarray, shape (B, C, 2)
        The newest command of each pushed period (N*m), push ``j`` in slot ``j % C``,
        ``C >= W + max(depth)``; likewise.
    n : int
        Periods pushed so far (> 0, a multiple of ``E``; ``E = 0``: nothing staged, the loop
        controller pushes into the rings itself).
    depth : ndarray of int64, shape (B,)
        Largest candidate age ``D`` per member.
    h, a : float
        Control period (s) and filter pole.
    start : ndarray, shape (5, B)
        Each member's normalised estimate, the alternation's start.
    fixed : ndarray of int64, shape (B,)
        The single dead time each fit is compared with.
    ratio, exact : float
        Acceptance: ``cost < ratio cost_fixed`` or ``cost < exact energy``.
    max_iter : int
        Alternations at most.
    params : ndarray, shape (5, B)
        The fits' normalised parameters (written for every member fitted).
    ages : ndarray, shape (B, max(depth) + 1)
        The fits' age histograms (written likewise).
    accepted : ndarray of bool, shape (B,)
        Written; ``False`` without a fit (a member whose window is not finite: the loop's
        fit is then NaN and never accepted).
    costs : ndarray, shape (B, 2)
        The fit's residual sum of squares and the single dead time's ((N*m)^2), written
        likewise.
    """
    B, W = rows.shape[0], rows.shape[1]
    _window_in(stage_rows, stage_cmds, rows, cmds, n)
    m = min(n, W)
    Dmax = ages.shape[1] - 1
    g = (1.0 - a) / h
    Rf = np.empty((2 * m, 5))
    hu = np.empty((2, m + Dmax))  # newest first: hu[:, t] = h u[push n - 1 - t]
    z = np.empty(10)
    acc = np.empty(15)
    yf = np.empty(2 * m)
    cls = np.empty(m, dtype=np.int64)
    new = np.empty(m, dtype=np.int64)
    fix = np.empty(m, dtype=np.int64)
    A = np.empty((5, 5))
    piv = np.empty(5, dtype=np.int64)
    p = np.empty(5)
    pf = np.empty(5)
    p2 = np.empty(5)
    cls2 = np.empty(m, dtype=np.int64)
    e = np.empty(Dmax + 1)
    for b in range(B):
        accepted[b] = False
        D = depth[b]
        _filtered_rows(rows, b, n, m, a, g, Rf, z, acc)
        fin = _candidates(cmds, b, n, m, h, hu)
        tr = 0.0
        t = 0
        for i in range(5):
            for j in range(i, 5):
                A[i, j] = acc[t]
                A[j, i] = acc[t]
                t += 1
            tr = tr + A[i, i]
        if not math.isfinite(tr):
            costs[b, 0] = costs[b, 1] = np.nan
            continue
        lam = 1e-9 * tr + 1e-12
        for i in range(5):
            A[i, i] = A[i, i] + lam
        _lu(A, piv)
        for j in range(5):
            p[j] = start[j, b]
        age = fixed[b]
        cost, energy = _alternate(rows, b, n, m, hu, D, fin, age, Rf, g, a, lam, A, piv,
                                  max_iter, p, new, cls, e, yf)
        for i in range(m):
            fix[i] = age
        cost_fixed, _ = _solve_classes(Rf, m, hu, fix, g, a, lam, A, piv, pf, yf)
        # exact, or at most half as bad as the single dead time
        good = cost < exact * energy or cost < ratio * cost_fixed
        if not good:  # again from the window's own single-dead-time fit
            for j in range(5):
                p2[j] = pf[j]
            cost2, energy2 = _alternate(rows, b, n, m, hu, D, fin, age, Rf, g, a, lam, A, piv,
                                        max_iter, p2, new, cls2, e, yf)
            if cost2 < cost:
                cost = cost2
                good = cost2 < ratio * cost_fixed or cost2 < exact * energy2
                for j in range(5):
                    p[j] = p2[j]
                for i in range(m):
                    cls[i] = cls2[i]
        cnt = np.zeros(Dmax + 1, dtype=np.int64)
        for i in range(m):
            cnt[cls[i]] += 1
        for j in range(Dmax + 1):
            ages[b, j] = cnt[j] / m
        for j in range(5):
            params[j, b] = p[j]
        costs[b, 0] = cost
        costs[b, 1] = cost_fixed
        accepted[b] = good
