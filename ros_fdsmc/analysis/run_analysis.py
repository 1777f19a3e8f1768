"""Analyse one run (from a bag or the reference simulation): metrics, figures, report."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ros_fdsmc.analysis.paper_report import fmt, render
from ros_fdsmc.analysis.rosenstein import rosenstein
from ros_fdsmc.analysis.sync_metrics import sync_metrics
from ros_fdsmc.errors import DataError
from ros_fdsmc.sim.result import SimResult

#: Sampling of the series given to Rosenstein's method (s): 100 Hz resolves the 0.25 Hz motion
#: and its bursts while keeping the embedding small.
LYAP_DT = 0.01
#: Transient skipped before the data-based exponent (s).
LYAP_SKIP = 5.0


def data_lyapunov(t: np.ndarray, x: np.ndarray) -> dict[str, Any]:
    """Rosenstein's exponent (1/s) of one coordinate, decimated to :data:`LYAP_DT`."""
    h = float(t[1] - t[0])
    step = max(1, int(round(LYAP_DT / h)))
    sel = x[int(LYAP_SKIP / h)::step]
    if len(sel) < 500 or not np.isfinite(sel).all():
        return {"exponent_per_s": None, "is_chaotic": None,
                "reason": f"series too short or not finite ({len(sel)} samples)"}
    try:
        r = rosenstein(sel, h * step)
    except DataError as exc:
        return {"exponent_per_s": None, "is_chaotic": None, "reason": str(exc)}
    return {"exponent_per_s": float(r.exponent), "is_chaotic": bool(r.is_chaotic),
            "reason": r.reason, "emb_dim": int(r.emb_dim), "lag": int(r.lag),
            "sample_dt": h * step, "result": r}


def analyze_result(res: SimResult, out: str | Path, *, source: str = "",
                   figures: bool = True, schedules: dict | None = None) -> dict[str, Any]:
    """Write ``metrics.json``, figures and ``report.md`` for one run under ``out``.

    ``schedules`` (node -> schedule rows) of a wall-clock run add its timing
    (:mod:`ros_fdsmc.analysis.wall_timing`): metrics ``wall_clock``, a report section compared
    with the lockstep reference of the same scenario, and ``wall_timing.png``.

    Returns
    -------
    dict
        The metrics written to ``metrics.json``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sc = res.scenario or {}
    name = sc.get("scenario", "unknown")
    metrics: dict[str, Any] = {"source": source, "scenario": name,
                               "controller": sc.get("controller", {}),
                               "duration_s": float(res.t[-1]), "samples": int(len(res.t))}
    ours: dict[str, str] = {}
    sections: list[tuple[str, str]] = []
    lyap_m = data_lyapunov(res.t, res.master.theta[:, 1])
    metrics["lyapunov_data_master_theta2"] = {k: v for k, v in lyap_m.items() if k != "result"}
    if res.slave is not None:
        m = sync_metrics(res)
        metrics.update(m)
        lyap_s = data_lyapunov(res.t, res.slave.theta[:, 1])
        metrics["lyapunov_data_slave_theta2"] = {k: v for k, v in lyap_s.items()
                                                 if k != "result"}
        key = "rmse_uncertain" if name == "sync-uncertain" else "rmse_nominal"
        ours[key] = "; ".join(
            f"{fmt(v['link2'])} rad over {w} s" if v["link2"] is not None else f"diverged ({w} s)"
            for w, v in m["rmse"].items())
        ours["lyapunov_controlled"] = (
            f"{fmt(lyap_s['exponent_per_s'])} 1/s (Rosenstein, slave θ2 at 100 Hz; verdict: "
            f"{'chaotic' if lyap_s['is_chaotic'] else 'not chaotic'})"
            if lyap_s["exponent_per_s"] is not None else f"n/a: {lyap_s['reason']}")
        rows = ["| window (s) | link 1 RMSE (rad) | link 2 RMSE (rad) |", "|---|---|---|"]
        rows += [f"| {w} | {fmt(v['link1'])} | {fmt(v['link2'])} |" for w, v in m["rmse"].items()]
        c = m["chattering"]
        rows += ["", f"Chattering of the slave's applied torque: total variation "
                     f"{fmt(c['tv_per_s'])} N·m/s, {fmt(c['hf_fraction'])} of its energy above "
                     f"50 Hz."]
        sections.append(("Tracking and chattering", "\n".join(rows)))
    else:
        ours["lyapunov_chaotic"] = (
            f"{fmt(lyap_m['exponent_per_s'])} 1/s (Rosenstein on θ2, data-based; "
            f"{lyap_m['reason']})" if lyap_m["exponent_per_s"] is not None else "n/a")
    sections.append(("Run", f"Scenario `{name}`, {metrics['duration_s']:g} s, "
                            f"{metrics['samples']} samples; source `{source}`.\n\n"
                            f"Controller: `{json.dumps(sc.get('controller', {}))}`"))
    figs: list[tuple[str, str]] = []
    if figures:
        from ros_fdsmc.analysis.run_figures import run_figures

        figs = run_figures(res, out, lyap=lyap_s.get("result") if res.slave is not None
                           else lyap_m.get("result"))
    if schedules:
        _wall_clock(res, schedules, metrics, sections, figs, out, figures)
    if res.param_changes:  # live gain changes (k, name, value), marked on the figures
        metrics["param_changes"] = [list(c) for c in res.param_changes]
    metrics["figures"] = [p for _, p in figs]
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=str))
    (out / "report.md").write_text(render(
        f"Analysis of {name}", "Numbers and figures regenerated from one recorded run. "
        "Units: rad, rad/s, N·m, s; exponents in 1/s unless stated.", ours, sections, figs))
    return metrics


def _wall_clock(res: SimResult, schedules: dict, metrics: dict, sections: list, figs: list,
                out: Path, figures: bool) -> None:
    """The timing of a wall-clock run, and its RMSE against the lockstep reference."""
    from ros_fdsmc.analysis import wall_timing
    from ros_fdsmc.sim.oracle import simulate
    from ros_fdsmc.sim.wall_replay import scenario_of_run_config

    h_ns = round(float(res.t[1] - res.t[0]) * 1e9)
    t = wall_timing.timing_metrics(schedules, h_ns)
    rmse_lock, errors = None, None
    if res.slave is not None:
        try:
            ref = simulate(scenario_of_run_config(res.scenario))
        except Exception as exc:  # noqa: BLE001 - the comparison is optional: say why not
            t["lockstep_reference"] = f"not computed: {exc}"
        else:
            rmse_lock = t["lockstep_rmse"] = sync_metrics(ref)["rmse"]
            errors = {"this run (wall clock)": (res.t, res.master.theta[:, 1]
                                                - res.slave.theta[:, 1]),
                      "lockstep reference": (ref.t, ref.master.theta[:, 1]
                                             - ref.slave.theta[:, 1])}
    metrics["wall_clock"] = t
    sections.append(("Wall-clock timing", wall_timing.timing_section(
        t, rmse_lock, metrics.get("rmse"))))
    if figures:
        figs.append(("Wall-clock timing: tick lateness, realised delay, transport",
                     str(wall_timing.timing_figure(schedules, h_ns, out, errors))))
