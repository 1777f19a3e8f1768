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
    robots = [("master", res.master)] + ([("slave", res.slave)] if res.slave else [])
    for name, r in robots:
        q1, q2 = r.theta[:, 0], r.theta[:, 1]
        if not (np.isfinite(q1).all() and np.isfinite(q2).all()):
            continue
        add(f"{name}: end-effector path in the workspace (Figs. 2a, 5a)",
            f"{name}_workspace.png", fig.workspace_path, q1, q2, params=_params(res, name),
            title=f"{name} end-effector path")
        add(f"{name}: time series of link 2 (Fig. 2b)", f"{name}_theta2.png",
            fig.theta2_series, t, q2)
        if t[-1] > 10.0:
            add(f"{name}: reconstructed attractor θ2(t) vs θ2(t − 5 s) (Figs. 3b, 7b)",
                f"{name}_reconstructed.png", fig.reconstructed_attractor, t, q2)
        add(f"{name}: attractor in joint space (Figs. 4a, 7a)", f"{name}_joint_attractor.png",
            fig.joint_attractor, q1, q2)
        add(f"{name}: Poincaré map on θ1 = 0.5 rad (Fig. 4b)", f"{name}_poincare.png",
            fig.poincare_map, t, q1, q2, r.dtheta[:, 1])
    if res.slave is not None:
        marks = change_marks(res)
        note = " (dotted: live gain changes)" if marks else ""
        e2 = res.slave.theta[:, 1] - res.master.theta[:, 1]
        if np.isfinite(e2).all():
            add(f"tracking error of link 2 (Figs. 5b, 8a){note}", "tracking_error.png",
                fig.tracking_error, t, e2, marks=marks)
        tau = res.slave.tau_app
        if np.isfinite(tau).all():
            add(f"control inputs: torque at the slave's joints (Figs. 6, 8b){note}",
                "control_inputs.png", fig.control_inputs, t, tau, marks=marks)
        labels = list(res.diagnostic_labels)
        if "surface1" in labels and np.isfinite(res.diagnostics).all():
            i = labels.index("surface1")
            add("sliding surfaces (Figs. 6, 9)", "sliding_surfaces.png", fig.sliding_surfaces,
                t, res.diagnostics[:, i:i + 2])
        if "J1_hat" in labels and np.isfinite(res.diagnostics).all():  # afdsmc: pi^(t)
            from ros_fdsmc.analysis.adaptive_figure import base_parameters
            i = labels.index("J1_hat")
            add("adaptive FDSMC: identified base parameters vs the slave's true ones",
                "base_parameters.png", base_parameters, t, res.diagnostics[:, i:i + 5],
                _params(res, "slave").coeffs)
    if lyap is not None:
        add("Rosenstein divergence curve and fit", "rosenstein.png", fig.rosenstein_curve,
            lyap.time, lyap.divergence, lyap.fit, lyap.fit_range)
    return figs
