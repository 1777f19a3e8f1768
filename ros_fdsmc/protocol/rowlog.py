"""A node's per-sample record kept at constant memory (no rclpy).

A node that kept its record as a Python list of tuples grew by ≈ 250 bytes per sample (a
tuple and its float objects): ≈ 0.3 MB per simulated second at 1 kHz, 180 MB over the 600 s
soak (``docs/graph.md``, *Soak*). :class:`RowLog` stores the rows as float64 in a block of
:data:`BLOCK_ROWS` rows and appends each full block to an unnamed temporary file (its pages are
the kernel's page cache, not the process's resident memory); :meth:`RowLog.array` reads
everything back once, at the end of the run. Values are stored as IEEE doubles, so the
record stays bit for bit what was appended.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence

import numpy as np

#: Rows per in-memory block (4096 rows of 6 doubles: 192 KiB).
BLOCK_ROWS = 4096


class RowLog:
    """Append-only table of ``width`` float64 columns.

    Parameters
    ----------
    width : int
        Values per row (``0``: rows are empty; only their count is kept).
    """

    def __init__(self, width: int) -> None:
        self.width = int(width)
        self._block = np.empty((BLOCK_ROWS, self.width))
        self._fill = 0
        self._spilled = 0
        self._file = None

    def append(self, row: Sequence[float]) -> None:
        """Add one row of ``width`` values."""
        self._block[self._fill] = row
        self._fill += 1
        if self._fill == BLOCK_ROWS:
            if self._file is None:
                self._file = tempfile.TemporaryFile(prefix="fdsmc_rows_")
            self._file.write(self._block.tobytes())
            self._spilled += BLOCK_ROWS
            self._fill = 0

    def __len__(self) -> int:
        return self._spilled + self._fill

    def array(self) -> np.ndarray:
        """Every row so far, shape ``(len(self), width)``, float64."""
        parts = []
        if self._file is not None:
            self._file.seek(0)
            data = self._file.read(self._spilled * self.width * 8)
            self._file.seek(0, 2)
            parts.append(np.frombuffer(data, dtype=np.float64).reshape(-1, self.width))
        parts.append(self._block[:self._fill].copy())
        return np.concatenate(parts) if len(parts) > 1 else parts[0]
