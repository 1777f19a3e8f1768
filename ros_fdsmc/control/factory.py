"""Build the slave controller a scenario names."""

from __future__ import annotations

from ros_fdsmc.control.base import SlaveController
from ros_fdsmc.control.pd import PDSlaveController
from ros_fdsmc.core.validate import choice

CONTROLLERS = ("pd",)
DELAY_PLACEMENTS = ("through-relay", "at-actuator")


def controller_config(kind: str, delay_placement: str = "through-relay",
                      param_files: list | None = None) -> dict:
    """The slave controller's configuration record for a scenario."""
    return {"type": choice("controller", kind, CONTROLLERS),
            "delay_placement": choice("delay_placement", delay_placement, DELAY_PLACEMENTS)}


def make_controller(scenario) -> SlaveController:
    """Return a fresh controller for ``scenario.controller`` (``{"type": ...}``)."""
    kind = choice("controller", scenario.controller.get("type", "pd"), CONTROLLERS)
    if kind == "pd":
        return PDSlaveController(scenario.reference, scenario.master_pd)
    raise AssertionError(kind)  # pragma: no cover
