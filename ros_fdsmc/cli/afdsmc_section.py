"""The adaptive FDSMC's part of ``ros-fdsmc reproduce`` (its target table and figure)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

#: (case name, required link-2 RMSE [5, 20] s (rad), goal) the adaptive FDSMC was built to.
TARGETS = {"nominal": (2e-5, 1e-5), "eq26": (1e-4, 3e-5), "eq26, assumed 13 ms": (1e-3, 1e-4),
           "eq26, assumed 17 ms": (1e-3, 1e-4), "eq26, noise": (1e-3, 3e-4),
           "eq26, true 19 ms, start 15 ms": (1e-4, 3e-5),
           "eq26, uniform 10-20 ms + 5 % loss, not told": (1e-4, 3e-5),
           "box, 95th percentile": (3e-4, 1e-4)}


def _g(v) -> str:
    return "–" if v is None else f"{v:.3g}"


def target_table(rows: dict[str, dict], box: dict, fdsmc_tv: float | None) -> str:
    """Markdown table: case, afdsmc RMSE, required, goal, TV, base-parameter error."""
    out = ["| case | link-2 RMSE from 5 s to the end (rad) | required | goal | TV (N·m/s) | "
           "max base-parameter error at 5 s | diverged |", "|---|---|---|---|---|---|---|"]
    for name, r in rows.items():
        req, goal = TARGETS.get(name, (None, None))
        pe = r.get("param_error_5s")
        out.append(f"| {name} | {_g(r['rmse_link2'])} | {_g(req)} | {_g(goal)} | "
                   f"{_g(r['tv_per_s'])} | {'–' if pe is None else f'{100 * pe:.2g} %'} | "
                   f"{'yes' if r['diverged'] else 'no'} |")
    req, goal = TARGETS["box, 95th percentile"]
    out.append(f"| box u = 0.6, {len(box['rows'])} draws: 95th percentile (median, max) | "
               f"{_g(box['p95'])} ({_g(box['median'])}, {_g(box['max'])}) | {_g(req)} | "
               f"{_g(goal)} | – | – | {box['n_diverged']} of {len(box['rows'])} |")
    if fdsmc_tv is not None:
        out.append(f"\nfdsmc on the Eq. 26 slave, same run: TV {fdsmc_tv:.3g} N·m/s.")
    return "\n".join(out) + "\n"


def afdsmc_section(out: Path, demo: bool, log: Callable[[str], None]) -> dict:
    """Run the target cases and the box study, write ``afdsmc/`` under ``out``.

    Returns ``{"summary", "ours", "figures": [(caption, relpath)], "sections": [(title,
    markdown)]}`` for the report. ``demo``: 10 s runs (RMSE over [5, 10] s) and 4 box draws
    instead of 20 s and 64.
    """
    from ros_fdsmc.analysis.adaptive import TARGET_CASES, box_study, run_cases, scenario_for
    from ros_fdsmc.analysis.adaptive_figure import PI_LABELS, base_parameters
    from ros_fdsmc.sim import simulate

    d = out / "afdsmc"
    d.mkdir(parents=True, exist_ok=True)
    T = 10.0 if demo else 20.0
    specs = [dict(v, name=k, duration=T) for k, v in TARGET_CASES.items()]
    specs.append({"case": "eq26", "controller": "fdsmc", "name": "fdsmc eq26", "duration": T})
    done = {r["name"]: r for r in run_cases(specs, processes=2)}
    fd = done.pop("fdsmc eq26")
    log("afdsmc: target cases done")
    box = box_study(4 if demo else 64, processes=2, duration=T)
    log(f"afdsmc: {len(box['rows'])} box draws, 95th percentile {box['p95']:.3g} rad")
    table = target_table(done, box, fd["tv_per_s"])
    (d / "targets.md").write_text(table)
    (d / "targets.json").write_text(json.dumps({"cases": done, "fdsmc_eq26": fd, "box": box},
                                               indent=1, default=str))
    res = simulate(scenario_for("eq26", duration=T))
    i = list(res.diagnostic_labels).index(PI_LABELS[0])
    base_parameters(res.t, res.diagnostics[:, i:i + 5],
                    _coeffs(res.scenario["slave"]["params"]), d / "base_parameters.png",
                    title=f"identified base parameters, Eq. 26 slave, afdsmc through-relay, "
                          f"slave L = 15 ms, {T:g} s")
    summary = {k: {f: r.get(f) for f in ("rmse_link2", "tv_per_s", "diverged",
                                         "param_error_5s")} for k, r in done.items()}
    summary["box"] = {k: box[k] for k in ("p95", "median", "max", "n_diverged")}
    return {"summary": summary,
            "ours": {"rmse_uncertain_afdsmc": f"{done['eq26']['rmse_link2']:.3g} rad over "
                                              f"5-{T:g} s (afdsmc, through-relay; reference "
                                              "simulation)"},
            "figures": [("adaptive FDSMC, Eq. 26 slave: identified base parameters vs true",
                         "afdsmc/base_parameters.png")],
            "sections": [(f"Adaptive FDSMC (reference simulation, {T:g} s)", table +
                          "\nEstimator, predictor and what limits each case: "
                          "docs/controller.md, \"Adaptive FDSMC\".")]}


def _coeffs(params: dict) -> tuple:
    from ros_fdsmc.core.robot import RobotParams
    return RobotParams(**params).coeffs
