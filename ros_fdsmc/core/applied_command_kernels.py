"""Compiled batch kernels of the adaptive FDSMC's ``arrival='classify'`` (numba): the
window's fit of the model together with which command was applied in each period, and the
predictor over the expected torques of an age histogram.

:class:`ros_fdsmc.control.batch.batched_afdsmc.BatchedAFDSMC` runs these for B members; they
are :class:`ros_fdsmc.control.applied_command.AppliedCommandEM` (``fit``),
:meth:`AFDSMCController._set_weights <ros_fdsmc.control.afdsmc.AFDSMCController>` with
:func:`~ros_fdsmc.control.dead_time_id.torque_weights`, and ``_predict_slave`` with
``_rk2_flight``, member by member in the same order of operations, without fast-math or fused
multiply-adds. The filters are :func:`scipy.signal.lfilter`'s recursion (``y = a y_prev + g
x``, bit for bit); the loop's small products (``Rf^T Rf``, ``Rf^T y``, ``Rf p``, the expected
torques ``W @ sent``) run in BLAS and its solve in LAPACK, here they are plain sums and one LU
factorisation with partial pivoting, so a member differs from the loop by rounding.

Cost: the classification is ``(D + 1)`` candidates per period and alternation; the
candidates' errors are computed into a work row (a loop the compiler vectorises) and then
scanned for the first minimum (``np.argmin``'s tie rule: at rest every candidate is the same
command, and the loop classifies such periods to age 0).
"""

from __future__ import annotations

import math

import numpy as np

from ros_fdsmc.core.kernels import _acc, _jit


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
def classified_fit(stage_rows: np.ndarray, stage_cmds: np.ndarray, rows: np.ndarray,
                   cmds: np.ndarray, n: int, depth: np.ndarray, h: float, a: float,
                   start: np.ndarray, fixed: np.ndarray, ratio: float, exact: float,
                   max_iter: int, params: np.ndarray, ages: np.ndarray,
                   accepted: np.ndarray) -> None:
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
        Periods pushed so far (> 0, a multiple of ``E``).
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
        Written; ``False`` without a fit (a member whose estimate or window is not finite:
        the loop's fit is then NaN and never accepted).
    """
    B, W = rows.shape[0], rows.shape[1]
    C, E = cmds.shape[1], stage_rows.shape[0]
    for b in range(B):
        for j in range(max(n - E, 0), n):
            sl, sc, se = j % W, j % C, j % E
            for c in range(10):
                rows[b, sl, c] = stage_rows[se, b, c]
            cmds[b, sc, 0] = stage_cmds[se, b, 0]
            cmds[b, sc, 1] = stage_cmds[se, b, 1]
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
    e = np.empty(Dmax + 1)
    for b in range(B):
        accepted[b] = False
        D = depth[b]
        ok = True
        for j in range(5):
            if not math.isfinite(start[j, b]):
                ok = False
        if not ok:
            continue
        # the window oldest first: push n - m + i; candidate of age j: push n - m + i - j
        for c in range(10):
            z[c] = 0.0
        for c in range(15):
            acc[c] = 0.0
        for i in range(m):  # the filtered rows, and A = Rf^T Rf over them in order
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
        for t in range(m + Dmax):  # period i's candidate of age j: t = m - 1 - i + j
            push = n - 1 - t
            if push < 0:
                hu[0, t] = 0.0
                hu[1, t] = 0.0
            else:
                sl = push % C
                hu[0, t] = h * cmds[b, sl, 0]
                hu[1, t] = h * cmds[b, sl, 1]
        fin = True  # every candidate finite: the classification's fast path
        for t in range(m + Dmax):
            if not (math.isfinite(hu[0, t]) and math.isfinite(hu[1, t])):
                fin = False
        tr = 0.0
        t = 0
        for i in range(5):
            for j in range(i, 5):
                A[i, j] = acc[t]
                A[j, i] = acc[t]
                t += 1
            tr = tr + A[i, i]
        if not math.isfinite(tr):
            continue
        lam = 1e-9 * tr + 1e-12
        for i in range(5):
            A[i, i] = A[i, i] + lam
        _lu(A, piv)
        for j in range(5):
            p[j] = start[j, b]
        it = 0
        have = False
        cost = np.inf
        energy = np.inf
        while it < max_iter:
            it += 1
            changed = not have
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
                new[i] = best
                if have and best != cls[i]:
                    changed = True
            if not changed:
                break
            for i in range(m):
                cls[i] = new[i]
            have = True
            cost, energy = _solve_classes(Rf, m, hu, cls, g, a, lam, A, piv, p, yf)
        for j in range(Dmax + 1):
            ages[b, j] = 0.0
        cnt = np.zeros(D + 1, dtype=np.int64)
        for i in range(m):
            cnt[cls[i]] += 1
        for j in range(D + 1):
            ages[b, j] = cnt[j] / m
        for j in range(5):
            params[j, b] = p[j]
        if cost < exact * energy:  # exact: accepted whatever the single dead time's cost
            accepted[b] = True
            continue
        for i in range(m):
            fix[i] = fixed[b]
        cost_fixed, _ = _solve_classes(Rf, m, hu, fix, g, a, lam, A, piv, p, yf)
        accepted[b] = cost < ratio * cost_fixed


@_jit
def age_weights(use: np.ndarray, ages: np.ndarray, fixed: np.ndarray, horizon: np.ndarray,
                w0: np.ndarray, aw: np.ndarray, top: np.ndarray, todo: np.ndarray) -> None:
    """``_set_weights`` of the members ``todo``: the horizon ``floor(mean age + 1e-9)`` and
    the weights of :func:`~ros_fdsmc.control.dead_time_id.torque_weights`, of the fit's
    ``ages`` (B, D + 1) where ``use``, else of the single dead time ``fixed``.

    ``w0[s, b]`` (H, B) weighs the newest command ``u[k - 1]`` at prediction step ``s``: the
    ages ``<= s + 1``, summed in ascending order; ``aw[d, b]`` (D + 1, B) is the weight of age
    ``d``, which weighs ``u[k + s - d]`` at the steps ``s < d - 1`` (torque_weights' column
    ``d - s - 1``, one age each); ``top[b]`` the largest age of weight > 0.
    """
    H, B = w0.shape
    for b in range(B):
        if not todo[b]:
            continue
        for d in range(aw.shape[0]):
            aw[d, b] = 0.0
        if use[b]:
            mean = 0.0
            for d in range(ages.shape[1]):
                aw[d, b] = ages[b, d]
                mean = mean + d * ages[b, d]
            hb = int(math.floor(mean + 1e-9))
        else:
            aw[fixed[b], b] = 1.0
            hb = fixed[b]
        tb = 0
        for d in range(aw.shape[0]):
            if aw[d, b] != 0.0:
                tb = d
        top[b] = tb
        horizon[b] = hb
        for st in range(min(hb, H)):
            acc = 0.0
            for d in range(min(st + 2, aw.shape[0])):
                if aw[d, b] != 0.0:
                    acc = acc + aw[d, b]
            w0[st, b] = acc


@_jit
def flight_rk2_weighted(s: np.ndarray, a_s: np.ndarray, hist: np.ndarray, k: int,
                        horizon: np.ndarray, w0: np.ndarray, aw: np.ndarray, top: np.ndarray,
                        h: float, coeffs: np.ndarray, dist: np.ndarray,
                        out: np.ndarray) -> None:
    """:func:`ros_fdsmc.core.afdsmc_kernels.flight_rk2` over the expected torques of each
    member's weights (:func:`age_weights`; the loop's ``self._tw @ np.array(sent)``), the
    acceleration at the end under the last of them; a member with horizon 0 keeps its
    measurement. Arguments as there, the horizons ``horizon`` (B,) and the weights."""
    R, B = hist.shape[0], s.shape[1]
    h2 = 0.5 * h
    x0, x1, u, v = s[0].copy(), s[1].copy(), s[2].copy(), s[3].copy()
    dmax = 0
    for b in range(B):
        dmax = max(dmax, horizon[b])
    # the expected torques first, member next to member (a loop the compiler vectorises):
    # each step's sum is the newest command's weight, then the older ages in ascending
    # order (an age of weight 0 adds an exact 0), then the periods as in flight_rk2
    T = np.empty((max(dmax, 1), 2, B))
    dtop = 0
    for b in range(B):
        dtop = max(dtop, top[b])
    r1 = (k - 1) % R
    for i in range(dmax):
        for b in range(B):
            T[i, 0, b] = w0[i, b] * hist[r1, 0, b]
            T[i, 1, b] = w0[i, b] * hist[r1, 1, b]
        for d in range(i + 2, dtop + 1):
            r = (k + i - d) % R
            for b in range(B):
                T[i, 0, b] = T[i, 0, b] + aw[d, b] * hist[r, 0, b]
                T[i, 1, b] = T[i, 1, b] + aw[d, b] * hist[r, 1, b]
    for i in range(dmax):
        for b in range(B):
            if i >= horizon[b]:
                continue
            e1, e2 = T[i, 0, b], T[i, 1, b]
            J1, J2, beta, D1, D2 = (coeffs[0, b], coeffs[1, b], coeffs[2, b], coeffs[3, b],
                                    coeffs[4, b])
            JJ = J1 + J2
            t1, t2 = e1 + dist[0, b], e2 + dist[1, b]
            ub, vb, xb = u[b], v[b], x1[b]
            c, sn = math.cos(xb), math.sin(xb)
            M11, M12 = JJ + 2.0 * beta * c, J2 + beta * c
            q1 = t1 + beta * (2.0 * ub * vb + vb * vb) * sn - D1 * ub
            q2 = t2 - beta * ub * ub * sn - D2 * vb
            det = M11 * J2 - M12 * M12
            bm = xb + h2 * vb
            um = ub + h2 * (J2 * q1 - M12 * q2) / det
            vm = vb + h2 * (M11 * q2 - M12 * q1) / det
            c, sn = math.cos(bm), math.sin(bm)
            M11, M12 = JJ + 2.0 * beta * c, J2 + beta * c
            q1 = t1 + beta * (2.0 * um * vm + vm * vm) * sn - D1 * um
            q2 = t2 - beta * um * um * sn - D2 * vm
            det = M11 * J2 - M12 * M12
            x0[b], x1[b] = x0[b] + h * um, xb + h * vm
            u[b], v[b] = ub + h * (J2 * q1 - M12 * q2) / det, vb + h * (M11 * q2 - M12 * q1) / det
    for b in range(B):
        if horizon[b] <= 0:
            for i in range(4):
                out[i, b] = s[i, b]
            out[4, b], out[5, b] = a_s[0, b], a_s[1, b]
            continue
        last = horizon[b] - 1
        a1, a2 = _acc(x1[b], u[b], v[b], T[last, 0, b] + dist[0, b],
                      T[last, 1, b] + dist[1, b],
                      coeffs[0, b], coeffs[1, b], coeffs[2, b], coeffs[3, b], coeffs[4, b])
        out[0, b], out[1, b], out[2, b], out[3, b] = x0[b], x1[b], u[b], v[b]
        out[4, b], out[5, b] = a1, a2
