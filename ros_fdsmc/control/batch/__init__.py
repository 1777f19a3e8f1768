"""Slave controllers stepping B scenarios at once (numpy arrays of shape (B,)).

Each class mirrors one loop controller of :mod:`ros_fdsmc.control` line for line, with the
per-member gains as arrays; the master's sample is shared by the batch (scalars), the slave's
sample is six arrays. The batched closed loop is :func:`ros_fdsmc.sim.batch_loop.simulate_batch`.
"""

from ros_fdsmc.control.batch.batched_fdsmc import BatchedFDSMC
from ros_fdsmc.control.batch.simple import BatchedPD, BatchedSMC

__all__ = ["BatchedFDSMC", "BatchedPD", "BatchedSMC"]
