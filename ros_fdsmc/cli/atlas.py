"""``ros-fdsmc atlas``: robustness maps of the slave controllers (batched, local or on Dask).

``ros-fdsmc atlas --axis uncertainty=0:0.9:10 --axis dead_time=0.005:0.03:6 --samples 8``
computes every (controller, cell, sample) run with the batched simulator and writes
``atlas.csv``, heat maps and ``report.md`` under ``--out``. ``ros-fdsmc atlas show DIR ROW``
prints the one command that re-runs a row alone; ``ros-fdsmc atlas replay`` is
``ros-fdsmc simulate`` plus the measurement noise of a row's parameter file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``atlas`` and its ``show`` / ``replay`` actions."""
    from ros_fdsmc.cli.choices import ATLAS_AXES, ATLAS_CONTROLLERS

    p = sub.add_parser("atlas", help="robustness atlas: maps of RMSE and divergence over "
                       "uncertainty, delay, noise and gains (batched; local or Dask)",
                       description=__doc__.split("\n\n")[1])
    p.add_argument("--axis", action="append", default=[], metavar="NAME=START:STOP:N",
                   help="a grid axis (repeatable), also NAME=v1,v2,...; names: "
                        + ", ".join(ATLAS_AXES))
    p.add_argument("--samples", type=int, default=4, metavar="S",
                   help="Monte-Carlo draws per cell (seeds SEED..SEED+S-1; default %(default)s)")
    p.add_argument("--controllers", default="fdsmc", metavar="LIST",
                   help=f"comma-separated, of {','.join(ATLAS_CONTROLLERS)} (default "
                        "%(default)s)")
    p.add_argument("--scenario", default="sync-nominal",
                   choices=("sync-nominal", "sync-uncertain"),
                   help="base scenario: its slave is the centre of the uncertainty box")
    p.add_argument("--duration", type=float, default=20.0, metavar="S",
                   help="simulated time per run in s (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="seed of sample 0 (default 0)")
    p.add_argument("--chunk", type=int, default=None, metavar="B",
                   help="runs per work unit (batch size). Default: the runs spread evenly "
                        "over the workers, 64..1024 per chunk (larger batches run faster; "
                        "the table is the same whatever the chunking)")
    p.add_argument("--scheduler", default="local", metavar="local|local-dask|tcp://HOST:PORT",
                   help="engine: local processes (default), a Dask LocalCluster on "
                        "127.0.0.1, or an existing Dask scheduler")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes for local engines (default: all cores)")
    p.add_argument("--out", default="results/atlas", metavar="DIR",
                   help="output directory (default %(default)s)")
    p.add_argument("--resume", metavar="DIR", default=None,
                   help="finish the atlas in DIR (its atlas.json; computes only missing chunks)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)
    acts = p.add_subparsers(dest="atlas_action", metavar="{show,replay}")
    s = acts.add_parser("show", help="print the command that re-runs one row of a table")
    s.add_argument("dir", metavar="DIR")
    s.add_argument("row", type=int, metavar="ROW")
    s.set_defaults(func=show)
    r = acts.add_parser("replay", help="ros-fdsmc simulate with the measurement noise of "
                        "the parameter files (a row that `atlas show` printed)")
    from ros_fdsmc.cli.common import add_delay_options, add_scenario_options

    add_scenario_options(r)
    add_delay_options(r)
    r.add_argument("--json", action="store_true", help="print the metrics object")
    r.set_defaults(func=replay)


def _positive_int(name: str, v: int | None) -> None:
    from ros_fdsmc.errors import ParameterError

    if v is not None and v < 1:
        raise ParameterError(f"`{name}` = {v} must be a whole number >= 1")


def run(args: argparse.Namespace) -> int:
    """Compute (or resume) an atlas, then write the table, maps and report."""
    from dataclasses import replace
    from os import cpu_count

    from ros_fdsmc.atlas.atlas_report import write_outputs
    from ros_fdsmc.atlas.axes import parse_axes
    from ros_fdsmc.atlas.engine import run_atlas
    from ros_fdsmc.atlas.spec import AUTO_CHUNK_MIN, AtlasSpec, auto_chunk
    from ros_fdsmc.atlas.table import SPEC_FILE, assemble, load_spec, missing_chunks

    _positive_int("--workers", args.workers)
    if args.resume:
        out = Path(args.resume)
        spec = load_spec(out)
    else:
        _positive_int("--samples", args.samples)
        _positive_int("--chunk", args.chunk)
        spec = AtlasSpec(axes=parse_axes(args.axis), samples=args.samples,
                         controllers=tuple(c.strip() for c in args.controllers.split(",")
                                           if c.strip()),
                         scenario=args.scenario, duration=args.duration, seed=args.seed,
                         chunk=args.chunk or AUTO_CHUNK_MIN)
        if args.chunk is None:
            spec = replace(spec, chunk=auto_chunk(spec.n_rows, args.workers or cpu_count()))
        out = Path(args.out)
        old = out / SPEC_FILE
        if old.is_file() and old.read_text() != spec.to_json():
            from ros_fdsmc.errors import ParameterError

            raise ParameterError(f"`--out` = {str(out)!r} holds another atlas; pass "
                                 f"--resume {out} to finish it, or another --out")
        out.mkdir(parents=True, exist_ok=True)
        old.write_text(spec.to_json())
    n_missing = len(missing_chunks(spec, out))
    log = (lambda m: None) if args.quiet else (lambda m: print(f"atlas: {m}", file=sys.stderr))
    log(f"{spec.n_rows} runs in {len(spec.chunks)} chunks ({n_missing} to compute), "
        f"engine {args.scheduler}, out {out}")
    try:
        prog = run_atlas(spec, out, scheduler=args.scheduler, workers=args.workers,
                         progress=not args.quiet)
    except KeyboardInterrupt:
        kept = len(spec.chunks) - len(missing_chunks(spec, out))
        print(f"atlas: interrupted; {kept}/{len(spec.chunks)} chunks kept in {out} "
              f"(finish with --resume {out})", file=sys.stderr)
        return 130
    table = assemble(spec, out)
    write_outputs(spec, out, runs_per_s=prog.rate if n_missing else None)
    print(f"atlas: {spec.n_rows} runs in {table}; maps and report.md in {out}")
    return 0


def show(args: argparse.Namespace) -> int:
    """Print the ``ros-fdsmc`` command that reproduces one row."""
    from ros_fdsmc.atlas.atlas_report import reproduce_command
    from ros_fdsmc.atlas.table import load_spec

    spec = load_spec(Path(args.dir))
    print(reproduce_command(spec, Path(args.dir), args.row))
    return 0


def replay(args: argparse.Namespace) -> int:
    """``simulate`` with the ``measurement_noise`` block of the parameter files applied."""
    from ros_fdsmc.analysis.sync_metrics import sync_metrics
    from ros_fdsmc.cli.common import scenario_from_args
    from ros_fdsmc.sim.controllers import make_controller
    from ros_fdsmc.sim.noise import NoisyController, noise_from_params
    from ros_fdsmc.sim.oracle import simulate

    sc = scenario_from_args(args)
    if sc.slave is None:
        from ros_fdsmc.errors import ParameterError

        raise ParameterError("`--scenario` = 'chaos' has no slave to replay")
    noise = noise_from_params(sc.params)
    ctrl = make_controller(sc)
    res = simulate(sc, controller=NoisyController(ctrl, noise) if noise.active else ctrl)
    metrics = {"scenario": sc.name, "duration": sc.duration, "controller": sc.controller,
               "slave_dead_time": sc.slave.dead_time, "noise": vars(noise) | {},
               **sync_metrics(res), "events": res.events}
    print(json.dumps(metrics, indent=2) if args.json else json.dumps(metrics["rmse"]))
    return 0
