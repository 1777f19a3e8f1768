"""A streaming differintegral that keeps its input history, so its order can change.

:class:`HistoryOperator` behaves exactly as :class:`~ros_fdsmc.fractional.StreamingDifferintegral`
(it delegates every sample to one) and also stores every sample it accepted. :meth:`with_order`
returns the operator of another order over the *same memory*: a fresh operator of order ``q``
fed the whole stored history, i.e. exactly the operator that would have run from its first
sample with order ``q`` on the same inputs. That is what a live change of the FDSMC's fractional
order ``lam`` means (docs/protocol.md, *Live tuning*). Cost: 8 bytes per channel and sample
(e.g. 4 channels over 600 s at 1 kHz: 19 MB), and one replay of the history per change.
"""

from __future__ import annotations

import numpy as np

from ros_fdsmc.fractional.streaming import StreamingDifferintegral


class HistoryOperator:
    """``D^q`` of a sampled signal, one sample at a time, with its input history kept.

    Parameters
    ----------
    q : float
        Order (as :class:`StreamingDifferintegral`).
    dt : float
        Sample period (s).
    channels : int
        Number of channels.
    **kw
        ``kind``, ``method``, ... of :class:`StreamingDifferintegral`.
    """

    def __init__(self, q: float, dt: float, *, channels: int = 1, **kw) -> None:
        self._kw = dict(kw, dt=dt, channels=channels)
        self._op = StreamingDifferintegral(q, **self._kw)
        self.q = self._op.q
        self._hist = np.zeros((1024, channels))
        self._n = 0

    @property
    def n_samples(self) -> int:
        """Samples accepted so far."""
        return self._n

    def update(self, x: object) -> np.ndarray:
        """Take one sample (shape ``(channels,)``), return ``D^q f`` now; a rejected sample
        (:class:`~ros_fdsmc.errors.DataError`) is not stored."""
        out = self._op.update(x)
        n = self._n
        if n == len(self._hist):
            grown = np.zeros((2 * n, self._hist.shape[1]))
            grown[:n] = self._hist
            self._hist = grown
        self._hist[n] = x  # shape (channels,) (or a scalar for one channel): checked above
        self._n = n + 1
        return out

    def history(self) -> np.ndarray:
        """The accepted samples, shape ``(n_samples, channels)`` (a copy)."""
        return self._hist[: self._n].copy()

    def with_order(self, q: float) -> HistoryOperator:
        """The operator of order ``q`` over the same history (replayed sample by sample)."""
        new = HistoryOperator(q, **self._kw)
        for row in self._hist[: self._n]:
            new.update(row)
        return new
