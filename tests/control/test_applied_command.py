"""Which command was applied, fitted with the model (control/applied_command.py).

References: the reference simulation's own record of the applied torque (``tau_app``) and the
slave's true parameters. The period equations are exact without sensor noise, so a fit with
the right classes is exact to the trapezoidal rule of one Coriolis term; the bounds below are
that rule's size (measured 3e-7 relative), far from the 1-9 % of a fit with one dead time.
"""

import math

import numpy as np
import pytest

from ros_fdsmc.analysis.adaptive import JITTER, run_case, scenario_for
from ros_fdsmc.control.afdsmc import AFDSMCConfig
from ros_fdsmc.control.applied_command import AppliedCommandEM
from ros_fdsmc.core.regressor import period_regressor
from ros_fdsmc.core.robot import NOMINAL
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim import simulate

NOM = np.asarray(NOMINAL.coeffs)


def _window(relay, noise=None, duration=3.0):
    """A 3 s Eq. 26 run (arrival 'fixed': the data do not depend on the fit under test), its
    last 2 s pushed into a window; returns the window, the true normalised model, the true
    ages (from the applied torque) and the filter pole."""
    sc = scenario_for("eq26", duration=duration, params={"arrival": "fixed"}, relay=relay)
    res = simulate(sc)
    h = sc.control_period
    x = np.hstack([res.slave.theta, res.slave.dtheta])
    if noise is not None:
        x = x + np.random.default_rng(1).standard_normal(x.shape) * noise
    uc, ua = res.slave.tau_cmd, res.slave.tau_app
    em = AppliedCommandEM(2000, 50, h, NOM)
    for k in range(1, len(x)):
        r1, r2 = period_regressor(tuple(x[k - 1]), tuple(x[k]), h)
        em.push(r1, r2, tuple(uc[k - 1]))
    ages = [next(j for j in range(51) if np.array_equal(ua[k - 1], uc[k - 1 - j]))
            for k in range(len(x) - 2000, len(x))]
    true = np.asarray(sc.slave.params.coeffs) / NOM
    return em, true, np.bincount(ages, minlength=51) / 2000, math.exp(-h / 0.02)


def test_jitter_classes_and_model_exact_from_a_biased_start():
    """Uniform 10-20 ms + 5 % loss: from the model 9 % off in beta (what one dead time gave),
    every period's class is the applied command's true age (its histogram equal to the
    record's) and the model exact to 1e-6 (measured 2.8e-7); the single dead time of 13 ms
    explains the window 1e8 times worse (measured 4.4e-4 against 5.2e-13)."""
    em, true, ages, a = _window(JITTER)
    fit = em.fit(true * np.array([1.02, 0.97, 0.915, 1.0, 1.0]), 13, a)
    assert fit.accepted
    assert np.abs(fit.parameters / true - 1).max() <= 1e-6
    assert np.array_equal(fit.ages, ages) and np.count_nonzero(ages) >= 8
    assert fit.cost < 1e-8 * fit.cost_fixed


def test_fixed_dead_time_found_exactly():
    """15 ms fixed: every period classified to age 15, the model exact to 1e-6 (the
    classified fit is the single dead time's), accepted as exact (cost below EXACT of the
    energy, not below half the single dead time's, which it equals)."""
    em, true, ages, a = _window(None)
    assert ages[15] == 1.0
    fit = em.fit(true * np.array([1.02, 0.97, 0.915, 1.0, 1.0]), 15, a)
    assert fit.accepted and fit.ages[15] == 1.0
    assert np.abs(fit.parameters / true - 1).max() <= 1e-6
    assert fit.cost == pytest.approx(fit.cost_fixed, rel=1e-6)


def test_sensor_noise_without_jitter_is_refused():
    """15 ms fixed, noise 1e-5 rad / 1e-3 rad/s: the classes chase the noise (ages spread
    over the whole bank), the fit explains the window barely better than the single dead time
    (measured 0.90 times its cost), so it is not used."""
    em, true, ages, a = _window(None, noise=np.array([1e-5, 1e-5, 1e-3, 1e-3]))
    fit = em.fit(np.ones(5), 15, a)
    assert not fit.accepted
    assert fit.cost > 0.5 * fit.cost_fixed


def test_at_rest_nothing_is_accepted():
    """No motion, no commands: no information, the fit is refused (and does not raise)."""
    em = AppliedCommandEM(300, 20, 1e-3, NOM)
    for _ in range(300):
        em.push((0.0,) * 5, (0.0,) * 5, (0.0, 0.0))
    fit = em.fit(np.ones(5), 15, math.exp(-1e-3 / 0.02))
    assert not fit.accepted and np.all(np.isfinite(fit.parameters))


def test_partial_window_before_it_is_full():
    """Before ``W`` periods the fit runs over those pushed (the first at 0.2 s)."""
    em = AppliedCommandEM(2000, 50, 1e-3, NOM)
    for _ in range(200):
        em.push((1e-4,) * 5, (2e-4,) * 5, (0.1, 0.2))
    assert em.periods == 200 and not em.full


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_jitter_case_meets_the_goal(seed):
    """Eq. 26 slave, uniform 10-20 ms + 5 % loss, bounds not told, 20 s: link-2 RMSE [5, 20] s
    below the required 1e-4 (measured 3.42e-5 / 2.50e-5 for delay seeds 0 / 1; one dead time
    without the classes: 5.9e-4 / 5.7e-4); the model exact at the end (to 1e-5)."""
    r = run_case({"case": "eq26", "relay": dict(JITTER, delay_seed=seed)})
    assert not r["diverged"] and r["rmse_link2"] <= 1e-4
    assert r["param_error_end"] <= 1e-5


def test_options_name_the_parameter():
    """One line naming the parameter (errors.ParameterError)."""
    for field, value in (("classify_window", 0.0), ("classify_every", -0.1),
                         ("arrival", "guess")):
        with pytest.raises(ParameterError, match=f"`{field}`"):
            AFDSMCConfig(**{field: value})
