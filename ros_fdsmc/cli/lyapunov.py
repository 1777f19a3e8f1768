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
        description="Benettin's method on the delay system (robot state and the torques in "
                    "the delay line perturbed together). Prints the exponent in 1/s and the "
                    "per-sample value lambda*dt at dt = 0.05 s, the unit-less form the paper's "
                    "0.041 appears to use.")
    p.add_argument("--L", type=float, nargs="+", default=[0.015], metavar="S",
                   help="dead time(s) in s, whole control periods (default 0.015)")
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
    p.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Estimate and print the exponent for each L."""
    from ros_fdsmc.analysis.delay_lyapunov import max_lyapunov_delay

    h = positive("control_period", args.control_period)
    dt = h if args.loop == "digital" else positive("dde_step", args.dde_step)
    for L in args.L:  # validate everything before the first long run
        whole_periods("L", L, dt, minimum=0 if args.loop == "digital" else 1)
    positive("duration", args.duration)
    positive_int("blocks", args.blocks)
    non_negative("align", args.align)
    out = []
    for L in args.L:
        t0 = time.perf_counter()
        last = [t0]

        def progress(k: int, n: int, L: float = L, t0: float = t0, last: list = last) -> None:
            now = time.perf_counter()
            if args.quiet or now - last[0] < 1.0:
                return
            last[0] = now
            print(f"lyapunov L = {1e3 * L:g} ms: {100 * k / max(n, 1):5.1f} % "
                  f"({now - t0:.0f} s)", file=sys.stderr, flush=True)

        r = max_lyapunov_delay(L, duration=args.duration, transient=args.transient,
                               seeds=args.seeds, control_period=h,
                               sample_interval=args.sample_interval, progress=progress,
                               loop=args.loop, dde_step=dt, align=args.align,
                               blocks=args.blocks)
        row = r.to_dict()
        row["wall_s"] = time.perf_counter() - t0
        out.append(row)
        if not args.json:
            print(f"{args.loop} L = {1e3 * r.L:g} ms: lambda = {r.exponent:+.4f} "
                  f"+- {r.stderr:.4f} 1/s "
                  f"({r.settings['seeds']} seeds x {r.settings['blocks']} blocks, "
                  f"{r.settings['duration']:g} s); "
                  f"per {r.sample_interval:g} s sample: {r.per_sample:+.4f}")
    if args.json:
        print(json.dumps(out if len(out) > 1 else out[0], indent=2))
    return 0
