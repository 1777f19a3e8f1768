"""The adaptive FDSMC's predictor: the estimated model integrated over the commands in flight.

One step per control period with the torque held (plus a constant offset ``o``, N*m), the
state ``x = (theta1, theta2, dtheta1, dtheta2)`` (rad, rad/s) and the base parameters
``coeffs = (J1, J2, beta, D1, D2)``; :func:`ros_fdsmc.core.robot.acceleration` is inlined for
speed (the predictor is the controller's inner loop).
"""

from __future__ import annotations

import math

__all__ = ["rk2_flight", "rk4_flight"]


def rk2_flight(x, flight, o1, o2, coeffs, h):
    """Explicit midpoint rule (RK2), one step per period over ``flight`` (held torques plus
    the offset ``o``); :func:`ros_fdsmc.core.robot.acceleration` inlined for speed."""
    J1, J2, beta, D1, D2 = coeffs
    JJ = J1 + J2
    cos, sin = math.cos, math.sin
    h2 = 0.5 * h
    a, b, u, v = x
    for w in flight:
        t1, t2 = w[0] + o1, w[1] + o2
        c, s = cos(b), sin(b)
        M11, M12 = JJ + 2.0 * beta * c, J2 + beta * c
        r1 = t1 + beta * (2.0 * u * v + v * v) * s - D1 * u
        r2 = t2 - beta * u * u * s - D2 * v
        det = M11 * J2 - M12 * M12
        bm = b + h2 * v
        um = u + h2 * (J2 * r1 - M12 * r2) / det
        vm = v + h2 * (M11 * r2 - M12 * r1) / det
        c, s = cos(bm), sin(bm)
        M11, M12 = JJ + 2.0 * beta * c, J2 + beta * c
        r1 = t1 + beta * (2.0 * um * vm + vm * vm) * s - D1 * um
        r2 = t2 - beta * um * um * s - D2 * vm
        det = M11 * J2 - M12 * M12
        a, b = a + h * um, b + h * vm
        u, v = u + h * (J2 * r1 - M12 * r2) / det, v + h * (M11 * r2 - M12 * r1) / det
    return a, b, u, v


def rk4_flight(x, flight, o1, o2, coeffs, h):
    """``rk4_period(..., substeps=1)`` chained over ``flight`` (the same arithmetic, inlined
    for speed: the predictor is the controller's inner loop)."""
    J1, J2, beta, D1, D2 = coeffs
    JJ = J1 + J2
    cos, sin = math.cos, math.sin
    h2, h6 = 0.5 * h, h / 6.0

    def acc(b, u, v, t1, t2):
        c, s = cos(b), sin(b)
        M11 = JJ + 2.0 * beta * c
        M12 = J2 + beta * c
        r1 = t1 + beta * (2.0 * u * v + v * v) * s - D1 * u
        r2 = t2 - beta * u * u * s - D2 * v
        det = M11 * J2 - M12 * M12
        return (J2 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det

    a, b, u, v = x
    for w in flight:
        t1, t2 = w[0] + o1, w[1] + o2
        p1, q1 = acc(b, u, v, t1, t2)
        u2, v2 = u + h2 * p1, v + h2 * q1
        p2, q2 = acc(b + h2 * v, u2, v2, t1, t2)
        u3, v3 = u + h2 * p2, v + h2 * q2
        p3, q3 = acc(b + h2 * v2, u3, v3, t1, t2)
        u4, v4 = u + h * p3, v + h * q3
        p4, q4 = acc(b + h * v3, u4, v4, t1, t2)
        a = a + h6 * (u + 2.0 * u2 + 2.0 * u3 + u4)
        b = b + h6 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        u = u + h6 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
        v = v + h6 * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
    return a, b, u, v
