"""Delay traces load in time and memory O(their size), with the row-by-row parser's result.

Reference: :func:`ros_fdsmc.core.delay_model.read_trace`, the row-by-row parser (the
documented format: header ``delay_s``, one delay in s per row or ``lost``/``nan``/empty); the
fast path of :func:`trace_periods` must give the same periods for every file, and fall back
to it (same error, same line) for anything it does not take.
"""

from __future__ import annotations

import numpy as np
import pytest

from ros_fdsmc.core.delay_model import _fast_trace, read_trace, trace_periods
from ros_fdsmc.errors import ParameterError

H = 1e-3


@pytest.mark.parametrize(("body", "fast"), [
    ("delay_s\n0.012\nlost\n0.01\n0.02\nNaN\n", True),
    ("delay_s\r\n0.012\r\nLOST\r\n", True),
    ("delay_s\n1e-2\n+0.011\n.013\n 0.014 \n", True),
    ("delay_s\n0.012\n\n0.01\n", False),       # an empty row is a lost command
    ("delay_s\n0.012", False),                 # no final line break
    ("delay_s,x\n0.012,1\n", False),           # more columns
    ('delay_s\n"0.012"\n', False),             # quoted
    ("delay_s\n1_0e-3\n", False),              # Python's float() reads it, C does not
])
def test_fast_path_equals_row_parser(tmp_path, body, fast):
    """Same periods as read_trace; the fast path is taken only for plain files."""
    p = tmp_path / "t.csv"
    p.write_text(body, newline="")
    assert (_fast_trace(p.read_bytes(), H) is not None) is fast
    got = trace_periods(p, H)
    assert got.dtype == np.int64 and got.tolist() == read_trace(p, H)


@pytest.mark.parametrize(("body", "needle"), [
    ("delay_s\n0.01\n-0.01\n", "line 3: '-0.01' must be >= 0 s"),
    ("delay_s\n0.01\ninf\n", "line 3: 'inf' must be >= 0 s"),
    ("delay_s\n0.0105\n", "line 2"),
    ("delay_s\n0x1p-3\n", "line 2: '0x1p-3' is not a delay"),
    ("delay\n0.01\n", "first line must be the header 'delay_s'"),
])
def test_bad_rows_are_named_by_the_row_parser(tmp_path, body, needle):
    """A value the fast path refuses is re-read row by row, which names the line."""
    p = tmp_path / "t.csv"
    p.write_text(body)
    with pytest.raises(ParameterError, match="delay_trace") as exc:
        trace_periods(p, H)
    assert needle in str(exc.value)


def test_large_trace_matches_and_stays_compact(tmp_path):
    """2e5 random rows (1 in 97 lost): equal to the row parser, held as 8 bytes a row."""
    rng = np.random.default_rng(5)
    d = rng.integers(10, 21, 200_000)
    rows = [f"{v / 1000!r}" for v in d.tolist()]
    for i in range(0, len(rows), 97):
        rows[i] = "lost"
    p = tmp_path / "t.csv"
    p.write_text("delay_s\n" + "\n".join(rows) + "\n")
    got = trace_periods(p, H)
    want = np.where(np.arange(d.size) % 97 == 0, -1, d)
    np.testing.assert_array_equal(got, want)
    assert got.nbytes == 8 * d.size
