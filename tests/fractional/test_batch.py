"""Batch differintegrals against closed forms, with tolerances from each scheme's order."""

import math

import numpy as np
import pytest
from scipy import special

from ros_fdsmc.fractional import differintegral, order_of_accuracy
from ros_fdsmc.fractional.analytic import exp_differintegral, power_rl

ORDERS = [-1.5, -1.0, -0.5, 0.3, 0.7, 1.0, 1.5]


def _grid(h: float, t_end: float = 1.0) -> np.ndarray:
    return h * np.arange(int(round(t_end / h)) + 1)


@pytest.mark.parametrize("q", ORDERS)
def test_gl_leading_error_term(q):
    """Reference: for f with f(0) = 0, GL = D^q f - (q h / 2) D^{q+1} f + O(h^2) (the symbol
    ((1 - e^{-hs})/h)^q = s^q (1 - q h s / 2 + ...)); f = exp(t) - 1 with
    D^q exp(t) = t^-q E_{1,1-q}(t) (Podlubny §1.2) and D^q 1 = t^-q / Γ(1-q).

    At h = 1e-3 the remainder is O(h^2), so error / leading term must be 1 within 2 %.
    """
    h = 1e-3
    t = _grid(h)
    got = differintegral(np.expm1(t), q, h, kind="gl")
    sel = t >= 0.5
    ts = t[sel]
    exact = exp_differintegral(ts, q) - ts**-q * special.rgamma(1.0 - q)
    d_next = exp_differintegral(ts, q + 1.0) - ts ** (-q - 1.0) * special.rgamma(-q)
    lead = -(q * h / 2.0) * d_next
    np.testing.assert_allclose((got[sel] - exact) / lead, 1.0, atol=0.02)


@pytest.mark.parametrize("kind", ["rl", "caputo"])
@pytest.mark.parametrize("q", ORDERS)
def test_second_order_schemes_on_exponential(kind, q):
    """Reference: D^q exp(t) = sum_k t^(k-q)/Γ(k+1-q) (RL); Caputo drops k < ceil(q).

    Corrected fractional BDF2 (Lubich 1986) is O(h^2) at t in [0.5, 1]; its error constant is
    below 2 at these orders (measured ≤ 1.3 h^2), so the bound is 5 h^2 (first order for the
    Caputo 1 < q < 2 case: 2 h).
    """
    h = 2.0**-8
    t = _grid(h)
    got = differintegral(np.exp(t), q, h, kind=kind)
    sel = t >= 0.5
    err = np.abs(got[sel] - exp_differintegral(t[sel], q, kind=kind))
    bound = 5 * h**2 if order_of_accuracy(q, kind) == 2 else 2 * h
    assert err.max() < bound


@pytest.mark.parametrize("kind", ["gl", "rl", "caputo"])
@pytest.mark.parametrize("q", [-1.5, -0.5, 0.4, 0.7, 1.0, 1.6])
def test_convergence_order(kind, q):
    """Reference: exp(t) as above; the observed order log2(e(h)/e(h/2)) at t = 1, fitted over
    h = 2^-6 .. 2^-10, must be the nominal order (1 for GL and Caputo 1<q<2, else 2) ± 0.15."""
    hs = 2.0 ** -np.arange(6, 11)
    errs = []
    for h in hs:
        t = _grid(h)
        y = differintegral(np.exp(t), q, h, kind=kind)
        errs.append(abs(y[-1] - exp_differintegral(t[-1:], q, kind=kind)[0]))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(slope - order_of_accuracy(q, kind)) < 0.15


@pytest.mark.parametrize("p", [2.0, 2.5, 3.0])
@pytest.mark.parametrize("q", [-0.6, 0.5, 1.3])
def test_power_functions(p, q):
    """Reference: D^q t^p = Γ(p+1)/Γ(p+1-q) t^(p-q) (Podlubny eq. 2.117); Caputo equals RL for
    p > 1 since t^p has zero value and slope at 0. At t in [0.5, 1]: GL error within 10 % of
    its leading term (q h/2) D^{q+1} t^p (+ h^2); second-order schemes below 5 h^2. Caputo for
    1 < q < 2 estimates f'(0) from three samples, exact for p = 2, 3 but off by
    (4 - 2^p) h^(p-1) / 2 for non-integer p (f''' singular at 0): below 2 h^(p-1) there."""
    h = 2.0**-9
    t = _grid(h)
    ts = t[t >= 0.5]
    exact = power_rl(ts, p, q)
    gl = differintegral(t**p, q, h, kind="gl")[t >= 0.5]
    lead = np.abs(q * h / 2.0 * power_rl(ts, p, q + 1.0))
    assert np.all(np.abs(gl - exact) < 1.1 * lead + h**2)
    for kind in ("rl", "caputo"):
        got = differintegral(t**p, q, h, kind=kind)[t >= 0.5]
        bound = 5 * h**2 if order_of_accuracy(q, kind) == 2 else 2 * h
        if kind == "caputo" and q > 1 and p % 1:
            bound = 2 * h ** (p - 1.0)
        assert np.abs(got - exact).max() < bound, kind


@pytest.mark.parametrize("q", [-1.5, -0.5, 0.3, 0.7, 1.5])
def test_constants_table1_row3(q):
    """Reference: paper Table 1 row 3: Caputo D^q A = 0 (q > 0), RL D^q A = A t^-q / Γ(1-q).

    The corrected schemes are exact on constants (the starting line holds A exactly), so the
    tolerance is rounding. GL is first order: sum_{k<=n} w_k = Γ(n+1-q)/(Γ(1-q)Γ(n+1)), whose
    expansion in 1/n gives the error -A q (1-q) h t^(-q-1) / (2 Γ(1-q)) + O(h^2): within 2 %.
    """
    A, h = 2.5, 1e-3
    t = _grid(h)
    f = np.full_like(t, A)
    exact = A * t[1:] ** -q / math.gamma(1.0 - q)
    np.testing.assert_allclose(differintegral(f, q, h, "rl")[1:], exact, rtol=1e-12)
    caputo = differintegral(f, q, h, "caputo")
    if q > 0:
        np.testing.assert_allclose(caputo, 0.0, atol=1e-12)
    else:
        np.testing.assert_allclose(caputo[1:], exact, rtol=1e-12)
    ts = t[t >= 0.5]
    gl_err = differintegral(f, q, h, "gl")[t >= 0.5] - A * ts**-q / math.gamma(1.0 - q)
    lead = -A * q * (1.0 - q) * h * ts ** (-q - 1.0) / (2.0 * math.gamma(1.0 - q))
    np.testing.assert_allclose(gl_err / lead, 1.0, atol=0.02)


@pytest.mark.parametrize(("alpha", "beta"), [(0.3, 0.5), (0.7, 0.3), (0.2, 0.1)])
@pytest.mark.parametrize("kind", ["gl", "rl", "caputo"])
def test_composition_table1_row2(alpha, beta, kind):
    """Reference: paper Table 1 row 2: D^α D^β f = D^(α+β) f for 0 < α, β < 1, α + β <= 1 and
    f with zero initial values; f = t^3, D^γ t^3 = 6/Γ(4-γ) t^(3-γ).

    The composed scheme carries the error of both factors: bound 4 h (GL) or 10 h^2 (corrected
    BDF2) at t in [0.5, 1]. For GL the discrete composition is also exact: (1-z)^α (1-z)^β =
    (1-z)^(α+β), checked to rounding.
    """
    h = 2.0**-9
    t = _grid(h)
    f = t**3
    composed = differintegral(differintegral(f, beta, h, kind), alpha, h, kind)
    sel = t >= 0.5
    bound = 4 * h if kind == "gl" else 10 * h**2
    exact = power_rl(t[sel], 3.0, alpha + beta)
    assert np.abs(composed[sel] - exact).max() < bound
    if kind == "gl":
        direct = differintegral(f, alpha + beta, h, kind)
        np.testing.assert_allclose(composed, direct, rtol=1e-10, atol=1e-12)


def test_whole_orders():
    """Reference: q = 0 identity (exact); GL q = 1 backward difference (f_n - f_{n-1})/h with
    f_{-1} = 0; GL q = -1 the rectangle sum h sum_{k<=n} f_k; rl q = 1 the BDF2 difference,
    O(h^2) for sin -> cos (bound 2 h^2 with |f'''| <= 1)."""
    h = 1e-2
    t = _grid(h)
    f = np.sin(t) + 0.5
    np.testing.assert_array_equal(differintegral(f, 0.0, h, "rl"), f)
    np.testing.assert_allclose(
        differintegral(f, 1.0, h, "gl"), np.diff(f, prepend=0.0) / h, rtol=1e-12
    )
    np.testing.assert_allclose(differintegral(f, -1.0, h, "gl"), h * np.cumsum(f), rtol=1e-12)
    d1 = differintegral(f, 1.0, h, "rl")
    assert np.abs(d1[1:] - np.cos(t[1:])).max() < 2 * h**2


def test_two_channels_are_independent():
    """Reference: the operator is linear and acts along axis 0 on each column separately."""
    h = 1e-2
    t = _grid(h)
    f = np.column_stack([np.exp(t), t**2])
    both = differintegral(f, 0.7, h, "caputo")
    np.testing.assert_allclose(both[:, 0], differintegral(f[:, 0], 0.7, h, "caputo"), rtol=1e-13)
    np.testing.assert_allclose(both[:, 1], differintegral(f[:, 1], 0.7, h, "caputo"), rtol=1e-13)
