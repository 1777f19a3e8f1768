"""The figures of one run (paper Figs. 2-9), drawn with :mod:`ros_fdsmc.analysis.figures`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ros_fdsmc.analysis import figures as fig
from ros_fdsmc.core.robot import PRESETS, RobotParams
from ros_fdsmc.sim.result import SimResult


def _params(res: SimResult, robot: str) -> RobotParams:
    p = ((res.scenario or {}).get(robot) or {}).get("params")
    return RobotParams(**p) if p else PRESETS["nominal"]


def run_context(res: SimResult) -> str:
    """What a run is, for figure titles: scenario, controller, placement, dead times, loop.

    E.g. ``"sync-uncertain, fdsmc through-relay, slave L = 15 ms"`` or ``"chaos, L = 15 ms,
    digital loop"``.
    """
    sc = res.scenario or {}
    name = sc.get("scenario", "run")
    m_L = ((sc.get("master") or {}).get("dead_time"))
    if sc.get("slave") is None:
        loop = sc.get("loop", "digital")
        return f"{name}, L = {_ms(m_L)}, {loop} loop"
    ctrl = sc.get("controller") or {}
    kind = ctrl.get("type", "?")
    if kind == "module":
        kind = str(ctrl.get("module", "module")).rsplit(":", 1)[-1]
    s_L = (sc.get("slave") or {}).get("dead_time")
    return (f"{name}, {kind} {ctrl.get('delay_placement', 'through-relay')}, "
            f"slave L = {_ms(s_L)}")


def _ms(v) -> str:
    return "?" if v is None else f"{1e3 * float(v):g} ms"


def change_marks(res: SimResult) -> list[tuple[float, str]]:
    """``(t_k, "name=value, ...")`` per sample with live gain changes (``param_changes``)."""
    h = float(res.t[1] - res.t[0]) if len(res.t) > 1 else 0.0
    by_k: dict[int, list[str]] = {}
    for k, name, value in res.param_changes:
        by_k.setdefault(int(k), []).append(f"{name}={value:g}")
    return [(k * h, ", ".join(v)) for k, v in sorted(by_k.items())]


def run_figures(res: SimResult, out: Path, lyap=None) -> list[tuple[str, str]]:
    """Write the run's PNGs under ``out``; return ``(caption, file name)`` pairs."""
    figs: list[tuple[str, str]] = []

    def add(caption: str, name: str, fn, *args, **kw) -> None:
        fn(*args, out / name, **kw)
        figs.append((caption, name))

    t = res.t
    ctx = run_context(res)
    robots = [("master", res.master)] + ([("slave", res.slave)] if res.slave else [])
    # a section point needs the motion settled: skip the first 10 % of the run (at most 20 s)
    t_settled = min(0.1 * float(t[-1]), 20.0)
    for name, r in robots:
        q1, q2 = r.theta[:, 0], r.theta[:, 1]
        if not (np.isfinite(q1).all() and np.isfinite(q2).all()):
            continue
        add(f"{name}: end-effector path in the workspace (Figs. 2a, 5a)",
            f"{name}_workspace.png", fig.workspace_path, q1, q2, params=_params(res, name),
            title=f"{name} end-effector path\n{ctx}")
        add(f"{name}: time series of link 2 (Fig. 2b)", f"{name}_theta2.png",
            fig.theta2_series, t, q2, title=f"{name} link 2 angle\n{ctx}")
        if t[-1] > 10.0:
            add(f"{name}: reconstructed attractor θ2(t) vs θ2(t − 5 s) (Figs. 3b, 7b)",
                f"{name}_reconstructed.png", fig.reconstructed_attractor, t, q2,
                title=f"{name} reconstructed attractor\n{ctx}")
        add(f"{name}: attractor in joint space (Figs. 4a, 7a)", f"{name}_joint_attractor.png",
            fig.joint_attractor, q1, q2, title=f"{name} joint-space attractor\n{ctx}")
        keep = t >= t_settled
        add(f"{name}: Poincaré map on θ1 = 0.5 rad, from t = {t_settled:g} s (Fig. 4b)",
            f"{name}_poincare.png", fig.poincare_map, t[keep], q1[keep], q2[keep],
            r.dtheta[keep, 1], title=f"{name}: {ctx}")
    if res.slave is not None:
        marks = change_marks(res)
        note = " (dotted: live gain changes)" if marks else ""
        e2 = res.slave.theta[:, 1] - res.master.theta[:, 1]
        if np.isfinite(e2).all():
            add(f"tracking error of link 2 (Figs. 5b, 8a){note}", "tracking_error.png",
                fig.tracking_error, t, e2, marks=marks,
                title=f"link 2 tracking error\n{ctx}")
            sq = res.slave.theta
            if np.isfinite(sq).all():
                add("end-effector paths of master and slave, each with its own links "
                    "(Figs. 2a, 5a)", "workspace_overlay.png", fig.workspace_overlay,
                    (res.master.theta[:, 0], res.master.theta[:, 1]), (sq[:, 0], sq[:, 1]),
                    params_master=_params(res, "master"), params_slave=_params(res, "slave"),
                    title=f"end-effector paths, master and slave\n{ctx}")
        tau = res.slave.tau_app
        if np.isfinite(tau).all():
            add(f"control inputs: torque at the slave's joints (Figs. 6, 8b){note}",
                "control_inputs.png", fig.control_inputs, t, tau, marks=marks,
                title=f"torque at the slave's joints\n{ctx}")
        labels = list(res.diagnostic_labels)
        if "surface1" in labels and np.isfinite(res.diagnostics).all():
            i = labels.index("surface1")
            add("sliding surfaces: whole run (symlog) and steady state (Figs. 6, 9)",
                "sliding_surfaces.png", fig.sliding_surfaces, t, res.diagnostics[:, i:i + 2],
                title=f"sliding surfaces\n{ctx}")
        if "J1_hat" in labels and np.isfinite(res.diagnostics).all():  # afdsmc: pi^(t)
            from ros_fdsmc.analysis.adaptive_figure import base_parameters
            i = labels.index("J1_hat")
            add("adaptive FDSMC: identified base parameters vs the slave's true ones",
                "base_parameters.png", base_parameters, t, res.diagnostics[:, i:i + 5],
                _params(res, "slave").coeffs, title=f"identified base parameters, {ctx}")
    if lyap is not None:
        add("Rosenstein divergence curve and fit", "rosenstein.png", fig.rosenstein_curve,
            lyap.time, lyap.divergence, lyap.fit, lyap.fit_range)
    return figs
