"""The compiled batch kernels (:mod:`ros_fdsmc.core.kernels`) against the scalar formulas.

The kernels keep the scalar path's order of operations and call the same libm ``cos``/``sin``
as Python's ``math`` (numba, no fast-math, no fused multiply-add), so every member is asserted
equal **bit for bit** to :mod:`ros_fdsmc.core.robot` / :mod:`ros_fdsmc.core.integrator` run with
``xp=math`` on random states, torques and parameters (large enough to be far from any special
case: |theta| up to ~3 rad, velocities ~ 1 rad/s, torques ~ 5 N*m).
"""

from __future__ import annotations

import math

import numpy as np

from ros_fdsmc.core.integrator import rk4_period
from ros_fdsmc.core.kernels import (
    delay_apply,
    flight_ahead,
    freeze_and_score,
    model_acceleration,
    rk4_batch,
    switching,
    torque_rate_step,
    tracking_errors,
)
from ros_fdsmc.core.robot import (
    NOMINAL,
    UNCERTAIN,
    acceleration,
    bias_torque_rate,
    mass_matrix,
    mass_matrix_rate,
)

B = 64
H = 1e-3


def _rng() -> np.random.Generator:
    return np.random.default_rng(20261215)


def test_rk4_batch_equals_scalar_rk4_bit_for_bit():
    rng = _rng()
    x = rng.normal(size=(4, B))
    t1, t2 = rng.normal(size=B) * 5, rng.normal(size=B) * 5
    cs = np.array([(NOMINAL if b % 2 else UNCERTAIN).coeffs for b in range(B)]).T.copy()
    for substeps in (1, 3):
        out = rk4_batch(x, t1, t2, cs, H, substeps)
        ref = np.array([rk4_period(tuple(x[:, b]), t1[b], t2[b], tuple(cs[:, b]), H, substeps,
                                   math) for b in range(B)]).T
        assert np.array_equal(out, ref), np.abs(out - ref).max()


def _flight_reference(x, a, u, closed, tq, start, d, c):
    """The predictor's flight written out with the scalar model (FDSMCController's rule)."""
    R, out = tq.shape[0], []
    for b in range(x.shape[1]):
        q1, q2, v1, v2 = x[:, b]
        o1 = o2 = 0.0
        if closed:
            ah = acceleration(q2, v1, v2, u[0, b], u[1, b], c)
            r1, r2 = a[0, b] - ah[0], a[1, b] - ah[1]
            M11, M12, M22 = mass_matrix(q2, c)
            o1, o2 = M11 * r1 + M12 * r2, M12 * r1 + M22 * r2
        for i in range(d[b]):
            row = (start[b] + i) % R
            b1, b2 = acceleration(q2, v1, v2, tq[row, 0, b] + o1, tq[row, 1, b] + o2, c)
            v1, v2 = v1 + H * b1, v2 + H * b2
            q1, q2 = q1 + H * v1, q2 + H * v2
        if d[b] == 0:  # no horizon: the measurement
            out.append((q1, q2, v1, v2, a[0, b], a[1, b]))
            continue
        row = (start[b] + d[b] - 1) % R
        out.append((q1, q2, v1, v2, *acceleration(q2, v1, v2, tq[row, 0, b], tq[row, 1, b], c)))
    return np.array(out).T


def test_flight_ahead_equals_scalar_predictor_bit_for_bit():
    """Horizons 0..15 per member (0: the measurement), ring rows from negative starts
    (Python's modulo)."""
    rng = _rng()
    R = 16
    x, a, u = rng.normal(size=(4, B)), rng.normal(size=(2, B)), rng.normal(size=(2, B))
    tq = rng.normal(size=(R, 2, B))
    d, start = rng.integers(0, R, size=B), rng.integers(-20, 40, size=B)
    for closed in (True, False):
        out = flight_ahead(x, a, u, closed, tq, start, d, H, np.array(NOMINAL.coeffs))
        ref = _flight_reference(x, a, u, closed, tq, start, d, NOMINAL.coeffs)
        assert np.array_equal(out, ref), (closed, np.abs(out - ref).max())


def test_torque_rate_step_equals_scalar_law_bit_for_bit():
    rng = _rng()
    T, x, a = rng.normal(size=(2, B)), rng.normal(size=(4, B)), rng.normal(size=(2, B))
    terms, gains = rng.normal(size=(6, B)), rng.uniform(0.1, 10, size=(3, B))
    jm, c = (0.3, -1.2), NOMINAL.coeffs
    out = torque_rate_step(T, x, a, terms[:2], terms[2:4], terms[4:], gains, *jm, H,
                           np.array(c))
    for b in range(B):
        kp, kd, ks = gains[:, b]
        e3 = [-kp * terms[j, b] - kd * terms[2 + j, b] - ks * terms[4 + j, b] for j in (0, 1)]
        j1, j2 = jm[0] + e3[0], jm[1] + e3[1]
        M11, M12, M22 = mass_matrix(x[1, b], c)
        dM11, dM12, _ = mass_matrix_rate(x[1, b], x[3, b], c)
        dh = bias_torque_rate(x[1, b], x[2, b], x[3, b], a[0, b], a[1, b], c)
        dT1 = M11 * j1 + M12 * j2 + dM11 * a[0, b] + dM12 * a[1, b] + dh[0]
        dT2 = M12 * j1 + M22 * j2 + dM12 * a[0, b] + dh[1]
        assert (out[0, b], out[1, b]) == (T[0, b] + H * dT1, T[1, b] + H * dT2), b


def test_switching_is_sign_or_saturation():
    rng = _rng()
    lead, fr = rng.normal(size=(2, B)), rng.normal(size=(4, B))
    gains = rng.uniform(0.1, 3, size=(4, B))
    lead[0, :3] = fr[0, :3] = fr[2, :3] = 0.0  # S = 0 exactly: sign 0
    lead[1, 0] = np.nan  # NaN stays NaN (the loop's guard sees it, the batch freezes it)
    S = np.array([gains[0] * lead[j] + gains[1] * fr[j] + gains[2] * fr[j + 2] for j in (0, 1)])
    out = np.full((4, B), 7.0)
    switching(lead, fr, gains, True, out[2:])
    np.testing.assert_array_equal(out[2:], np.sign(S))
    switching(lead, fr, gains, False, out[:2])
    np.testing.assert_array_equal(out[:2], np.clip(S / gains[3], -1.0, 1.0))


def test_model_acceleration_equals_scalar_model_bit_for_bit():
    rng = _rng()
    s = rng.normal(size=(6, B)) * np.array([3, 3, 1, 1, 5, 5])[:, None]
    out = model_acceleration(s, np.array(UNCERTAIN.coeffs))
    ref = np.array([acceleration(*s[1:, b], UNCERTAIN.coeffs) for b in range(B)]).T
    assert np.array_equal(out, ref)


def test_tracking_errors_lead_with_e_or_de():
    rng = _rng()
    x, m = rng.normal(size=(6, B)), rng.normal(size=6)
    for position, mb in ((True, m[:, None]), (False, np.repeat(m[:, None], B, axis=1))):
        err, lead = np.empty((4, B)), np.empty((2, B))
        tracking_errors(x, mb, position, err, lead)  # one master (6, 1), or one per member
        np.testing.assert_array_equal(err, x[2:] - m[2:, None])
        np.testing.assert_array_equal(lead, (x[:2] - m[:2, None]) if position
                                      else (x[2:4] - m[2:4, None]))


def test_freeze_and_score_freezes_a_diverged_member_and_sums_squares():
    x = np.array([[0.5, 2.0, np.nan], [0.1, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    eff = np.ones((2, 3))
    alive, at = np.array([True, True, True]), np.full(3, np.nan)
    sq = np.zeros((2, 2, 3))
    freeze_and_score(x, eff, 0.25, 0.0, alive, at, 0.7, 1.0, sq, np.array([True, False]))
    assert alive.tolist() == [True, False, False]
    assert at[0] != at[0] and at[1] == at[2] == 0.7
    assert (x[:, 1:] == 0).all() and (eff[:, 1:] == 0).all() and (eff[:, 0] == 1).all()
    np.testing.assert_array_equal(sq[0], [[0.25**2, 0, 0], [0.1 * 0.1, 0, 0]])
    assert (sq[1] == 0).all()


def test_delay_apply_fixed_and_tabled_members():
    """Member 0 fixed d = 2, member 1 from a table, member 2 dead; total variation added."""
    R, k = 4, 5
    ring = np.zeros((R, 2, 3))
    ring[3] = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]  # the commands of sample 3 (slot 3)
    ring[0, :, 1] = (7.0, 8.0)  # the command of sample 4 (slot 0) of member 1
    applied, tv = np.ones((2, 3)), np.zeros(3)
    u = np.full((2, 3), 9.0)
    delay_apply(k, u, np.array([True, True, False]), ring, np.array([2, 0, 9]),
                np.array([-1, 0, -1]), np.array([4], dtype=np.int32), applied, tv, True)
    np.testing.assert_array_equal(ring[k % R], [[9.0, 9.0, 0.0], [9.0, 9.0, 0.0]])
    np.testing.assert_array_equal(applied, [[1.0, 7.0, 0.0], [4.0, 8.0, 0.0]])
    np.testing.assert_array_equal(tv, [0.0 + 3.0, 6.0 + 7.0, 2.0])
