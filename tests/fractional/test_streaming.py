"""Streaming operator: agreement with the batch function, fast vs direct, error handling."""

import numpy as np
import pytest

from ros_fdsmc.errors import DataError
from ros_fdsmc.fractional import StreamingDifferintegral, differintegral

DT = 1e-3


def _signal(n: int) -> np.ndarray:
    """Two channels: a smooth offset sine and a noisy decaying exponential."""
    rng = np.random.default_rng(7)
    t = DT * np.arange(n)
    return np.column_stack([1.0 + np.sin(3.0 * t), np.exp(-t) + 0.1 * rng.standard_normal(n)])


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("kind", ["gl", "rl", "caputo"])
@pytest.mark.parametrize("q", [-1.3, -0.4, 0.3, 0.7, 1.6])
def test_fast_stream_equals_batch(kind, q):
    """Reference: the exact convolution sum (batch, FFT); the fast method's far field is a sum
    of exponentials accurate to ~1e-12 relative per weight, so 1e-10 relative to max|batch|
    over 2e4 samples (20 s at 1 kHz)."""
    f = _signal(20_000)
    op = StreamingDifferintegral(q, DT, channels=2, kind=kind, method="fast")
    assert _rel_err(op.update_block(f), differintegral(f, q, DT, kind)) < 1e-10


def test_fast_stream_long_history():
    """Reference: batch GL at q = 0.7 over 1e5 samples (100 s at 1 kHz), 1e-10 relative."""
    f = _signal(100_000)
    op = StreamingDifferintegral(0.7, DT, channels=2)
    assert _rel_err(op.update_block(f), differintegral(f, 0.7, DT, "gl")) < 1e-10


@pytest.mark.parametrize("kind", ["gl", "rl", "caputo"])
@pytest.mark.parametrize("q", [-1.0, 0.0, 0.7, 1.0, 1.5])
def test_direct_stream_equals_batch(kind, q):
    """Reference: batch convolution; the direct method evaluates the same sum: rounding only."""
    f = _signal(3000)
    op = StreamingDifferintegral(q, DT, channels=2, kind=kind, method="direct")
    assert _rel_err(op.update_block(f), differintegral(f, q, DT, kind)) < 1e-12


def test_fast_agrees_with_direct():
    """Reference: method='direct' (exact O(n) sum) over 1e4 samples, q = 0.7 and -0.6."""
    f = _signal(10_000)
    for q in (0.7, -0.6):
        fast = StreamingDifferintegral(q, DT, channels=2, method="fast").update_block(f)
        direct = StreamingDifferintegral(q, DT, channels=2, method="direct").update_block(f)
        assert _rel_err(fast, direct) < 1e-10


def test_non_finite_sample_leaves_state_unchanged():
    """A nan/inf sample raises DataError; the following outputs equal those of an operator that
    never saw it (the controller holds its last output and carries on)."""
    f = _signal(300)
    clean = StreamingDifferintegral(0.7, DT, channels=2, kind="rl")
    hit = StreamingDifferintegral(0.7, DT, channels=2, kind="rl")
    ref = clean.update_block(f)
    out = []
    for i, x in enumerate(f):
        if i in (0, 1, 150):
            for bad in ([np.nan, 0.0], [0.0, np.inf]):
                with pytest.raises(DataError, match="non-finite"):
                    hit.update(bad)
        out.append(hit.update(x))
    np.testing.assert_array_equal(np.array(out), ref)
    assert hit.n_samples == 300


def test_reset_and_counter():
    """reset() returns to t = 0: the same input gives the same outputs as a new operator."""
    f = _signal(200)
    op = StreamingDifferintegral(-0.7, DT, channels=2, kind="caputo")
    first = op.update_block(f)
    assert op.n_samples == 200
    op.reset()
    assert op.n_samples == 0
    np.testing.assert_array_equal(op.update_block(f), first)


def test_shapes():
    """One channel takes a scalar; a sample of the wrong size is a DataError."""
    op = StreamingDifferintegral(0.5, DT)
    assert op.update(1.0).shape == (1,)
    op2 = StreamingDifferintegral(0.5, DT, channels=2)
    with pytest.raises(DataError, match="channels = 2"):
        op2.update([1.0, 2.0, 3.0])
    assert op2.n_samples == 0


def test_input_array_may_be_reused_by_caller():
    """The operator copies what it keeps: mutating the caller's buffer afterwards is harmless."""
    f = _signal(100)
    ref = StreamingDifferintegral(1.4, DT, channels=2).update_block(f)
    op = StreamingDifferintegral(1.4, DT, channels=2)
    buf = np.empty(2)
    out = []
    for x in f:
        buf[:] = x
        out.append(op.update(buf))
    np.testing.assert_array_equal(np.array(out), ref)
