"""``ros-fdsmc lyapunov``: largest Lyapunov exponent of the delayed robot (Benettin)."""

from __future__ import annotations

import argparse
import json
import sys
import time

from ros_fdsmc.core.validate import non_negative, positive, positive_int, whole_periods


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``lyapunov``."""
    p = sub.add_parser(
        "lyapunov", help="largest Lyapunov exponent of the robot under delayed PD",
        description="Benettin's method on the delay system (the robot state and the delay "
                    "line: pending torques, or the continuous loop's stored history). By "
                    "default on the tangent dynamics (the exact Jacobian of the one-step map, "
                    "no perturbation size); --method twin is the two-trajectory diagnostic, "
                    "whose value depends on --d0 on this system (docs/analysis.md). Prints "
                    "the exponent in 1/s +- its standard error over seeds x blocks and the "
                    "per-sample value lambda*dt at dt = 0.05 s, shown beside the paper's "
                    "unit-less 0.041 (which no measured lambda matches). --plot draws "
                    "lambda(L) with 2-SE error bars.")
    p.add_argument("--L", type=float, nargs="+", default=None, metavar="S",
                   help="dead time(s) in s, whole control periods (default 0.015)")
    p.add_argument("--L-range", type=float, nargs=3, default=None,
                   metavar=("MIN", "MAX", "STEP"),
                   help="dead times MIN, MIN+STEP, ..., MAX in s (instead of --L)")
    p.add_argument("--method", choices=("tangent", "twin"), default="tangent",
                   help="tangent: the variational (tangent) dynamics, the estimate (default); "
                        "twin: two trajectories --d0 apart, a diagnostic")
    p.add_argument("--d0", type=float, default=None, metavar="D",
                   help="twin only: perturbation size, Euclidean norm over the whole state "
                        "(default 1e-8)")
    p.add_argument("--renorm-every", type=int, default=100, metavar="N",
                   help="control periods between renormalisations (default %(default)s)")
    p.add_argument("--duration", type=float, default=200.0, metavar="S",
                   help="averaging time in s after the transient (default %(default)s)")
    p.add_argument("--transient", type=float, default=20.0, metavar="S",
                   help="time before the perturbation starts, s (default %(default)s)")
    p.add_argument("--seeds", type=int, default=4, metavar="N",
                   help="reference trajectories averaged (default %(default)s)")
    p.add_argument("--control-period", type=float, default=1e-3, metavar="S",
                   help="control period h in s (default %(default)s)")
    p.add_argument("--sample-interval", type=float, default=0.05, metavar="S",
                   help="dt of the per-sample value lambda*dt (default %(default)s)")
    p.add_argument("--loop", choices=("digital", "continuous"), default="digital",
                   help="digital: the graph's sampled PD held over h (default); continuous: the "
                        "paper's delay-differential equation (docs/semantics.md)")
    p.add_argument("--dde-step", type=float, default=1e-3, metavar="S",
                   help="RK4 step of the continuous loop in s, a divisor of L "
                        "(default %(default)s)")
    p.add_argument("--align", type=float, default=20.0, metavar="S",
                   help="time after the transient while the perturbation aligns; its growth "
                        "is discarded (default %(default)s)")
    p.add_argument("--blocks", type=int, default=5, metavar="N",
                   help="blocks per seed for the standard error (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, metavar="N",
                   help="random seed of the start offsets and directions (default %(default)s)")
    p.add_argument("--plot", default=None, metavar="PNG",
                   help="write lambda(L) with 2-SE error bars to this PNG")
    p.add_argument("--plot-from", nargs="+", default=None, metavar="JSON",
                   help="no run: overlay the scans saved by earlier --json runs (one file "
                        "per loop/step) in the --plot PNG")
    p.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def _dead_times(args: argparse.Namespace) -> list[float]:
    """The L values of ``--L`` or ``--L-range`` (default 15 ms)."""
    import numpy as np

    from ros_fdsmc.errors import ParameterError

    if args.L is not None and args.L_range is not None:
        raise ParameterError("`--L` and `--L-range` exclude each other; give one")
    if args.L_range is None:
        return list(args.L) if args.L is not None else [0.015]
    lo, hi, step = args.L_range
    step = positive("L_range step", step)
    if hi < lo:
        raise ParameterError(f"`--L-range` MAX = {hi!r} s is below MIN = {lo!r} s")
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    return [round(lo + i * step, 12) for i in range(n)]


def _replot(args: argparse.Namespace) -> int:
    """``--plot-from``: draw saved scans in one figure."""
    from pathlib import Path

    from ros_fdsmc.analysis.lyapunov_figure import chaos_onset, exponent_curves
    from ros_fdsmc.errors import ParameterError

    if args.plot is None or not str(args.plot).lower().endswith(".png"):
        raise ParameterError(f"`--plot-from` needs `--plot` = a .png path (got {args.plot!r})")
    sets = []
    for f in args.plot_from:
        try:
            rows = json.loads(Path(f).read_text())
        except (OSError, ValueError) as exc:
            raise ParameterError(f"`--plot-from` = {f!r}: not a readable JSON scan ({exc})"
                                 ) from None
        rows = rows if isinstance(rows, list) else [rows]
        sets.append(rows)
        onset = chaos_onset(rows)
        print(f"{f}: {len(rows)} dead times, onset (lambda > 2 SE) "
              f"{'none' if onset is None else f'{1e3 * onset:g} ms'}")
    png = exponent_curves(sets, args.plot)
    if not args.quiet:
        print(f"lyapunov: wrote {png}", file=sys.stderr)
    return 0


def run(args: argparse.Namespace) -> int:
    """Estimate and print the exponent for each L."""
    from ros_fdsmc.analysis.delay_lyapunov import max_lyapunov_delay
    from ros_fdsmc.errors import ParameterError

    if args.plot_from is not None:
        return _replot(args)
    if args.d0 is not None and args.method != "twin":
        raise ParameterError(
            f"`--d0` = {args.d0!r} applies only to --method twin (the tangent estimate has no "
            "perturbation size)")
    d0 = positive("d0", args.d0) if args.d0 is not None else None
    h = positive("control_period", args.control_period)
    dt = h if args.loop == "digital" else positive("dde_step", args.dde_step)
    Ls = _dead_times(args)
    for L in Ls:  # validate everything before the first long run
        whole_periods("L", L, dt, minimum=0 if args.loop == "digital" else 1)
    positive("duration", args.duration)
    positive_int("blocks", args.blocks)
    positive_int("renorm_every", args.renorm_every)
    non_negative("align", args.align)
    if args.plot is not None and not str(args.plot).lower().endswith(".png"):
        raise ParameterError(f"`--plot` = {args.plot!r} must end in .png")
    out = []
    t_all = time.perf_counter()
    for i, L in enumerate(Ls):
        t0 = time.perf_counter()
        last = [t0]

        def progress(k: int, n: int, L: float = L, t0: float = t0, last: list = last,
                     i: int = i) -> None:
            now = time.perf_counter()
            if args.quiet or now - last[0] < 1.0:
                return
            last[0] = now
            frac = (i + k / max(n, 1)) / len(Ls)
            eta = (now - t_all) * (1.0 - frac) / max(frac, 1e-9)
            print(f"lyapunov L = {1e3 * L:g} ms ({i + 1}/{len(Ls)}): "
                  f"{100 * k / max(n, 1):5.1f} % ({now - t0:.0f} s; all: ETA {eta:.0f} s)",
                  file=sys.stderr, flush=True)

        r = max_lyapunov_delay(L, duration=args.duration, transient=args.transient,
                               seeds=args.seeds, control_period=h,
                               sample_interval=args.sample_interval, progress=progress,
                               loop=args.loop, dde_step=dt, align=args.align,
                               blocks=args.blocks, method=args.method, d0=d0,
                               renorm_every=args.renorm_every, seed=args.seed)
        row = r.to_dict()
        row["wall_s"] = time.perf_counter() - t0
        out.append(row)
        if not args.json:
            extra = f", d0 = {r.settings['d0']:g}" if args.method == "twin" else ""
            print(f"{args.loop} L = {1e3 * r.L:g} ms: lambda = {r.exponent:+.4f} "
                  f"+- {r.stderr:.4f} 1/s ({args.method}{extra}; "
                  f"{r.settings['seeds']} seeds x {r.settings['blocks']} blocks, "
                  f"{r.settings['duration']:g} s); "
                  f"per {r.sample_interval:g} s sample: {r.per_sample:+.4f}", flush=True)
    if args.plot is not None:
        from ros_fdsmc.analysis.lyapunov_figure import exponent_curve

        png = exponent_curve(out, args.plot)
        if not args.quiet:
            print(f"lyapunov: wrote {png}", file=sys.stderr)
    if args.json:
        print(json.dumps(out if len(out) > 1 else out[0], indent=2))
    return 0
