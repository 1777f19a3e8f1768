"""The vectorised streaming GL operator equals the scalar one channel by channel.

Tolerance 1e-12 relative to max|output|: both are the same near field plus the same
exponential sum; the batched far field sums the same terms in blocks (another rounding
order), and the running sum of the negative orders grows the magnitude (measured <= 2e-13).
"""

import numpy as np
import pytest

from ros_fdsmc.errors import ParameterError
from ros_fdsmc.fractional import StreamingDifferintegral
from ros_fdsmc.fractional.batch_streaming import BatchedStreamingGL


@pytest.mark.parametrize("q", [(0.1, 0.1, 0.3, 0.7, 0.7), (-0.1, -0.5, -0.9, -0.1, -0.3),
                               (0.4,) * 5, (0.0,) * 5, (1.0,) * 5])
def test_each_channel_equals_the_scalar_operator(q):
    """Random-walk input, 700 samples (> 10 far-field blocks of 64)."""
    x = np.random.default_rng(1).standard_normal((700, len(q))).cumsum(axis=0)
    op = BatchedStreamingGL(q, 1e-3)
    out = np.array([op.update(x[i]) for i in range(len(x))])
    ref = np.column_stack([StreamingDifferintegral(v, 1e-3).update_block(x[:, c])[:, 0]
                           for c, v in enumerate(q)])
    assert np.max(np.abs(out - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_orders_with_different_whole_parts_are_refused():
    with pytest.raises(ParameterError, match="floor"):
        BatchedStreamingGL([0.5, -0.5], 1e-3)


def test_truncated_far_field_equals_the_full_products(monkeypatch):
    """The far field's block maps through truncated SVDs (RANK_TOL) move the outputs by rounding
    only: <= 1e-15 of max|output| against the untruncated maps (measured <= 2e-16; at
    RANK_TOL = 1e-15 one order already moves by 3e-15), over 2,000 samples (31 blocks)."""
    import ros_fdsmc.fractional.batch_streaming as mod

    q = (0.5, 0.1, 0.9, 0.5)
    x = np.random.default_rng(2).standard_normal((2000, len(q))).cumsum(axis=0)
    x[:, 3] = np.sin(np.arange(2000) * 3e-3)
    outs = []
    for tol in (mod.RANK_TOL, 0.0):
        monkeypatch.setattr(mod, "RANK_TOL", tol)
        op = BatchedStreamingGL(q, 1e-3)
        outs.append(np.array([op.update(x[i]) for i in range(len(x))]))
    assert op._groups[0][1][0].shape[1] == 64  # tol 0: every singular value kept
    err = np.abs(outs[0] - outs[1]).max(axis=0) / np.abs(outs[1]).max(axis=0)
    assert err.max() <= 1e-15, err
