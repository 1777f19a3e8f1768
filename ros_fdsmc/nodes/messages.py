"""Wire formats of the node graph: building and checking the messages the nodes exchange.

Every message carries the index ``k`` of the control sample it belongs to, so that a node can
check that the lockstep stream is complete and in order:

* ``sensor_msgs/JointState`` (``/<robot>/joint_states``): ``header.stamp`` = ``t_k = k h`` in
  integer nanoseconds (``k * h_ns``, exact), ``name = [joint1, joint2]``, ``position`` (rad),
  ``velocity`` (rad/s), ``effort`` = torque applied over ``[t_{k-1}, t_k)`` (N*m).
* ``std_msgs/Float64MultiArray`` (torques, diagnostics): ``data = [k, v1, v2, ...]``; the sample
  index is the first element (a float, exact for ``k < 2**53``), and ``layout.dim[0]`` has
  ``label`` = the comma-separated column names (``"k,tau1,tau2"``), ``size = stride`` = the
  length.

The ``check_*`` functions return the decoded values or raise :class:`RejectedMessage` with a
short reason; nodes count and log rejections and never pass a rejected value on.
"""

from __future__ import annotations

import array
import math

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

JOINT_NAMES = ["joint1", "joint2"]
TORQUE_COLUMNS = ("k", "tau1", "tau2")
_NS = 1_000_000_000
_isfinite = math.isfinite


class RejectedMessage(Exception):  # noqa: N818 - a verdict, not an error
    """An incoming message is malformed (wrong length, non-finite, off-grid, out of order)."""


def period_ns(h: float) -> int:
    """The control period ``h`` (s) as integer nanoseconds; ``h`` must be a whole number of ns."""
    h_ns = round(h * _NS)
    if h_ns < 1 or abs(h_ns - h * _NS) > 1e-6:
        from ros_fdsmc.errors import ParameterError
        raise ParameterError(f"`control_period` = {h!r} s must be a whole number of nanoseconds")
    return h_ns


def set_stamp(stamp: Time, ns: int) -> None:
    """Write ``ns`` (integer nanoseconds) into a ``builtin_interfaces/Time``."""
    stamp.sec, stamp.nanosec = divmod(ns, _NS)


def stamp_index(stamp: Time, h_ns: int) -> int:
    """Sample index ``k`` of a stamp ``k * h_ns``; raises :class:`RejectedMessage` off the grid."""
    k, r = divmod(stamp.sec * _NS + stamp.nanosec, h_ns)
    if r or k < 0:
        raise RejectedMessage(f"stamp {stamp.sec}.{stamp.nanosec:09d} is not on the {h_ns} ns grid")
    return k


class JointStateWriter:
    """Reuses one ``JointState`` to publish samples ``(k, theta, dtheta, effort)``."""

    def __init__(self, h_ns: int) -> None:
        self.h_ns = h_ns
        self.msg = JointState()
        self.msg.name = list(JOINT_NAMES)

    def fill(self, k: int, x: tuple[float, ...], effort: tuple[float, ...]) -> JointState:
        """Fill the message for sample ``k`` with state ``x`` (4 floats) and ``effort`` (2)."""
        m = self.msg
        set_stamp(m.header.stamp, k * self.h_ns)
        m.position = array.array("d", (x[0], x[1]))
        m.velocity = array.array("d", (x[2], x[3]))
        m.effort = array.array("d", effort)
        return m


def check_joint_state(msg: JointState, h_ns: int) -> tuple[int, tuple[float, ...]]:
    """Decode a ``JointState`` into ``(k, (theta1, theta2, dtheta1, dtheta2, e1, e2))``.

    Raises :class:`RejectedMessage` unless it has exactly 2 joints named ``joint1, joint2``,
    2 positions, velocities and efforts, all finite, and a stamp on the grid.
    """
    p, v, e = msg.position, msg.velocity, msg.effort
    if len(p) != 2 or len(v) != 2 or len(e) != 2:
        raise RejectedMessage(f"JointState needs 2 joints (got position {len(p)}, velocity "
                              f"{len(v)}, effort {len(e)})")
    if list(msg.name) != JOINT_NAMES:
        raise RejectedMessage(f"JointState names {list(msg.name)} are not {JOINT_NAMES}")
    sample = (p[0], p[1], v[0], v[1], e[0], e[1])
    for value in sample:
        if not _isfinite(value):
            raise RejectedMessage("JointState has a non-finite value")
    return stamp_index(msg.header.stamp, h_ns), sample


class ArrayWriter:
    """Reuses one ``Float64MultiArray`` of columns ``("k", ...)`` to publish ``[k, values]``."""

    def __init__(self, columns: tuple[str, ...]) -> None:
        self.msg = Float64MultiArray()
        n = len(columns)
        self.msg.layout.dim = [MultiArrayDimension(label=",".join(columns), size=n, stride=n)]

    def fill(self, k: int, values: tuple[float, ...]) -> Float64MultiArray:
        """Fill the message for sample ``k``."""
        self.msg.data = array.array("d", (float(k), *values))
        return self.msg


def check_array(msg: Float64MultiArray, width: int) -> tuple[int, tuple[float, ...]]:
    """Decode ``[k, v1..v_width]`` into ``(k, values)``.

    Raises :class:`RejectedMessage` on a wrong length, a non-finite value or a ``k`` that is not
    a whole number >= 0.
    """
    d = msg.data
    if len(d) != width + 1:
        raise RejectedMessage(f"Float64MultiArray needs {width + 1} elements [k, ...] "
                              f"(got {len(d)})")
    values = tuple(d[1:])
    for value in values:
        if not _isfinite(value):
            raise RejectedMessage("Float64MultiArray has a non-finite value")
    kf = d[0]
    if not _isfinite(kf) or kf < 0 or kf != int(kf):
        raise RejectedMessage(f"sample index {kf!r} is not a whole number >= 0")
    return int(kf), values


def clock_msg(ns: int) -> Clock:
    """A ``rosgraph_msgs/Clock`` at ``ns`` nanoseconds."""
    c = Clock()
    set_stamp(c.clock, ns)
    return c


def clock_ns(msg: Clock) -> int:
    """Nanoseconds of a ``Clock`` message."""
    return msg.clock.sec * _NS + msg.clock.nanosec
