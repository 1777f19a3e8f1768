"""Live tuning of a slave controller's gains, without ROS: what may change, validated, applied.

A change is ``{name: value}``. It is validated against the configuration the controller will
have once every change already accepted is applied (so nothing is half-applied: a refused
change leaves everything as it was), and it is applied at a *sample boundary*: just before the
controller's :meth:`step` of sample ``k``, the first sample stepped after the change was
accepted. Graph (the controller node, ``nodes/tuning_params.py``) and reference simulation
(``simulate --schedule``, :mod:`ros_fdsmc.sim.schedule`) call the same :func:`retune`, so a
run with a change at sample ``k`` and the reference with that change in its schedule agree
bit for bit.

Parameter ids (:data:`PARAMETER_IDS`) number the parameters on the change topic
(docs/protocol.md, *Live tuning*); the table is append-only.
"""

from __future__ import annotations

import math
from dataclasses import replace

from ros_fdsmc.control.afdsmc import AFDSMCConfig
from ros_fdsmc.control.fdsmc import FDSMCConfig
from ros_fdsmc.errors import ParameterError

#: The FDSMC's gains that may change while it runs.
FDSMC_TUNABLE = ("lam", "K_s", "K_p", "K_d", "K_f", "phi")
#: The adaptive FDSMC's estimator gains that may change too.
AFDSMC_TUNABLE = ("filter_time", "forgetting", "p_max", "excitation", "bound_low",
                  "bound_high")
#: Parameter id (index) of each tunable name, as on ``/controller/param_changes``.
PARAMETER_IDS = FDSMC_TUNABLE + AFDSMC_TUNABLE


def tunable(ctrl: object) -> dict[str, float]:
    """The names ``ctrl`` can change while running, with their current values (``{}``:
    nothing, e.g. the PD and SMC baselines)."""
    cfg = getattr(ctrl, "cfg", None)
    if not isinstance(cfg, FDSMCConfig) or not hasattr(ctrl, "retune"):
        return {}
    names = FDSMC_TUNABLE + (AFDSMC_TUNABLE if isinstance(cfg, AFDSMCConfig) else ())
    if cfg.integer or not getattr(ctrl, "keep_history", False):
        names = tuple(n for n in names if n != "lam")
    return {n: float(getattr(cfg, n)) for n in names}


def parameter_id(name: str) -> int:
    """Id of ``name`` on the change topic."""
    try:
        return PARAMETER_IDS.index(name)
    except ValueError:
        raise ParameterError(f"`param` = {name!r}; allowed: {', '.join(PARAMETER_IDS)}"
                             ) from None


def parameter_name(pid: float) -> str:
    """Name of the parameter id ``pid`` (a float from the change topic)."""
    if pid != int(pid) or not 0 <= int(pid) < len(PARAMETER_IDS):
        raise ParameterError(f"parameter id {pid!r}; allowed: 0 .. {len(PARAMETER_IDS) - 1}")
    return PARAMETER_IDS[int(pid)]


def checked_config(ctrl: object, base: FDSMCConfig, changes: dict[str, float]) -> FDSMCConfig:
    """``base`` with ``changes``, validated; raises a one-line ParameterError naming the
    parameter and what is allowed (nothing changes then)."""
    allowed = tunable(ctrl)
    for name, value in changes.items():
        if name not in allowed:
            kind = type(ctrl).__name__
            raise ParameterError(f"`{name}` cannot change while {kind} runs; tunable: "
                                 f"{', '.join(allowed) or 'none'}")
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            raise ParameterError(f"`{name}` = {value!r}; allowed: a finite number")
    return replace(base, **{k: float(v) for k, v in changes.items()})


class Tuner:
    """Accepted changes of one controller, waiting for the next sample boundary.

    Parameters
    ----------
    ctrl : SlaveController
        The controller (an FDSMC family one has a ``retune``; others accept nothing).
    """

    def __init__(self, ctrl: object) -> None:
        self.ctrl = ctrl
        self._pending: dict[str, float] = {}
        self._pending_cfg = getattr(ctrl, "cfg", None)

    @property
    def pending(self) -> dict[str, float]:
        """Changes accepted and not yet applied."""
        return dict(self._pending)

    def check(self, changes: dict[str, float]) -> FDSMCConfig:
        """Validate ``changes`` over what is already pending (raises ParameterError)."""
        if not changes:
            return self._pending_cfg
        return checked_config(self.ctrl, self._pending_cfg, changes)

    def accept(self, changes: dict[str, float]) -> None:
        """Validate and queue ``changes`` for the next :meth:`apply`."""
        self._pending_cfg = self.check(changes)
        self._pending.update({k: float(v) for k, v in changes.items()})

    def apply(self, k: int) -> list[tuple[int, str, float]]:
        """Before stepping sample ``k``: apply what is pending; the ``(k, name, value)``
        applied, in :data:`PARAMETER_IDS` order."""
        if not self._pending:
            return []
        self.ctrl.retune(self._pending_cfg)
        rows = [(k, n, self._pending[n]) for n in PARAMETER_IDS if n in self._pending]
        self._pending = {}
        return rows
