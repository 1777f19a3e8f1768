"""Nearest neighbours outside a Theiler window, with a k-d tree (never an O(N²) scan)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ros_fdsmc.errors import DataError

#: Largest number of (row, neighbour) pairs held at once; bounds memory to ~0.3 GB.
_MAX_PAIRS = 20_000_000
#: First number of neighbours asked for; most points of a chaotic series need no more.
_K_START = 8


def nearest_outside_window(
    points: np.ndarray,
    min_tsep: int,
    *,
    query: np.ndarray | None = None,
    workers: int = -1,
) -> tuple[np.ndarray, np.ndarray]:
    """For each query row, the nearest row of ``points`` more than ``min_tsep`` indices away.

    Parameters
    ----------
    points : ndarray, shape (M, m)
        Embedded points in time order; row index = time index.
    min_tsep : int
        Theiler window (samples): a neighbour j of i must satisfy ``|i - j| > min_tsep``.
    query : ndarray of int, shape (q,), optional
        Rows to find neighbours for (default: all).
    workers : int
        Threads for :meth:`scipy.spatial.cKDTree.query` (-1: all cores).

    Returns
    -------
    index : ndarray of int, shape (q,)
        Neighbour row, or -1 where none exists (only if the series is shorter than the window).
    distance : ndarray, shape (q,)
        Euclidean distance to it (``inf`` where none).

    Notes
    -----
    The tree is asked for k = 8 neighbours; rows whose k neighbours all lie inside the window
    are asked again with k four times larger, until k reaches ``2 min_tsep + 2`` (which always
    holds a point outside the window) or M. Exact, and cheap when few rows need a large k.
    """
    M = points.shape[0]
    rows = np.arange(M) if query is None else np.asarray(query, dtype=np.intp)
    if M < 2:
        raise DataError(f"{M} embedded point(s): at least 2 are needed for neighbours")
    tree = cKDTree(points)
    index = np.full(rows.shape, -1, dtype=np.intp)
    distance = np.full(rows.shape, np.inf)
    pending = np.arange(rows.shape[0])
    k_cap = min(2 * int(min_tsep) + 2, M)
    k = min(_K_START, k_cap)
    while pending.size:
        chunk = max(1, _MAX_PAIRS // k)
        unresolved = []
        for c0 in range(0, pending.size, chunk):
            sel = pending[c0 : c0 + chunk]
            r = rows[sel]
            d, j = tree.query(points[r], k=k, workers=workers)
            d = d.reshape(r.size, k)
            j = j.reshape(r.size, k)
            valid = (np.abs(j - r[:, None]) > min_tsep) & (j < M)
            has = valid.any(axis=1)
            first = np.argmax(valid, axis=1)
            hit = np.flatnonzero(has)
            index[sel[hit]] = j[hit, first[hit]]
            distance[sel[hit]] = d[hit, first[hit]]
            unresolved.append(sel[~has])
        pending = np.concatenate(unresolved)
        if k >= k_cap:
            break
        k = min(4 * k, k_cap)
    return index, distance
