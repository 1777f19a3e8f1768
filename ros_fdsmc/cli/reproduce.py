"""``ros-fdsmc reproduce``: run what the paper's figures and numbers need, write a report."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``reproduce``."""
    p = sub.add_parser(
        "reproduce", help="run the reproduction of the paper and write the results",
        description="Run the paper's scenarios (chaos at L = 5 and 15 ms, master-slave nominal "
                    "and uncertain) and write trajectories and metrics under --out.")
    p.add_argument("--out", default="results/reproduce", metavar="DIR",
                   help="output directory (default %(default)s)")
    p.add_argument("--demo", action="store_true", help="shorter runs (the `make demo` default)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run every scenario through the reference simulation and write CSV + metrics.json."""
    from ros_fdsmc.control.factory import controller_config
    from ros_fdsmc.sim import build_scenario, simulate
    from ros_fdsmc.sim.metrics import chaos_metrics, sync_metrics

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    duration = 20.0
    metrics: dict = {}
    for L in (0.005, 0.015):
        sc = build_scenario("chaos", duration=60.0, L=L)
        res = simulate(sc)
        res.save(out / f"chaos-L{int(L * 1000)}ms.csv")
        metrics[f"chaos-L{int(L * 1000)}ms"] = chaos_metrics(res, sc.reference.period)
        print(f"reproduce: chaos L = {L * 1000:g} ms done", file=sys.stderr)
    for scen in ("sync-nominal", "sync-uncertain"):
        sc = build_scenario(scen, duration=duration, controller=controller_config("pd"))
        res = simulate(sc)
        res.save(out / f"{scen}-pd.csv")
        metrics[f"{scen}-pd"] = sync_metrics(res)
        print(f"reproduce: {scen} done", file=sys.stderr)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    print(f"results in {out.resolve()}/ (metrics.json and one CSV per run)")
    return 0
