"""The slaves' delay lines of a batch: fixed dead times and uncertain delays (newest arrival).

Member ``b`` applies at sample ``k`` the command ``j_b[k]`` (zero torque while ``j_b[k] < 0``):

* fixed model (``DelayModel.is_fixed``, or the actuator placement): ``j_b[k] = k - d_b``;
* uncertain model (``uniform``/``trace`` or losses): the newest command arrived,
  :func:`~ros_fdsmc.core.delay_model.applied_indices` over the delays and losses that
  :meth:`DelayModel.realize` draws for the member's seed — the rule and the randomness of the
  loop reference's :class:`~ros_fdsmc.core.delay_model.ArrivalLine` (tests/core check that
  both rules agree), so member ``b`` sees the torques of the loop run with the same model.

The commands are kept in one ring of ``R`` slots, ``R`` = 1 + the largest age of an applied
command in the batch (``d_max`` plus the longest run of losses); the applied indices of the
uncertain members are tabulated once, ``4 (n + 1)`` bytes per such member.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ros_fdsmc.core.delay_model import DelayModel, applied_indices
from ros_fdsmc.core.kernels import delay_apply


class BatchedSlaveLine:
    """Delay lines of B slaves (see module docstring).

    Parameters
    ----------
    models : sequence of DelayModel or None, length B
        Each member's model; ``None`` (or a fixed lossless one) = the fixed dead time.
    delay_steps : array_like of int, shape (B,)
        Each member's fixed dead time (periods), used where its model is fixed.
    n : int
        Last sample index of the run.
    """

    def __init__(self, models: Sequence[DelayModel | None], delay_steps, n: int) -> None:
        d = np.asarray(delay_steps, dtype=np.int64)
        self.B = B = d.size
        self.d = d
        self.cols = np.arange(B)
        self.uncertain = np.array([m is not None and not m.is_fixed for m in models], dtype=bool)
        self.ui = np.flatnonzero(self.uncertain)
        self.ucol = np.full(B, -1, dtype=np.int64)  # column in the table, -1: fixed
        self.ucol[self.ui] = np.arange(self.ui.size)
        self.table = np.empty((n + 1, self.ui.size), dtype=np.int32)
        age = int(d[~self.uncertain].max()) if (~self.uncertain).any() else 0
        k = np.arange(n + 1)
        for c, b in enumerate(self.ui):
            j = applied_indices(*models[b].realize(n), n)
            self.table[:, c] = j
            if (j >= 0).any():
                age = max(age, int((k - j)[j >= 0].max()))
        self.depth = age + 1
        self.ring = np.zeros((self.depth, 2, B))

    def apply(self, k: int, u: np.ndarray, alive: np.ndarray, applied: np.ndarray,
              tv: np.ndarray) -> None:
        """Store the commands ``u`` (N*m, (2, B); zero for a member not ``alive``) of sample
        ``k``; overwrite ``applied`` (2, B) with the torques applied at ``k`` and add their
        change to ``tv`` (from the second sample on): :func:`~ros_fdsmc.core.kernels.delay_apply`.
        """
        delay_apply(k, u, alive, self.ring, self.d, self.ucol, self.table[k], applied, tv, k > 0)
