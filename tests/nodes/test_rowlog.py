"""``RowLog``: the rows come back bit for bit, across block boundaries (reference: the same
rows in a numpy array built directly)."""

import numpy as np

from ros_fdsmc.protocol.rowlog import BLOCK_ROWS, RowLog


def test_round_trip_across_blocks():
    rng = np.random.default_rng(7)
    for n in (0, 1, BLOCK_ROWS - 1, BLOCK_ROWS, 2 * BLOCK_ROWS + 3):
        rows = rng.standard_normal((n, 6)) * 10.0 ** rng.integers(-300, 300, (n, 6))
        log = RowLog(6)
        for r in rows:
            log.append(tuple(float(x) for x in r))
        got = log.array()
        assert len(log) == n and got.shape == (n, 6)
        assert got.tobytes() == rows.tobytes()
        log.append((1.0,) * 6)  # still appendable after array()
        assert len(log) == n + 1 and log.array()[-1].tolist() == [1.0] * 6


def test_zero_width_counts_rows():
    log = RowLog(0)
    for _ in range(5):
        log.append(())
    assert len(log) == 5 and log.array().shape == (5, 0)
