"""``ros-fdsmc bench``: the speed figures the issues name, measured in this run."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time

from ros_fdsmc.bench import BENCH_MODULES


def collect() -> dict:
    """Every available figure: ``{key: function}`` in module order."""
    figures: dict = {}
    for name in BENCH_MODULES:
        try:
            mod = importlib.import_module(f"ros_fdsmc.bench.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"ros_fdsmc.bench.{name}":
                continue
            raise
        figures.update(mod.FIGURES)
    return figures


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``bench``."""
    figures = ", ".join(collect())
    p = sub.add_parser(
        "bench", help="measure the speed figures (one JSON object with --json)",
        description="Measure every speed figure now, each the median of --repeats repetitions "
                    f"(machines are shared and noisy). Figures: {figures}.")
    p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    p.add_argument("--repeats", type=int, default=5, help="repetitions per figure (median)")
    p.add_argument("--only", nargs="+", metavar="KEY", help="measure only these figures")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Measure and print."""
    from ros_fdsmc.errors import ParameterError

    figures = collect()
    keys = args.only or list(figures)
    unknown = [k for k in keys if k not in figures]
    if unknown:
        raise ParameterError(f"`--only` names unknown figures {unknown}; known: {list(figures)}")
    if args.repeats < 1:
        raise ParameterError(f"`--repeats` = {args.repeats} must be >= 1")
    out: dict = {}
    for key in keys:
        t0 = time.perf_counter()
        out[key] = figures[key](args.repeats)
        print(f"bench: {key} = {out[key]:.6g} ({time.perf_counter() - t0:.1f} s)",
              file=sys.stderr, flush=True)
    if "fractional_update_us_1e3" in out and "fractional_update_us_1e6" in out:
        out["fractional_update_ratio_1e6_1e3"] = (out["fractional_update_us_1e6"]
                                                  / out["fractional_update_us_1e3"])
    out["repeats"] = args.repeats
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:32s} {v:.6g}")
    return 0
