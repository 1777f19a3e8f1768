"""Build the slave controller a scenario names (the sim layer: it reads a typed Scenario).

``pd``      the slave's own PD on the reference (no synchronisation)
``paper``   FDSMC, the literal reading of the paper (its surface and Eq. 25 gains, sgn, 0.1 s)
``fdsmc``   FDSMC, the project's configuration (position surface, documented gains)
``smc``     classic SMC with sgn; ``smc-bl`` the same with a boundary layer
``dsmc``    integer-order dynamic SMC (the ``fdsmc`` law at integer order)
``afdsmc``  adaptive FDSMC: the model of the law and the predictor identified online

Gains can be overridden from the ``controller`` block of a parameter file
(``controller: ros__parameters: {K_p: ..., lam: ...}``).
"""

from __future__ import annotations

from dataclasses import replace

from ros_fdsmc.control.afdsmc import AFDSMC, AFDSMCConfig, AFDSMCController, afdsmc_config_from
from ros_fdsmc.control.base import SlaveController
from ros_fdsmc.control.fdsmc import PAPER, PROJECT, FDSMCConfig, FDSMCController, config_from
from ros_fdsmc.control.pd import PDSlaveController
from ros_fdsmc.control.smc import SMCConfig, SMCController
from ros_fdsmc.core.robot import NOMINAL
from ros_fdsmc.core.validate import choice, whole_periods
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.scenario import DELAY_PLACEMENTS, Scenario

CONTROLLERS = ("fdsmc", "paper", "pd", "smc", "smc-bl", "dsmc", "afdsmc")
__all__ = ["CONTROLLERS", "DELAY_PLACEMENTS", "controller_config", "make_controller", "preset",
           "predictor_delays", "resolved_config"]
#: Keys of the controller block handled by the scenario, not by the controller's config.
_SCENARIO_KEYS = {"type", "delay_placement"}


def preset(kind: str, delay_placement: str) -> FDSMCConfig | SMCConfig | None:
    """The default configuration of controller ``kind`` for a delay placement."""
    if kind == "paper":
        return PAPER
    if kind == "fdsmc":
        return PROJECT
    if kind == "afdsmc":
        return AFDSMC
    if kind == "dsmc":
        return replace(PROJECT, integer=True)
    if kind == "smc":
        return SMCConfig(switch="sgn")
    if kind == "smc-bl":
        return SMCConfig(switch="sat")
    return None


def controller_config(kind: str, delay_placement: str = "through-relay", module: str = ""
                      ) -> dict:
    """The slave controller's record for a scenario: type, placement (overrides come from
    the ``controller`` block of the parameter files when the scenario is built); a non-empty
    ``module`` (``PATH:CLASS``) is a user's class (:mod:`ros_fdsmc.sim.user_controller`) and
    replaces ``kind``."""
    if module:
        from ros_fdsmc.sim.user_controller import module_config

        return module_config(module, choice("delay_placement", delay_placement,
                                            DELAY_PLACEMENTS))
    return {"type": choice("controller", kind, CONTROLLERS),
            "delay_placement": choice("delay_placement", delay_placement, DELAY_PLACEMENTS)}


def resolved_config(scenario: Scenario) -> FDSMCConfig | SMCConfig | None:
    """The full configuration the scenario's controller runs with (preset + overrides)."""
    ctrl = scenario.controller
    kind = choice("controller", ctrl.get("type", "pd"), CONTROLLERS)
    base = preset(kind, scenario.delay_placement)
    overrides = {k: v for k, v in ctrl.get("params", {}).items() if k not in _SCENARIO_KEYS}
    if base is None:
        if overrides:
            raise ParameterError(f"controller 'pd' takes no parameters; got {sorted(overrides)}")
        return None
    if isinstance(base, AFDSMCConfig):
        return afdsmc_config_from(base, overrides)
    if isinstance(base, FDSMCConfig):
        return config_from(base, overrides)
    known = set(base.__dataclass_fields__)
    if set(overrides) - known:
        raise ParameterError(f"unknown SMC parameter(s) {sorted(set(overrides) - known)}; "
                             f"known: {sorted(known)}")
    return replace(base, **overrides)


def predictor_delays(cfg: FDSMCConfig, delay_steps: int, h: float
                     ) -> tuple[int, tuple[int, int] | None]:
    """The delay (periods) an FDSMC/DSMC predictor is built for, and the bounds it is told.

    Parameters
    ----------
    cfg : FDSMCConfig
        The controller's configuration (``assumed_dead_time``, ``delay_min``/``delay_max``).
    delay_steps : int
        Controller-to-joint delay of the scenario (periods; 0 at the actuator).
    h : float
        Control period (s).

    Returns
    -------
    steps : int
        ``assumed_dead_time`` in periods if given (and ``delay_steps > 0``), else
        ``delay_steps``.
    bounds : (int, int) or None
        ``(delay_min, delay_max)`` in periods when the configuration gives them and
        ``steps > 0`` (the predictor then works over the newest-arrival rule).
    """
    steps = delay_steps
    if cfg.assumed_dead_time is not None and steps > 0:
        steps = whole_periods("assumed_dead_time", cfg.assumed_dead_time, h, minimum=0)
    bounds = None
    if cfg.delay_min is not None and steps > 0:
        bounds = (whole_periods("delay_min", cfg.delay_min, h),
                  whole_periods("delay_max", cfg.delay_max, h))
    return steps, bounds


def make_controller(scenario: Scenario, keep_history: bool = False) -> SlaveController:
    """Return a fresh controller for ``scenario.controller``; ``keep_history``: an FDSMC
    keeps its operators' input history, so that a live ``lam`` change is exact
    (:mod:`ros_fdsmc.control.tuning`)."""
    if scenario.controller.get("type") == "module":
        from ros_fdsmc.sim.user_controller import make_user_controller

        return make_user_controller(scenario)
    cfg = resolved_config(scenario)
    if cfg is None:
        return PDSlaveController(scenario.reference, scenario.master_pd)
    if isinstance(cfg, SMCConfig):
        return SMCController(cfg, NOMINAL, scenario.master.params)
    steps, bounds = predictor_delays(cfg, scenario.slave_delay_steps, scenario.control_period)
    if isinstance(cfg, AFDSMCConfig):
        if bounds is not None:
            raise ParameterError("controller 'afdsmc' assumes a fixed dead time: it takes no "
                                 "`delay_min`/`delay_max` (use 'fdsmc' or 'dsmc' with bounds)")
        return AFDSMCController(cfg, scenario.control_period, scenario.reference,
                                scenario.master_pd, model=NOMINAL,
                                master_model=scenario.master.params, delay_steps=steps,
                                keep_history=keep_history)
    return FDSMCController(cfg, scenario.control_period, scenario.reference, scenario.master_pd,
                           model=NOMINAL, master_model=scenario.master.params,
                           delay_steps=steps, delay_bounds=bounds, keep_history=keep_history)
