"""Atlas tests: numerical libraries single-threaded (as in the atlas's worker processes; the
batched far field's small matrix products only lose to thread start-up on a loaded machine)."""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")


import numpy as np  # noqa: E402 - after the thread settings
import pytest  # noqa: E402


def _member_equals_loop(out, b, res, m, row, h):
    """Batched member ``b`` of ``out`` against its loop run ``res`` (metrics ``m``): the
    divergence flag and time; else every RMSE and the total variation to 1e-9 relative; the
    trajectory to 1e-9 rad up to the divergence. Returns the samples compared."""
    assert out.diverged[b] == m["diverged"], row
    k = len(res.t)
    if m["diverged"]:
        assert out.diverged_at_s[b] == m["diverged_at_s"]
        k = int(round(m["diverged_at_s"] / h))
    else:
        for w, key in enumerate(m["rmse"]):
            for j in (0, 1):
                ref = m["rmse"][key][f"link{j + 1}"]
                assert abs(out.rmse[b, w, j] - ref) <= 1e-9 * ref, (row, key, j)
        tv = m["chattering"]["tv_per_s"]
        assert abs(out.tv_per_s[b] - tv) <= 1e-9 * tv
    assert np.max(np.abs(out.theta[:k, b] - res.slave.theta[:k])) <= 1e-9, row
    return k


@pytest.fixture
def member_equals_loop():
    """:func:`_member_equals_loop` (shared by the batched-equivalence tests)."""
    return _member_equals_loop
