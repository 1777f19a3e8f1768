"""The in-process reference simulation: the oracle for the node graph.

One control period ``k -> k + 1`` (``t_k = k h``), in this order, exactly as the graph does it:

1. each robot's sample at ``t_k``: state ``x_k`` and ``effort`` = torque applied over
   ``[t_{k-1}, t_k)`` (zero at ``k = 0``);
2. the master's PD computes its command ``u_m[k]`` from ``x_m[k]``; the slave controller computes
   ``u_s[k]`` from both samples;
3. each delay line releases the command of sample ``k - d`` (zero for ``k < d``): that torque is
   held at the joints over ``[t_k, t_{k+1})``; with an uncertain slave delay
   (:mod:`ros_fdsmc.core.delay_model`) the slave's line applies the newest command arrived;
4. RK4 advances each robot over the period with that held torque.

The same functions (:mod:`ros_fdsmc.core`) run inside the graph's nodes, so graph and reference
agree sample for sample.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Callable

import numpy as np

from ros_fdsmc.control.base import SlaveController
from ros_fdsmc.control.tuning import Tuner
from ros_fdsmc.core.delay import DelayLine
from ros_fdsmc.core.delay_model import make_line
from ros_fdsmc.core.integrator import rk4_period
from ros_fdsmc.core.trajectory import pd_torque
from ros_fdsmc.sim.controllers import make_controller
from ros_fdsmc.sim.result import RobotTrace, SimResult
from ros_fdsmc.sim.scenario import Scenario
from ros_fdsmc.sim.schedule import Schedule

Progress = Callable[[int, int], None]


def simulate(scenario: Scenario, controller: SlaveController | None = None,
             progress: Progress | None = None, schedule: Schedule | None = None) -> SimResult:
    """Run ``scenario`` and return its :class:`SimResult`.

    Parameters
    ----------
    scenario : Scenario
        What to run.
    controller : SlaveController, optional
        The slave controller; by default the one ``scenario.controller`` names.
    progress : callable, optional
        Called as ``progress(k, n)`` every 1000 steps.
    schedule : Schedule, optional
        Gain changes: those of sample ``k`` are applied just before the controller's step
        of sample ``k`` (:mod:`ros_fdsmc.sim.schedule`), as the graph's controller node
        applies a live change.
    """
    h = scenario.control_period
    n = scenario.n_steps
    ref, gains = scenario.reference, scenario.master_pd
    m = scenario.master
    cm = m.params.coeffs
    line_m = DelayLine(m.delay_steps)
    xm = (0.0, 0.0, 0.0, 0.0)
    em = (0.0, 0.0)
    # flat arrays of doubles (8 bytes a value), not lists of tuples (about 40 bytes a value)
    rec_m, rec_s, diag = array("d"), array("d"), array("d")
    s = scenario.slave
    if s is not None:
        ctrl = controller if controller is not None else make_controller(
            scenario, keep_history=bool(schedule))
        tuner, changes = (Tuner(ctrl), schedule.by_sample()) if schedule else (None, {})
        cs = s.params.coeffs
        line_s = make_line(scenario.slave_delay, n)
        xs = (0.0, 0.0, 0.0, 0.0)
        es = (0.0, 0.0)
    for k in range(n + 1):
        t = k * h
        um = pd_torque(t, xm, ref, gains)
        am = line_m.push(um)
        rec_m.extend((*xm, *um, *am))
        if s is not None:
            if k in changes:
                tuner.accept(changes[k])
                tuner.apply(k)
            us = ctrl.step(k, t, (*xm, *em), (*xs, *es))
            a_s = line_s.push(us)
            rec_s.extend((*xs, *us, *a_s))
            diag.extend(ctrl.diagnostics)
        if k == n:
            break
        xm = rk4_period(xm, am[0], am[1], cm, h, m.substeps, math)
        em = am
        if s is not None:
            xs = rk4_period(xs, a_s[0], a_s[1], cs, h, s.substeps, math)
            es = a_s
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    t_arr = np.arange(n + 1) * h
    labels = tuple(ctrl.diagnostic_labels) if s is not None else ()
    diag_arr = (np.frombuffer(diag, dtype=float).reshape(n + 1, len(labels)) if s is not None
                else np.zeros((n + 1, 0)))
    return SimResult(t=t_arr, master=_trace(rec_m),
                     slave=_trace(rec_s) if s is not None else None,
                     diagnostics=diag_arr, diagnostic_labels=labels,
                     scenario=scenario.to_dict(),
                     events=dict(ctrl.events) if s is not None else {},
                     param_changes=schedule.rows() if schedule else ())


def _trace(rows: array) -> RobotTrace:
    a = np.frombuffer(rows, dtype=float).reshape(-1, 8)
    return RobotTrace(theta=a[:, 0:2], dtheta=a[:, 2:4], tau_cmd=a[:, 4:6], tau_app=a[:, 6:8])
