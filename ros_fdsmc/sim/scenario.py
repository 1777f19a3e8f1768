"""Scenarios: every number a run depends on, built from the parameter files.

A :class:`Scenario` is a frozen, validated description of one run (robots, dead times, timing,
reference, slave controller). The reference simulation, the node graph and the bag's stored
run configuration are all built from it, so a run and its reference are one flag apart.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any

from ros_fdsmc.core.delay_model import DelayModel, delay_model_from
from ros_fdsmc.core.params_file import ParamSet
from ros_fdsmc.core.robot import PRESETS, RobotParams
from ros_fdsmc.core.trajectory import PDGains, ReferenceTrajectory
from ros_fdsmc.core.validate import choice, non_negative, positive, positive_int, whole_periods
from ros_fdsmc.errors import ParameterError

SCENARIOS = ("chaos", "sync-nominal", "sync-uncertain")
#: Where the slave controller's torque enters: through the slave's dead time, or at once.
DELAY_PLACEMENTS = ("through-relay", "at-actuator")
#: Default dead time of the single robot of the ``chaos`` scenario (s).
CHAOS_DEFAULT_L = 0.015


@dataclass(frozen=True)
class RobotSetup:
    """One robot: its model, its dead time and its integrator settings.

    Parameters
    ----------
    name : str
        ``master`` or ``slave``.
    params : RobotParams
        Physical parameters.
    dead_time : float
        ``L`` (s), a whole number of control periods.
    delay_steps : int
        ``L / h``.
    substeps : int
        RK4 steps per control period.
    delay : DelayModel, optional
        The relay's delay model (the slave's: ``relay_slave.delay_*``); ``None`` = fixed
        ``delay_steps``.
    """

    name: str
    params: RobotParams
    dead_time: float
    delay_steps: int
    substeps: int = 1
    delay: DelayModel | None = None

    def __post_init__(self) -> None:
        # a fixed model's delay *is* the dead time: keep it so when the dead time is replaced
        # (``dataclasses.replace(setup, dead_time=..., delay_steps=...)``, as the atlas does)
        d = self.delay
        if d is not None and d.kind == "fixed" and (d.d_min, d.d_max) != (self.delay_steps,) * 2:
            object.__setattr__(self, "delay", dataclasses.replace(
                d, d_min=self.delay_steps, d_max=self.delay_steps))


@dataclass(frozen=True)
class Scenario:
    """Everything one run depends on (see module docstring).

    ``delay_placement`` (one of :data:`DELAY_PLACEMENTS`) says where the slave controller's
    torque enters; :attr:`slave_delay_steps` is the resulting controller-to-joint delay. The
    ``controller`` record keeps the same value under ``"delay_placement"`` (stored runs).
    """

    name: str
    control_period: float
    duration: float
    n_steps: int
    reference: ReferenceTrajectory
    master_pd: PDGains
    master: RobotSetup
    slave: RobotSetup | None
    controller: dict[str, Any] = field(default_factory=dict)
    params: dict[str, dict[str, Any]] = field(default_factory=dict, compare=False)
    delay_placement: str = "through-relay"

    def __post_init__(self) -> None:
        choice("delay_placement", self.delay_placement, DELAY_PLACEMENTS)

    @property
    def slave_delay_steps(self) -> int:
        """Delay (control periods) between the slave controller and the slave's joints.

        ``through-relay`` (default): the slave's dead time. ``at-actuator``: zero — the paper's
        assumption that the torque at the joints, ``T_s``, is what the controller designs.
        """
        if self.slave is None:
            raise ParameterError(f"scenario {self.name!r} has no slave")
        return 0 if self.delay_placement == "at-actuator" else self.slave.delay_steps

    @property
    def slave_delay(self) -> DelayModel:
        """The delay model between the slave controller and the slave's joints (periods)."""
        d = self.slave_delay_steps
        model = self.slave.delay if self.slave is not None else None
        return model if model is not None and d > 0 else DelayModel("fixed", d, d)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able record of the scenario (stored with every run)."""
        def robot(r: RobotSetup | None):
            if r is None:
                return None
            out = {"params": r.params.as_dict(), "dead_time": r.dead_time,
                   "delay_steps": r.delay_steps, "substeps": r.substeps}
            if r.delay is not None:
                out["delay"] = r.delay.to_dict(self.control_period)
            return out
        return {
            "scenario": self.name, "control_period": self.control_period,
            "duration": self.duration, "n_steps": self.n_steps,
            "reference": {"amplitude": self.reference.amplitude, "omega": self.reference.omega},
            "master_pd": {"K_p": self.master_pd.K_p, "K_d": self.master_pd.K_d},
            "master": robot(self.master), "slave": robot(self.slave),
            "controller": dict(self.controller), "params": self.params,
        }


def robot_params_from(node: dict[str, Any], node_name: str) -> RobotParams:
    """Build :class:`RobotParams` from a node's parameters (``preset`` then overrides)."""
    preset = choice(f"{node_name}.preset", node.get("preset", "nominal"), PRESETS)
    base = PRESETS[preset].as_dict()
    for key in base:
        if key in node:
            base[key] = node[key]
    try:
        return RobotParams(**base)
    except ParameterError as exc:
        raise ParameterError(f"{node_name}: {exc}") from None


def _robot(ps: ParamSet, name: str, h: float, dead_time: float | None) -> RobotSetup:
    node = ps.for_node(name)
    relay = ps.for_node(f"relay_{name}")
    L = relay.get("dead_time") if dead_time is None else dead_time
    if L is None:
        raise ParameterError(f"`relay_{name}.dead_time` is missing from the parameter files")
    pname = f"relay_{name}.dead_time" if dead_time is None else "L"
    d = whole_periods(pname, L, h, minimum=0)
    delay = delay_model_from(relay, d, h, f"relay_{name}") if name == "slave" else None
    return RobotSetup(name=name, params=robot_params_from(node, name), dead_time=d * h,
                      delay_steps=d,
                      substeps=positive_int(f"{name}.substeps", node.get("substeps", 1)),
                      delay=delay)


def build_scenario(name: str = "sync-nominal", *,
                   param_files: list[str | os.PathLike] | None = None,
                   duration: float = 20.0, L: float | None = None,
                   controller: dict[str, Any] | None = None,
                   control_period: float | None = None,
                   delay: dict[str, Any] | None = None) -> Scenario:
    """Build and validate a scenario.

    Parameters
    ----------
    name : {'chaos', 'sync-nominal', 'sync-uncertain'}
        ``chaos``: one robot under delayed PD (the master slot), dead time ``L`` (default
        15 ms). ``sync-*``: master (5 ms) and slave (15 ms), the slave nominal or uncertain.
    param_files : list of path, optional
        Parameter files merged on top of ``msgs_config/params/default.yaml`` (and of
        ``uncertain.yaml`` for ``sync-uncertain``).
    duration : float
        Simulated time (s), a whole number of control periods.
    L : float, optional
        Dead time (s) of the ``chaos`` robot, or of the master for ``sync-*`` scenarios.
    controller : dict, optional
        Slave controller configuration (``{"type": "pd"}`` by default).
    control_period : float, optional
        Overrides ``control_period`` of the files (s).
    delay : dict, optional
        Overrides of the slave relay's delay model: ``delay_model``, ``delay_min``,
        ``delay_max``, ``delay_loss``, ``delay_trace``, ``delay_seed`` (s; see
        :mod:`ros_fdsmc.core.delay_model`); ``None`` values are ignored.
    """
    name = choice("scenario", name, SCENARIOS)
    from ros_fdsmc.core.params_file import config_dir

    files: list[str | os.PathLike] = []
    if name == "sync-uncertain":
        files.append(config_dir() / "params" / "uncertain.yaml")
    files.extend(param_files or [])
    ps = ParamSet.load(files)
    overrides = {k: v for k, v in (delay or {}).items() if v is not None}
    if overrides:
        ps.set("relay_slave", **overrides)
    g = ps.for_node("master")
    h = positive("control_period", g.get("control_period", 0.001) if control_period is None
                 else control_period)
    duration = positive("duration", duration)
    n = whole_periods("duration", duration, h, minimum=1)
    ref = ReferenceTrajectory(g.get("reference_amplitude", math.pi / 4),
                              g.get("reference_omega", math.pi / 2))
    pd = ps.for_node("master_pd")
    gains = PDGains(pd.get("K_p", 4.0), pd.get("K_d", 4.0))
    if name == "chaos":
        if L is None:
            L = CHAOS_DEFAULT_L
        non_negative("L", L)
        master = _robot(ps, "master", h, L)
        slave = None
    else:
        if L is not None:
            non_negative("L", L)
        master = _robot(ps, "master", h, L)
        slave = _robot(ps, "slave", h, None)
    ctrl = {"type": "pd"} if controller is None else dict(controller)
    placement = choice("delay_placement", ctrl.get("delay_placement", "through-relay"),
                       DELAY_PLACEMENTS)
    ctrl["params"] = dict(ps.nodes.get("controller", {}))
    if slave is None and overrides and overrides.get("delay_model", "fixed") != "fixed":
        raise ParameterError("`delay_model` applies to the slave's relay: sync scenarios only")
    if (placement == "at-actuator" and slave is not None and slave.delay is not None
            and not slave.delay.is_fixed):
        raise ParameterError(f"`relay_slave.delay_model` = {slave.delay.kind!r} (loss "
                             f"{slave.delay.loss!r}) needs delay_placement through-relay")
    return Scenario(name=name, control_period=h, duration=n * h, n_steps=n, reference=ref,
                    master_pd=gains, master=master, slave=slave, controller=ctrl,
                    params=ps.as_dict(), delay_placement=placement)


def slave_delay_steps(scenario: Scenario) -> int:
    """:attr:`Scenario.slave_delay_steps` as a function (for callers holding a scenario)."""
    return scenario.slave_delay_steps
