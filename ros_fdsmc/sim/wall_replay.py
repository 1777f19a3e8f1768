"""Exact replay of a wall-clock run from the schedule its nodes recorded (no rclpy, no bag).

A wall-clock run (``ros-fdsmc run --clock wall``, docs/wallclock.md) is not a function of its
parameters: which sample each controller step used and which command each simulator step
applied depend on the network and the scheduler. Each node records exactly that, per tick
(:data:`~ros_fdsmc.core.wall_clock.SCHEDULE_COLUMNS`); given those choices, every value is a
function of the parameters again. :func:`replay` recomputes the run with the very cores the
nodes call, in an order the recorded choices allow:

* master / slave sample ``k + 1`` = ``rk4_period(x_k, tau)``, ``tau`` = the command
  ``j_cmd[k]`` of its controller (zero for ``-1``), which becomes the sample's ``effort``;
* master PD command ``i`` = ``pd_torque(t_i, sample k_master[i])``;
* slave command ``i`` = ``controller.step(i, t_i, sample k_master[i], sample k_slave[i])``
  (a sample ``-1``: :data:`~ros_fdsmc.core.wall_clock.ZERO_SAMPLE`), live gain changes of
  sample ``i`` applied just before, as the controller node applies them.

So a replay equals the recording bit for bit, or names the first sample where it does not.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Mapping

import numpy as np

from ros_fdsmc.control.tuning import Tuner
from ros_fdsmc.core.integrator import rk4_period
from ros_fdsmc.core.trajectory import pd_torque
from ros_fdsmc.core.wall_clock import SCHEDULE_COLUMNS, ZERO_SAMPLE
from ros_fdsmc.errors import DataError
from ros_fdsmc.sim.controllers import make_controller
from ros_fdsmc.sim.result import RobotTrace, SimResult
from ros_fdsmc.sim.scenario import Scenario
from ros_fdsmc.sim.schedule import Schedule

#: The schedule column each stream's choice is read from: node -> (kind, columns).
_CHOICES = {"master": ("robot", ("j_cmd",)), "slave": ("robot", ("j_cmd",)),
            "master_pd": ("master_pd", ("k_master",)),
            "controller": ("controller", ("k_master", "k_slave"))}


def choices(scenario: Scenario, schedules: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The recorded choices per node, as int arrays of shape (n + 1, c), checked.

    Parameters
    ----------
    schedules : mapping
        Node name -> its schedule rows (``k``, ``late_ns``, then the kind's columns).

    Raises
    ------
    DataError
        A node's schedule is missing, has a row count other than ``n + 1``, repeated or
        missing ticks, or an index outside ``-1 .. n``.
    """
    n = scenario.n_steps
    nodes = ["master", "master_pd"] + (["slave", "controller"] if scenario.slave else [])
    out = {}
    for node in nodes:
        kind, cols = _CHOICES[node]
        rows = schedules.get(node)
        if rows is None:
            raise DataError(f"no schedule of node {node!r}: not a wall-clock recording, or "
                            f"the /{node}/schedule topic was not recorded")
        rows = np.asarray(rows, dtype=float)
        all_cols = ("k", "late_ns", *SCHEDULE_COLUMNS[kind])
        if rows.ndim != 2 or rows.shape[1] != len(all_cols):
            raise DataError(f"schedule of {node!r}: shape {rows.shape}, expected (n + 1, "
                            f"{len(all_cols)}) columns {all_cols}")
        order = np.argsort(rows[:, 0], kind="stable")
        rows = rows[order]
        if len(rows) != n + 1 or not np.array_equal(rows[:, 0], np.arange(n + 1)):
            raise DataError(f"schedule of {node!r}: ticks {len(rows)} rows, expected each of "
                            f"0 .. {n} once (the recording is incomplete)")
        sel = rows[:, [all_cols.index(c) for c in cols]]
        if (sel < -1).any() or (sel > n).any() or (sel != np.rint(sel)).any():
            raise DataError(f"schedule of {node!r}: an input index outside -1 .. {n}")
        out[node] = sel.astype(np.int64)
    return out


def replay(scenario: Scenario, schedules: Mapping[str, np.ndarray],
           gain_changes: Schedule | None = None) -> SimResult:
    """Recompute a wall-clock run from its nodes' schedules.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (rebuilt from the bag's run configuration).
    schedules : mapping
        Node name -> schedule rows (see :func:`choices`).
    gain_changes : Schedule, optional
        The live gain changes the controller applied (the bag's ``param_changes``).

    Returns
    -------
    SimResult
        Samples ``0 .. n`` of each robot (``tau_app``: the torque held over ``[t_k,
        t_(k+1))``, zero at ``k = n``), the commands per controller step.

    Raises
    ------
    DataError
        The schedule is inconsistent (a step uses a sample or command that could not exist
        yet, i.e. no order of the steps satisfies it).
    """
    ch = choices(scenario, schedules)
    h, n = scenario.control_period, scenario.n_steps
    ref, gains = scenario.reference, scenario.master_pd
    robots = {"master": (scenario.master, ch["master"][:, 0], "master_pd")}
    if scenario.slave is not None:
        robots["slave"] = (scenario.slave, ch["slave"][:, 0], "controller")
        ctrl = make_controller(scenario, keep_history=bool(gain_changes))
        tuner, changes = ((Tuner(ctrl), gain_changes.by_sample()) if gain_changes
                          else (None, {}))
    samples = {r: [ZERO_SAMPLE] for r in robots}
    cmds: dict[str, list] = {"master_pd": [], "controller": []}
    diag = array("d")
    while True:
        progress = False
        pd_k = ch["master_pd"][:, 0]
        while (i := len(cmds["master_pd"])) <= n and pd_k[i] < len(samples["master"]):
            x = samples["master"][pd_k[i]] if pd_k[i] >= 0 else ZERO_SAMPLE
            cmds["master_pd"].append(pd_torque(i * h, x, ref, gains))
            progress = True
        if scenario.slave is not None:
            ck = ch["controller"]
            while ((i := len(cmds["controller"])) <= n and ck[i, 0] < len(samples["master"])
                   and ck[i, 1] < len(samples["slave"])):
                m = samples["master"][ck[i, 0]] if ck[i, 0] >= 0 else ZERO_SAMPLE
                s = samples["slave"][ck[i, 1]] if ck[i, 1] >= 0 else ZERO_SAMPLE
                if i in changes:
                    tuner.accept(changes[i])
                    tuner.apply(i)
                cmds["controller"].append(ctrl.step(i, i * h, m, s))
                diag.extend(ctrl.diagnostics)
                progress = True
        for r, (setup, j_cmd, source) in robots.items():
            got, src = samples[r], cmds[source]
            while (k := len(got) - 1) < n and j_cmd[k] < len(src):
                tau = src[j_cmd[k]] if j_cmd[k] >= 0 else (0.0, 0.0)
                x = rk4_period(got[k][:4], tau[0], tau[1], setup.params.coeffs, h,
                               setup.substeps, math)
                got.append((*x, *tau))
                progress = True
        done = all(len(samples[r]) == n + 1 for r in robots) and all(
            len(c) == n + 1 for name, c in cmds.items() if name in ch)
        if done:
            break
        if not progress:
            raise DataError("the schedule is not causal: " + _stuck(samples, cmds, ch, robots))
    return _result(scenario, samples, cmds, robots, diag,
                   tuple(ctrl.diagnostic_labels) if scenario.slave is not None else (),
                   gain_changes)


def _stuck(samples, cmds, ch, robots) -> str:
    parts = [f"{r} sample {len(samples[r])} waits for command "
             f"{ch[r][len(samples[r]) - 1, 0]} of {src} (has {len(cmds[src])})"
             for r, (_s, _j, src) in robots.items() if len(samples[r]) <= len(ch[r]) - 1]
    return "; ".join(parts) or "no step can be taken"


def _result(scenario, samples, cmds, robots, diag, labels, gain_changes) -> SimResult:
    n = scenario.n_steps
    traces = {}
    for r, (_setup, _j, source) in robots.items():
        a = np.asarray(samples[r], dtype=float)
        src = np.asarray(cmds[source], dtype=float).reshape(-1, 2)
        held = np.zeros((n + 1, 2))
        held[:n] = a[1:, 4:6]  # the effort of sample k + 1 is the torque held over [k, k+1)
        traces[r] = RobotTrace(theta=a[:, 0:2], dtheta=a[:, 2:4], tau_cmd=src, tau_app=held)
    d = (np.frombuffer(diag, dtype=float).reshape(n + 1, len(labels)) if labels
         else np.zeros((n + 1, 0)))
    return SimResult(t=np.arange(n + 1) * scenario.control_period, master=traces["master"],
                     slave=traces.get("slave"), diagnostics=d, diagnostic_labels=labels,
                     scenario=scenario.to_dict(),
                     param_changes=gain_changes.rows() if gain_changes else ())


#: Keys of the run configuration that are not the scenario's (``launch.commands.run_config``).
_NOT_SCENARIO = ("protocol_version", "graph")


def scenario_of_run_config(cfg: dict) -> Scenario:
    """The scenario a wall-clock bag was recorded with, rebuilt from its ``graph`` options;
    checked against the stored scenario (parameter files changed since: refused)."""
    import json

    from ros_fdsmc.sim.controllers import controller_config
    from ros_fdsmc.sim.scenario import build_scenario

    graph = cfg.get("graph") or {}
    if graph.get("clock", "lockstep") != "wall":
        raise DataError("the bag is not a wall-clock recording (clock "
                        f"{graph.get('clock', 'lockstep')!r}): a lockstep run is a function of "
                        "its parameters; `simulate` with them reproduces it")
    ctrl = controller_config(graph["controller"], graph["delay_placement"],
                             graph.get("controller_module") or "")
    sc = build_scenario(graph["scenario"], param_files=list(graph.get("params") or ()),
                        duration=graph["duration"], L=graph.get("L"), controller=ctrl,
                        delay=dict(graph.get("delay") or ()))
    stored = {k: v for k, v in cfg.items() if k not in _NOT_SCENARIO}
    rebuilt = json.loads(json.dumps(sc.to_dict(), sort_keys=True, default=str))
    if rebuilt != stored:
        diff = sorted(k for k in set(stored) | set(rebuilt) if stored.get(k) != rebuilt.get(k))
        raise DataError(f"the scenario rebuilt from the bag's options differs from the one "
                        f"recorded in {', '.join(diff)} (a parameter file changed since?)")
    return sc
