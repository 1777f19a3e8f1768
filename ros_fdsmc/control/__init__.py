"""Slave controllers (numpy only): PD, SMC, FDSMC, the adaptive FDSMC, the newest-arrival
predictor, the online dead-time identification, live gain tuning, and their batched versions
(``batch``).

The package imports nothing on its own: ``__all__`` lists its modules.
"""

__all__ = [
    "afdsmc",
    "arrival",
    "base",
    "batch",
    "dead_time_id",
    "fdsmc",
    "pd",
    "smc",
    "tuning",
]
