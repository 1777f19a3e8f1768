"""Fractional differintegrals (Grünwald–Letnikov, Riemann–Liouville, Caputo), batch and streaming.

Pure numpy/scipy. See ``docs/fractional.md`` for the schemes, their orders and the fast
algorithm.
"""

from typing import Any

from ros_fdsmc.fractional.schemes import KINDS, METHODS, order_of_accuracy
from ros_fdsmc.fractional.soe import ExponentialSum, gl_tail_exponentials
from ros_fdsmc.fractional.streaming import StreamingDifferintegral
from ros_fdsmc.fractional.weights import bdf2_weights, gl_weights


def __getattr__(name: str) -> Any:
    """Import :func:`differintegral` on first use: ``series`` pulls in ``scipy.signal``
    (≈ 1.25 s), which the graph's nodes never need."""
    if name == "differintegral":
        from ros_fdsmc.fractional.series import differintegral
        return differintegral
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "KINDS",
    "METHODS",
    "ExponentialSum",
    "StreamingDifferintegral",
    "bdf2_weights",
    "differintegral",
    "gl_tail_exponentials",
    "gl_weights",
    "order_of_accuracy",
]
