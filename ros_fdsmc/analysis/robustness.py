"""Robustness to an uncertain delay: controllers x slave x delay range x loss.

Every cell is one 20 s reference run with the slave's relay under ``uniform`` jitter on the
range (``15-15`` is today's fixed 15 ms through the newest-arrival path) and seeded loss
(``delay_seed`` 0); the metrics are the link-2 RMSE over [5, 20] s and the torque total
variation. The FDSMC and DSMC are told the range (``delay_min``/``delay_max`` of the controller
block: the predictor then works over the newest-arrival rule); ``fdsmc (bounds unknown)``
keeps the fixed-delay predictor at the nominal 15 ms. Runs go over a process pool.

``python -m ros_fdsmc.analysis.robustness --write docs/controller.md`` regenerates the table
between the markers of that file.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

#: (label, controller, told the bounds)
CONTROLLERS = (("pd", "pd", False), ("smc-bl", "smc-bl", False), ("dsmc", "dsmc", True),
               ("fdsmc", "fdsmc", True), ("fdsmc (bounds unknown)", "fdsmc", False))
SCENARIOS = ("sync-nominal", "sync-uncertain")
RANGES_MS = ((15, 15), (12, 18), (10, 20), (5, 25))
LOSSES = (0.0, 0.05, 0.2)
BEGIN, END = "<!-- robustness table: begin -->", "<!-- robustness table: end -->"


def _one(job: tuple[str, str, bool, str, tuple[int, int], float, float]) -> dict[str, Any]:
    import numpy as np

    from ros_fdsmc.analysis.sync_metrics import sync_metrics
    from ros_fdsmc.sim import build_scenario, simulate
    from ros_fdsmc.sim.controllers import controller_config

    label, kind, told, scen, (lo, hi), loss, duration = job
    delay = {"delay_model": "uniform", "delay_min": lo * 1e-3, "delay_max": hi * 1e-3,
             "delay_loss": loss}
    sc = build_scenario(scen, duration=duration, controller=controller_config(kind),
                        delay=delay)
    if told:
        sc.controller["params"].update(delay_min=lo * 1e-3, delay_max=hi * 1e-3)
    t0 = time.perf_counter()
    with np.errstate(all="ignore"):  # a diverging run is reported, not an error
        m = sync_metrics(simulate(sc))
    steady = list(m["rmse"].values())[-1]
    return {"label": label, "controller": kind, "told_bounds": told, "scenario": scen,
            "range_ms": [lo, hi], "loss": loss, "rmse2_5_20": steady["link2"],
            "tv_per_s": m["chattering"]["tv_per_s"], "diverged": m["diverged"],
            "wall_s": time.perf_counter() - t0}


def robustness_table(duration: float = 20.0, workers: int = 2,
                     progress: Callable[[int, int, dict], None] | None = None,
                     controllers=CONTROLLERS, scenarios=SCENARIOS, ranges=RANGES_MS,
                     losses=LOSSES) -> list[dict[str, Any]]:
    """Run every cell; return one row per run (see module docstring).

    Parameters
    ----------
    duration : float
        Simulated time per run (s); the RMSE window is [5, duration].
    workers : int
        Processes.
    progress : callable, optional
        ``progress(i, n, row)`` after each finished run.
    controllers, scenarios, ranges, losses
        The grid (defaults: the study's).
    """
    jobs = [(lab, kind, told, scen, rng, loss, duration) for scen in scenarios
            for lab, kind, told in controllers for rng in ranges for loss in losses]
    rows = []
    with ProcessPoolExecutor(max_workers=workers) as ex:
        for i, row in enumerate(ex.map(_one, jobs)):
            rows.append(row)
            if progress is not None:
                progress(i + 1, len(jobs), row)
    return rows


def _cell(r: dict[str, Any]) -> str:
    v = r["rmse2_5_20"]
    rmse = "diverged" if r["diverged"] or v is None else f"{v:.3g}"
    tv = "–" if r["tv_per_s"] is None else f"{r['tv_per_s']:.3g}"
    return f"{rmse} / {tv}"


def robustness_markdown(rows: list[dict[str, Any]]) -> str:
    """One Markdown table per scenario: rows controller x range, columns the losses; each
    cell ``link-2 RMSE [5, 20] s (rad) / torque TV (N·m/s)``."""
    losses = sorted({r["loss"] for r in rows})
    out = []
    for scen in dict.fromkeys(r["scenario"] for r in rows):
        out += [f"**{scen}** — link-2 RMSE 5–20 s (rad) / torque total variation (N·m/s)", "",
                "| controller | delay (ms) | " + " | ".join(f"loss {100 * x:g} %"
                                                         for x in losses) + " |",
                "|---|---|" + "---|" * len(losses)]
        keyed = {(r["label"], tuple(r["range_ms"]), r["loss"]): r for r in rows
                 if r["scenario"] == scen}
        for lab, rng in dict.fromkeys((k[0], k[1]) for k in keyed):
            cells = [_cell(keyed[(lab, rng, x)]) if (lab, rng, x) in keyed else "–"
                     for x in losses]
            out.append(f"| {lab} | {rng[0]}–{rng[1]} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def write_into(doc: str | Path, table: str) -> Path:
    """Replace the text between :data:`BEGIN` and :data:`END` in ``doc`` (appended if absent)."""
    p = Path(doc)
    text = p.read_text()
    block = f"{BEGIN}\n{table}{END}"
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + block + text[text.index(END) + len(END):]
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    p.write_text(text)
    return p


def main(argv: list[str] | None = None) -> int:
    """``python -m ros_fdsmc.analysis.robustness [--write DOC] [--json FILE]``."""
    ap = argparse.ArgumentParser(prog="python -m ros_fdsmc.analysis.robustness",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", metavar="DOC", help="put the table between the markers of DOC")
    ap.add_argument("--json", metavar="FILE", help="write the rows as JSON")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = robustness_table(args.duration, args.workers, progress=lambda i, n, r: print(
        f"robustness {i}/{n}: {r['label']} {r['scenario']} {r['range_ms']} ms loss "
        f"{r['loss']:g}: {_cell(r)}", file=sys.stderr, flush=True))
    table = robustness_markdown(rows)
    wall = time.perf_counter() - t0
    print(table)
    print(f"{len(rows)} runs in {wall:.0f} s wall ({args.workers} workers)", file=sys.stderr)
    if args.json:
        Path(args.json).write_text(json.dumps({"wall_s": wall, "rows": rows}, indent=1))
    if args.write:
        write_into(args.write, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
