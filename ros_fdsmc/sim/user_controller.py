"""A user's slave controller class, loaded from a Python file (``--controller-module PATH:CLASS``).

The class implements the step interface of :class:`ros_fdsmc.control.base.SlaveController`
(``docs/controller.md``, *Your own controller class*). It runs in the reference simulation
(``ros-fdsmc simulate --controller-module``) and, unchanged, in the graph's controller node
(``ros-fdsmc run --controller-module``): the scenario's controller record is
``{"type": "module", "module": "/abs/path.py:CLASS", "delay_placement": ...}`` and
:func:`ros_fdsmc.sim.controllers.make_controller` builds it through :func:`make_user_controller`.
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
from pathlib import Path
from typing import Any

from ros_fdsmc.control.base import SlaveController
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.scenario import Scenario

#: ``controller["type"]`` of a user's controller class.
MODULE_TYPE = "module"
_OPTION = "`--controller-module`"


def parse_spec(spec: str) -> tuple[Path, str]:
    """``"PATH:CLASS"`` -> (absolute path, class name).

    Raises
    ------
    ParameterError
        Not of the form ``PATH:CLASS``, or no such ``.py`` file.
    """
    path, sep, name = str(spec).rpartition(":")
    if not sep or not path or not name.isidentifier():
        raise ParameterError(f"{_OPTION} = {spec!r} must be PATH:CLASS (a Python file and the "
                             "name of a class in it)")
    p = Path(path).expanduser().resolve()
    if p.suffix != ".py" or not p.is_file():
        raise ParameterError(f"{_OPTION} = {spec!r}: no Python file {p}")
    return p, name


def normalise_spec(spec: str) -> str:
    """``spec`` with an absolute path, validated by loading its class (:func:`load_class`)."""
    load_class(spec)
    p, name = parse_spec(spec)
    return f"{p}:{name}"


def load_class(spec: str) -> type:
    """Import the file of ``spec`` (once per path) and return its class.

    Raises
    ------
    ParameterError
        The file fails to import, has no such class, or the class has no ``step``.
    """
    path, name = parse_spec(spec)
    mod_name = "_fdsmc_user_" + hashlib.sha1(str(path).encode()).hexdigest()[:12]
    module = sys.modules.get(mod_name)
    if module is None:
        loader_spec = importlib.util.spec_from_file_location(mod_name, path)
        module = importlib.util.module_from_spec(loader_spec)
        try:
            loader_spec.loader.exec_module(module)
        except Exception as exc:  # the user's code: any error is a bad module
            raise ParameterError(f"{_OPTION} = {spec!r}: importing {path} failed: "
                                 f"{type(exc).__name__}: {exc}") from exc
        sys.modules[mod_name] = module
    cls = getattr(module, name, None)
    if not isinstance(cls, type):
        raise ParameterError(f"{_OPTION} = {spec!r}: {path.name} defines no class {name!r}")
    if not callable(getattr(cls, "step", None)):
        raise ParameterError(f"{_OPTION} = {spec!r}: class {name!r} has no method "
                             "step(k, t, master, slave)")
    return cls


def make_user_controller(scenario: Scenario) -> SlaveController:
    """The user's controller for ``scenario`` (controller record of type ``module``).

    The class is called with keyword arguments only: ``control_period`` (s), ``reference``
    (:class:`~ros_fdsmc.core.trajectory.ReferenceTrajectory`), ``master_pd``
    (:class:`~ros_fdsmc.core.trajectory.PDGains`), ``delay_steps`` (controller-to-joint delay,
    periods) and ``params`` (dict: the ``controller`` block of the parameter files). A class
    without ``diagnostic_labels``, ``diagnostics`` or ``events`` gets ``()``, ``()``, ``{}``.
    """
    spec = scenario.controller["module"]
    cls = load_class(spec)
    try:
        ctrl = cls(control_period=scenario.control_period, reference=scenario.reference,
                   master_pd=scenario.master_pd, delay_steps=scenario.slave_delay_steps,
                   params=dict(scenario.controller.get("params", {})))
    except ParameterError:
        raise
    except Exception as exc:  # the user's constructor
        raise ParameterError(f"{_OPTION} = {spec!r}: constructing {cls.__name__} failed: "
                             f"{type(exc).__name__}: {exc}") from exc
    for attr, default in (("diagnostic_labels", ()), ("events", {})):
        if not hasattr(ctrl, attr):
            setattr(ctrl, attr, default)
    if not hasattr(ctrl, "diagnostics"):
        ctrl.diagnostics = ()
    try:
        ctrl.step = checked_step(ctrl, spec)
    except AttributeError as exc:  # __slots__ or a read-only step: no check possible
        raise ParameterError(f"{_OPTION} = {spec!r}: {cls.__name__}.step cannot be wrapped "
                             f"for checking ({exc})") from None
    return ctrl


def checked_step(ctrl: Any, spec: str):
    """``ctrl.step`` wrapped so that a fault names the class, the sample and the fault.

    The wrapper calls the user's ``step(k, t, master, slave)`` and returns its torque as a
    tuple of 2 floats; the reference simulation and the graph's controller node both call it,
    so ``simulate`` and ``run`` report the same line. Faults: ``step`` raising, returning
    anything but 2 finite real numbers (None, strings, another length), or
    ``diagnostics`` whose length differs from ``diagnostic_labels``.

    Raises
    ------
    ParameterError
        ``--controller-module = SPEC: CLASS.step at sample k (t = ... s) <fault>``.
    """
    import math
    from numbers import Real

    step = ctrl.step
    cls = type(ctrl).__name__
    n_labels = len(tuple(getattr(ctrl, "diagnostic_labels", ())))

    def fault(k: int, t: float, what: str) -> ParameterError:
        return ParameterError(f"{_OPTION} = {spec!r}: {cls}.step at sample {k} (t = {t!r} s) "
                              f"{what}")

    def checked(k: int, t: float, master, slave) -> tuple[float, float]:
        try:
            u = step(k, t, master, slave)
        except Exception as exc:  # the user's code: any error is its fault
            raise fault(k, t, f"raised {type(exc).__name__}: {exc}") from exc
        try:
            out = tuple(u)
        except TypeError:
            out = None
        if (out is None or len(out) != 2
                or not all(isinstance(v, Real) and not isinstance(v, bool) for v in out)):
            raise fault(k, t, f"returned {_short(u)}; allowed: 2 real numbers (torques, "
                              "N*m)")
        out = (float(out[0]), float(out[1]))
        if not (math.isfinite(out[0]) and math.isfinite(out[1])):
            raise fault(k, t, f"returned {out!r}; allowed: 2 finite numbers (N*m)")
        try:
            n_diag = len(ctrl.diagnostics)
        except TypeError:
            n_diag = -1
        if n_diag != n_labels:
            raise fault(k, t, f"left diagnostics {_short(ctrl.diagnostics)}; allowed: "
                              f"{n_labels} numbers, one per diagnostic_labels")
        return out

    return checked


def _short(value: Any) -> str:
    """``repr`` cut to one short line for an error message."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 80 else text[:77] + "..."


def module_config(spec: str, delay_placement: str) -> dict[str, Any]:
    """The scenario's controller record for ``spec`` (validated, absolute path)."""
    return {"type": MODULE_TYPE, "module": normalise_spec(spec),
            "delay_placement": delay_placement}
