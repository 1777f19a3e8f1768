"""Fractional differintegrals (Grünwald–Letnikov, Riemann–Liouville, Caputo), batch and streaming.

Pure numpy/scipy. See ``docs/fractional.md`` for the schemes, their orders and the fast
algorithm.
"""

from ros_fdsmc.fractional.batch import differintegral
from ros_fdsmc.fractional.schemes import KINDS, METHODS, order_of_accuracy
from ros_fdsmc.fractional.soe import ExponentialSum, gl_tail_exponentials
from ros_fdsmc.fractional.streaming import StreamingDifferintegral
from ros_fdsmc.fractional.weights import bdf2_weights, gl_weights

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
