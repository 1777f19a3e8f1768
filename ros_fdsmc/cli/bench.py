"""``ros-fdsmc bench``: the project's speed figures, measured in this run."""

from __future__ import annotations

import argparse
import importlib
import json
import os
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
    """Register ``bench`` (its figures are listed by ``--list``, which imports the bench
    modules; ``--help`` does not)."""
    p = sub.add_parser(
        "bench", help="measure the speed figures (one JSON object with --json)",
        description="Measure every speed figure now, each the median of --repeats repetitions "
                    "(machines are shared and noisy). `ros-fdsmc bench --list` names the "
                    f"figures (modules ros_fdsmc.bench.{{{','.join(BENCH_MODULES)}}}).")
    p.add_argument("--list", action="store_true", help="print the figures' keys and exit")
    p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    p.add_argument("--repeats", type=int, default=5, help="repetitions per figure (median)")
    p.add_argument("--only", nargs="+", metavar="KEY", help="measure only these figures")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 if any figure failed (by default a failed figure is reported "
                        "as null with its error under \"errors\", and the rest is printed)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Measure and print."""
    from ros_fdsmc.errors import ParameterError

    figures = collect()
    if getattr(args, "list", False):
        print("\n".join(figures))
        return 0
    keys = args.only or list(figures)
    unknown = [k for k in keys if k not in figures]
    if unknown:
        raise ParameterError(f"`--only` names unknown figures {unknown}; known: {list(figures)}")
    if args.repeats < 1:
        raise ParameterError(f"`--repeats` = {args.repeats} must be >= 1")
    out: dict = {"load_average_1min_before": _load1()}
    errors: dict[str, str] = {}
    for key in keys:
        out[key] = _measure(key, figures[key], args.repeats, errors)
    if out.get("fractional_update_us_1e3") and out.get("fractional_update_us_1e6"):
        out["fractional_update_ratio_1e6_1e3"] = (out["fractional_update_us_1e6"]
                                                  / out["fractional_update_us_1e3"])
    if out.get("afdsmc_batch_steps_per_s") and out.get("afdsmc_loop_steps_per_s"):
        out["afdsmc_batch_over_loop"] = (out["afdsmc_batch_steps_per_s"]
                                         / out["afdsmc_loop_steps_per_s"])
    out["repeats"] = args.repeats
    out["load_average_1min_after"] = _load1()
    out["errors"] = errors
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            if k != "errors":
                print(f"{k:32s} {_fmt(v)}")
        for k, v in errors.items():
            print(f"error: {k}: {v}")
    return 1 if (errors and args.strict) else 0


def _measure(key: str, fn, repeats: int, errors: dict[str, str]) -> float | None:
    """One figure, or ``None`` with its error recorded: one slow or failing figure never loses
    the others (KeyboardInterrupt still stops the bench)."""
    t0 = time.perf_counter()
    try:
        value = float(fn(repeats))
    except Exception as exc:  # noqa: BLE001 - any failure of a figure is reported, not raised
        errors[key] = f"{type(exc).__name__}: {exc}".splitlines()[0]
        print(f"bench: {key} FAILED after {time.perf_counter() - t0:.1f} s: {errors[key]}",
              file=sys.stderr, flush=True)
        return None
    print(f"bench: {key} = {value:.6g} ({time.perf_counter() - t0:.1f} s)",
          file=sys.stderr, flush=True)
    return value


def _load1() -> float | None:
    """The 1-minute load average (the machine is shared: figures are read against it)."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def _fmt(v) -> str:
    return "null" if v is None else f"{v:.6g}"
