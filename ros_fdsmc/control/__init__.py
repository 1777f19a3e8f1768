"""Slave controllers (numpy only): PD, SMC, FDSMC, the adaptive FDSMC (its predictor over the
commands in flight, the online dead-time identification, the classified applied commands), the
newest-arrival predictor, live gain tuning, and their batched versions (``batch``).

The package imports nothing on its own: ``__all__`` lists its modules.
"""

__all__ = [
    "afdsmc",
    "applied_command",
    "arrival",
    "base",
    "batch",
    "dead_time_id",
    "fdsmc",
    "flight",
    "pd",
    "smc",
    "tuning",
]
