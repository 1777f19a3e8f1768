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
