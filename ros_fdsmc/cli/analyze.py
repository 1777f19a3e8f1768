"""``ros-fdsmc analyze BAG``: metrics, figures and a report from one recorded run."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``analyze``."""
    p = sub.add_parser(
        "analyze", help="analyse a recorded bag: metrics.json, PNG figures, report.md",
        description="Analyse one bag of the master-slave graph: RMSE per link over 0.1-20 s "
                    "and 5-20 s, chattering index, data-based Lyapunov exponent, attractors, "
                    "Poincaré map, and a report with the paper's numbers next to ours.")
    p.add_argument("bag", metavar="BAG", help="rosbag2 directory (metadata.yaml + .mcap)")
    p.add_argument("--out", metavar="DIR", help="output directory (default BAG/analysis/)")
    p.add_argument("--no-figures", action="store_true", help="metrics and report only")
    p.add_argument("--allow-corrupt", action="store_true",
                   help="analyse a bag that fails its CRC check (`bag info --verify`) from its "
                        "intact chunks only, saying what was skipped (default: refuse, exit 2)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Analyse the bag and write the results."""
    from ros_fdsmc.analysis.run_analysis import analyze_result
    from ros_fdsmc.analysis.run_data import load_run
    from ros_fdsmc.bag.verify import check_intact

    t0 = time.perf_counter()
    bag = Path(args.bag)
    out = Path(args.out) if args.out else bag / "analysis"
    skipped = check_intact(bag, args.allow_corrupt)
    for note in skipped:
        print(f"analyze: warning: --allow-corrupt: {note}", file=sys.stderr)
    res = load_run(bag, skip_corrupt=bool(skipped))
    print(f"analyze: read {len(res.t)} samples from {bag} in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr)
    from ros_fdsmc.bag.schedules import read_schedules

    schedules = {node: rows for node, (_c, rows)
                 in read_schedules(bag, skip_corrupt=bool(skipped)).items()}
    metrics = analyze_result(res, out, source=str(bag), figures=not args.no_figures,
                             schedules=schedules or None)
    shown = {k: metrics[k] for k in ("rmse", "chattering") if k in metrics}
    if "wall_clock" in metrics:
        w = metrics["wall_clock"]
        shown["wall_clock"] = {"miss_fraction": w["miss_fraction"],
                               "period_jitter_p99_us": w["period_jitter_p99_us"],
                               "delay_ms": {r: v["delay_ms"] for r, v in w["robots"].items()}}
    print(json.dumps(shown, indent=2))
    print(f"analyze: wrote {out}/metrics.json, {out}/report.md and figures "
          f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0
