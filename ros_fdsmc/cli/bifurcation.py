"""``ros-fdsmc bifurcation``: the bifurcation diagram of the delayed robot against L (Fig. 2)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ros_fdsmc.core.validate import positive, positive_int, whole_periods
from ros_fdsmc.errors import ParameterError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``bifurcation``."""
    p = sub.add_parser(
        "bifurcation", help="bifurcation diagram: local maxima of theta2 against dead time L",
        description="Simulate one robot under the paper's delayed PD per dead time L (batched, "
                    "spread over the cores), keep the local maxima of theta2 after the "
                    "transient and write bifurcation.png and bifurcation.npz to --out. L must "
                    "be whole control periods: use --control-period for a finer L grid (each "
                    "halving doubles the run time).")
    p.add_argument("--L-min", type=float, default=1e-3, metavar="S",
                   help="smallest dead time in s (default %(default)s)")
    p.add_argument("--L-max", type=float, default=20e-3, metavar="S",
                   help="largest dead time in s (default %(default)s; above ~24 ms the 1 ms "
                        "RK4 step diverges)")
    p.add_argument("--n", type=int, default=20, metavar="N",
                   help="number of dead times, evenly spaced from L-min to L-max, each a whole "
                        "number of control periods (default %(default)s)")
    p.add_argument("--duration", type=float, default=100.0, metavar="S",
                   help="simulated time per robot in s (default %(default)s)")
    p.add_argument("--transient", type=float, default=50.0, metavar="S",
                   help="discard maxima before this time in s (default %(default)s)")
    p.add_argument("--control-period", type=float, default=1e-3, metavar="S",
                   help="control period h in s: the grid of L and the RK4 step "
                        "(default %(default)s)")
    p.add_argument("--loop", choices=("digital", "continuous"), default="digital",
                   help="digital: the graph's sampled PD held over h (default); continuous: the "
                        "paper's delay-differential equation, RK4 step = --control-period "
                        "(docs/semantics.md)")
    p.add_argument("--L-step", type=float, default=None, metavar="S",
                   help="spacing of the dead times in s instead of --n (a whole number of "
                        "control periods)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes (default: all cores)")
    p.add_argument("--out", default=".", metavar="DIR",
                   help="directory for bifurcation.png and bifurcation.npz (default: .)")
    p.add_argument("--json", action="store_true",
                   help="print a summary per L (number of maxima, distinct values, range) "
                        "as JSON on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def l_grid(L_min: float, L_max: float, n: int, h: float):
    """``n`` dead times from ``L_min`` to ``L_max`` (s), each a whole number of ``h``.

    Raises ParameterError if the ends are off the grid, ``L_min > L_max``, ``n < 1``, or the
    grid cannot hold ``n`` distinct values.
    """
    import numpy as np

    n = positive_int("n", n)
    d0 = whole_periods("L_min", L_min, h, minimum=0)
    d1 = whole_periods("L_max", L_max, h, minimum=0)
    if d0 > d1:
        raise ParameterError(f"`L_min` = {L_min!r} s must not exceed `L_max` = {L_max!r} s")
    if n == 1:
        return np.array([d0 * h])
    if d1 - d0 < n - 1:
        raise ParameterError(
            f"`n` = {n} values do not fit between {L_min!r} and {L_max!r} s on the "
            f"{h!r} s grid (at most {d1 - d0 + 1}); lower --n or --control-period"
        )
    steps = (d1 - d0) / (n - 1)
    if abs(steps - round(steps)) > 1e-9:
        raise ParameterError(
            f"`n` = {n} values from {L_min!r} to {L_max!r} s are not whole control periods "
            f"of {h!r} s apart (spacing {steps:g} periods); choose n - 1 dividing "
            f"{d1 - d0}"
        )
    return (d0 + round(steps) * np.arange(n)) * h


def run(args: argparse.Namespace) -> int:
    """Compute the diagram and write the files."""
    import numpy as np

    from ros_fdsmc.analysis.bifurcation_diagram import bifurcation_diagram

    h = positive("control_period", args.control_period)
    n = args.n
    if args.L_step is not None:
        per = whole_periods("L_step", positive("L_step", args.L_step), h, minimum=1)
        n = (whole_periods("L_max", args.L_max, h, minimum=0)
             - whole_periods("L_min", args.L_min, h, minimum=0)) // per + 1
    L = l_grid(args.L_min, args.L_max, n, h)
    duration = positive("duration", args.duration)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"`--out` = {args.out!r} exists and is not a directory")
    t0 = time.perf_counter()
    last = [0.0]

    def progress(k: int, n: int) -> None:
        now = time.perf_counter()
        if args.quiet or now - last[0] < 1.0:
            return
        last[0] = now
        print(f"bifurcation: {100 * k / max(n, 1):5.1f} % ({len(L)} robots, "
              f"{now - t0:.0f} s)", file=sys.stderr, flush=True)

    res = bifurcation_diagram(L, duration=duration, transient=args.transient,
                              control_period=h, workers=args.workers, progress=progress,
                              loop=args.loop)
    wall = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    from ros_fdsmc.analysis.bifurcation_diagram import diagram_figure

    png = diagram_figure(res, out / "bifurcation.png")
    npz = out / "bifurcation.npz"
    np.savez_compressed(npz, **res.to_dict())
    if not args.quiet:
        print(f"bifurcation: {wall:.1f} s; wrote {png} and {npz}", file=sys.stderr)
    if args.json:
        rows = []
        for i, Li in enumerate(res.L):
            m = res.maxima_at(i)
            rows.append({"L": float(Li), "n_maxima": int(m.size),
                         "n_distinct": res.n_distinct(i), "diverged": bool(res.diverged[i]),
                         "min": float(m.min()) if m.size else None,
                         "max": float(m.max()) if m.size else None})
        print(json.dumps({"wall_s": wall, "png": str(png), "npz": str(npz),
                          "duration": res.duration, "transient": res.transient,
                          "control_period": h, "loop": res.loop, "L": rows}, indent=2))
    return 0
