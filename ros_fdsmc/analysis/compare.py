"""The controller comparison: controller x surface x delay placement x scenario.

Every row is one reference-simulation run; rows run in parallel over the machine's cores.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from ros_fdsmc.sim.controllers import controller_config

#: (label, controller, overrides of the controller block) — the rows of the comparison.
VARIANTS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("pd", "pd", {}),
    ("paper", "paper", {}),
    ("fdsmc, paper surface", "fdsmc", {"surface": "paper"}),
    ("fdsmc", "fdsmc", {}),
    ("fdsmc, no compensation", "fdsmc", {"compensation": "none"}),
    ("dsmc (integer order)", "dsmc", {}),
    ("smc (sgn)", "smc", {}),
    ("smc-bl (sat)", "smc-bl", {}),
)
SCENARIOS = ("sync-nominal", "sync-uncertain")
PLACEMENTS = ("through-relay", "at-actuator")
#: The paper's link-2 RMSEs (rad), Sec. 5.
PAPER_RMSE = {"sync-nominal": 7.089e-5, "sync-uncertain": 1.675e-2}


def _one(job: tuple[str, str, dict, str, str, float]) -> dict[str, Any]:
    from ros_fdsmc.analysis.sync_metrics import sync_metrics
    from ros_fdsmc.sim import build_scenario, simulate
    from ros_fdsmc.sim.controllers import resolved_config

    label, kind, overrides, scen, placement, duration = job
    ctrl = controller_config(kind, placement)
    sc = build_scenario(scen, duration=duration, controller=ctrl)
    sc.controller["params"] = {**sc.controller.get("params", {}), **overrides}
    cfg = resolved_config(sc)
    import numpy as np

    with np.errstate(all="ignore"):  # diverging rows overflow by design; they are reported
        res = simulate(sc)
    m = sync_metrics(res)
    surface = getattr(cfg, "surface", "-") if cfg is not None else "-"
    return {"label": label, "controller": kind, "surface": surface, "placement": placement,
            "scenario": scen, "overrides": overrides, **m,
            "config": cfg.__dict__ if cfg is not None else {}}


def controller_table(duration: float = 20.0, workers: int | None = None,
                     progress: Callable[[int, int, dict], None] | None = None,
                     variants=None, placements=None) -> list[dict[str, Any]]:
    """Run every variant x scenario x placement; return one metrics row per run."""
    jobs = [(lab, kind, ov, scen, pl, duration) for scen in SCENARIOS
            for pl in (placements or PLACEMENTS) for lab, kind, ov in (variants or VARIANTS)]
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1) as ex:
        for i, row in enumerate(ex.map(_one, jobs)):
            rows.append(row)
            if progress is not None:
                progress(i + 1, len(jobs), row)
    return rows


def _fmt(v: float | None) -> str:
    return "diverged" if v is None else f"{v:.3g}"


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """The comparison as a Markdown table, the paper's numbers beside ours."""
    lines = ["| scenario | placement | controller | surface | link-2 RMSE 0.1–20 s (rad) | "
             "link-2 RMSE 5–20 s (rad) | link-1 RMSE 5–20 s (rad) | paper link-2 RMSE (rad) | "
             "TV (N·m/s) | energy > 50 Hz |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        w = list(r["rmse"])
        full, steady = r["rmse"][w[0]], r["rmse"][w[-1]]
        ch = r["chattering"]
        hf = "–" if ch["hf_fraction"] is None else f"{ch['hf_fraction']:.2g}"
        lines.append(
            f"| {r['scenario']} | {r['placement']} | {r['label']} | {r['surface']} | "
            f"{_fmt(full['link2'])} | {_fmt(steady['link2'])} | {_fmt(steady['link1'])} | "
            f"{PAPER_RMSE[r['scenario']]:g} | {_fmt(ch['tv_per_s'])} | {hf} |")
    return "\n".join(lines) + "\n"
