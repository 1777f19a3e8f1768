"""Build the slave controller a scenario names.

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

CONTROLLERS = ("fdsmc", "paper", "pd", "smc", "smc-bl", "dsmc", "afdsmc")
DELAY_PLACEMENTS = ("through-relay", "at-actuator")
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


def controller_config(kind: str, delay_placement: str = "through-relay") -> dict:
    """The slave controller's record for a scenario: type, placement (overrides come from
    the ``controller`` block of the parameter files when the scenario is built)."""
    return {"type": choice("controller", kind, CONTROLLERS),
            "delay_placement": choice("delay_placement", delay_placement, DELAY_PLACEMENTS)}


def resolved_config(scenario) -> FDSMCConfig | SMCConfig | None:
    """The full configuration the scenario's controller runs with (preset + overrides)."""
    ctrl = scenario.controller
    kind = choice("controller", ctrl.get("type", "pd"), CONTROLLERS)
    base = preset(kind, ctrl.get("delay_placement", "through-relay"))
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


def make_controller(scenario) -> SlaveController:
    """Return a fresh controller for ``scenario.controller``."""
    from ros_fdsmc.sim.reference import slave_delay_steps

    cfg = resolved_config(scenario)
    if cfg is None:
        return PDSlaveController(scenario.reference, scenario.master_pd)
    if isinstance(cfg, SMCConfig):
        return SMCController(cfg, NOMINAL, scenario.master.params)
    steps = slave_delay_steps(scenario)
    if cfg.assumed_dead_time is not None and steps > 0:
        steps = whole_periods("assumed_dead_time", cfg.assumed_dead_time,
                              scenario.control_period, minimum=0)
    cls = AFDSMCController if isinstance(cfg, AFDSMCConfig) else FDSMCController
    return cls(cfg, scenario.control_period, scenario.reference, scenario.master_pd,
               model=NOMINAL, master_model=scenario.master.params, delay_steps=steps)
