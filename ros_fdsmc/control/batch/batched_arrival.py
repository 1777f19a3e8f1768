"""The torques over the predictor's horizon for B members, fixed or newest-arrival.

:meth:`FDSMCController._expected_torques <ros_fdsmc.control.fdsmc.FDSMCController>` for a
batch. The loop controller keeps its last ``D`` commands, finds the age ``c*`` of the command
its ``effort`` shows applied (the newest kept command equal to it, both joints; ``D + 1`` if
none) and takes the expected torques ``W[c*] @ [commands of age c*..1, effort]``
(:func:`~ros_fdsmc.control.arrival.arrival_weights`). Here every member's weights are laid out
by age — column 0 the effort, column ``a`` the command of age ``a`` — in one array per distinct
(horizon, bounds), padded with zeros to the batch's largest horizon and depth; a member with a
fixed-delay predictor of ``d`` periods gets the identity table (row ``s`` picks age ``d - s``,
its commands in flight). One gather and ``A + 1`` multiply-adds give every member's torques.
The columns the loop leaves out carry weight 0, so the sums are the loop's up to their order
(an exact copy for a fixed-delay member).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class BatchedArrivalTorques:
    """Expected torques over the horizon (see module docstring).

    The sums run by age, elementwise over the batch (no matrix product): a member's padding
    columns come after its own and add exact zeros, so its torques do not depend on the
    batch it is in (bit for bit; the atlas table does not depend on the chunking).

    Parameters
    ----------
    plans : sequence of (horizon, depth, weights or None), length B
        :func:`~ros_fdsmc.control.arrival.predictor_plan` of each member.
    """

    def __init__(self, plans: Sequence[tuple[int, int, np.ndarray | None]]) -> None:
        self.horizon = np.array([p[0] for p in plans], dtype=np.int64)
        self.kept = np.array([p[1] for p in plans], dtype=np.int64)  # D per member
        self.H = max(int(self.horizon.max()), 1)
        self.A = max(int(self.kept.max()), 1)  # ages 1..A are gathered
        C = self.A + 2  # c* = 1..D + 1
        keys: dict[tuple, int] = {}
        tables = []
        self.which = np.empty(len(plans), dtype=np.int64)
        for b, (h, D, W) in enumerate(plans):
            key = (h, D, None if W is None else id(W))
            if key not in keys:
                keys[key] = len(tables)
                tables.append(self._table(h, D, W, C))
            self.which[b] = keys[key]
        self.tables = np.stack(tables)  # (U, C, H, A + 1)
        self.ages = np.arange(1, self.A + 1)

    def _table(self, h: int, D: int, W: np.ndarray | None, C: int) -> np.ndarray:
        T = np.zeros((C, self.H, self.A + 1))
        if W is None:  # fixed delay: row s is the command of age h - s
            for s in range(h):
                T[:, s, h - s] = 1.0
            return T
        # W[c][s, i] weighs the kept command of age D - i (i < D), the effort (i = D)
        T[: D + 2, :h, 0] = W[:, :, D]
        T[: D + 2, :h, D:0:-1] = W[:, :, :D]
        return T

    def torques(self, hist: np.ndarray, k: int, effort: tuple) -> np.ndarray:
        """Torques over the horizon at sample ``k``, shape (H, 2, B) (zero past a member's).

        Parameters
        ----------
        hist : ndarray, shape (R, 2, B)
            The commands, slot ``j mod R`` = command of sample ``j`` (zeros before 0);
            ``R > A``.
        k : int
            Current sample (its command is not in ``hist`` yet).
        effort : tuple of two ndarray, shape (B,)
            The torque applied over the last period.
        """
        X = hist[(k - self.ages) % hist.shape[0]]  # (A, 2, B): ages 1..A
        e0, e1 = effort
        eq = (X[:, 0] == e0) & (X[:, 1] == e1) & (self.ages[:, None] <= self.kept)
        cstar = np.where(eq.any(axis=0), np.argmax(eq, axis=0) + 1, self.kept + 1)
        W = self.tables[self.which, cstar].transpose(2, 1, 0)  # (A + 1, H, B)
        E = W[0][:, None, :] * np.stack([e0, e1])[None]  # (H, 2, B)
        for a in range(1, self.A + 1):  # by age, elementwise: see the class docstring
            E += W[a][:, None, :] * X[a - 1][None]
        return E
