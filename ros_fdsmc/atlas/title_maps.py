"""The maps that answer the paper's title: robustness to an uncertain delay and 60 % uncertainty.

Per delay condition (jitter ``j`` = 0, 3, 5 ms around each cell's dead time, 5 % of the commands
lost in every condition; ``delay_jitter`` of :mod:`ros_fdsmc.atlas.delay_axes`) one atlas over
uncertainty 0-0.6 x true dead time 5-30 ms of the adaptive FDSMC, the FDSMC and the DSMC, the
delay unknown to every controller: the FDSMC/DSMC predictors assume the nominal 15 ms
(``assumed_dead_time`` axis at one value) and are told no bounds; for the ``afdsmc`` the same
15 ms is the start guess of its online identification. (The jitter is whole control periods:
3 ms stands for the 2.5 ms of the question.) Each condition's ``report.md`` and maps
(``map-*.png``, ``classes-*.png``) are in its directory; :func:`share_table` is the summary
"share of the box tracked" per controller and condition.

Run: ``python -m ros_fdsmc.atlas.title_maps --out DIR [--samples 20] [--workers 2]`` (resumes
finished chunks); ``ros-fdsmc reproduce`` runs it into ``DIR/title``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ros_fdsmc.atlas.axes import parse_axis
from ros_fdsmc.atlas.spec import AtlasSpec, auto_chunk

#: Delay conditions: jitter half-width (s), all with 5 % loss.
JITTERS = (0.0, 0.003, 0.005)
LOSS = 0.05
CONTROLLERS = ("afdsmc", "fdsmc", "dsmc")
#: The atlas's bar of "tracks well" (link-2 RMSE 5-20 s, rad), beside the class threshold.
FINE = 1e-4


def title_spec(jitter: float, samples: int = 20, duration: float = 20.0,
               controllers: tuple[str, ...] = CONTROLLERS, workers: int = 2) -> AtlasSpec:
    """The atlas of one delay condition (module docstring), chunked as ``ros-fdsmc atlas``
    chunks it for ``workers`` (so either command resumes the other's chunks)."""
    axes = dict(parse_axis(a) for a in (  # as the CLI's --axis options parse them
        "uncertainty=0,0.15,0.3,0.45,0.6", "dead_time=0.005:0.03:6", "assumed_dead_time=0.015",
        f"delay_jitter={jitter!r}", f"delay_loss={LOSS!r}"))
    spec = AtlasSpec(axes=axes,
                     samples=samples, controllers=controllers, duration=duration,
                     scenario="sync-nominal")
    return replace(spec, chunk=auto_chunk(spec.n_rows, workers))


def share_table(results: dict[float, dict]) -> str:
    """Markdown: per controller and delay condition, the share of runs that track / stay
    bounded / diverge over the whole box, and the share that tracks over its u >= 0.3 part
    and at u = 0.6 (with the share diverged and the share <= :data:`FINE` rad there)."""
    lines = ["| controller | jitter (ms) | runs | tracks | bounded | diverged | "
             "tracks, u >= 0.3 | u = 0.6: tracks / diverged / <= 1e-4 rad |",
             "|---|---|---|---|---|---|---|---|"]
    for j, res in results.items():
        for c, r in res.items():
            a, hi, top = r["all"], r["u>=0.3"], r["u=0.6"]
            lines.append(f"| {c} | ±{j * 1e3:g} | {r['n']} | {100 * a[0]:.0f} % | "
                         f"{100 * a[1]:.0f} % | {100 * a[2]:.0f} % | {100 * hi[0]:.0f} % | "
                         f"{100 * top[0]:.0f} % / {100 * top[2]:.0f} % / "
                         f"{100 * r['fine_top']:.0f} % ({r['n_top']} runs) |")
    return "\n".join(lines) + "\n"


def condition_summary(rows: list[dict], controllers: tuple[str, ...], late: str,
                      h: float = 1e-3) -> dict:
    """Per controller: class shares over the box, u >= 0.3 and u = 0.6 (``late``: the
    link-2 RMSE column the classes read), the u = 0.6 share <= :data:`FINE`, and the
    afdsmc's estimates over its tracking runs: median ``param_error``, mean identified dead
    time minus the applied command's mean age under newest arrival
    (:func:`~ros_fdsmc.control.arrival.effective_age` of the row's jitter, losses not
    counted: the dead time a fixed-delay model of the relay has) and the share within one
    period (``h``, s) of it."""
    from ros_fdsmc.atlas.classes import CLASSES
    from ros_fdsmc.control.arrival import effective_age

    def age(r):  # s
        d, j = round(r["dead_time"] / h), round(r.get("delay_jitter", 0.0) / h)
        return effective_age(max(d - j, 0), d + j) * h

    def shares(pool):
        return np.array([sum(r["class"] == k for r in pool) for k in CLASSES]) / max(len(pool), 1)

    out = {}
    for c in controllers:
        mine = [r for r in rows if r["controller"] == c]
        top = [r for r in mine if r["uncertainty"] == max(x["uncertainty"] for x in mine)]
        res = {"all": shares(mine), "u>=0.3": shares([r for r in mine if r["uncertainty"] >= 0.3]),
               "u=0.6": shares(top), "n": len(mine), "n_top": len(top),
               "fine_top": sum(r[late] <= FINE for r in top) / max(len(top), 1)}
        if "param_error" in mine[0] and c == "afdsmc":
            ok = [r for r in mine if r["class"] == "tracks"]
            res["param_error_median"] = float(np.nanmedian([r["param_error"] for r in ok])) \
                if ok else float("nan")
            off = np.array([r["dead_time_hat"] - age(r) for r in ok])
            res["dead_time_bias"] = float(off.mean()) if ok else float("nan")
            res["dead_time_found"] = float(np.mean(np.abs(off) <= 1.5 * h)) if ok else 0.0
        out[c] = res
    return out


def run(out: Path, samples: int = 20, duration: float = 20.0, workers: int | None = None,
        log=print) -> str:
    """Compute (or resume) every condition under ``out/jitter-<j>``; return the share table."""
    from ros_fdsmc.atlas.atlas_report import write_outputs
    from ros_fdsmc.atlas.classes import late_metric
    from ros_fdsmc.atlas.engine import run_atlas
    from ros_fdsmc.atlas.table import SPEC_FILE, assemble, load_table

    results: dict[float, dict] = {}
    for j in JITTERS:
        spec = title_spec(j, samples, duration, workers=workers or os.cpu_count() or 1)
        d = Path(out) / f"jitter-{j:g}"
        d.mkdir(parents=True, exist_ok=True)
        if (d / SPEC_FILE).is_file() and (d / SPEC_FILE).read_text() != spec.to_json():
            shutil.rmtree(d / "chunks", ignore_errors=True)  # another grid: start over
        (d / SPEC_FILE).write_text(spec.to_json())
        log(f"title maps: jitter ±{j * 1e3:g} ms, {spec.n_rows} runs -> {d}")
        run_atlas(spec, d, workers=workers, progress=True)
        assemble(spec, d)
        write_outputs(spec, d)
        rows = load_table(d)
        res = condition_summary(rows, spec.controllers, late_metric(duration),
                                spec.base.control_period)
        results[j] = res
    table = share_table(results) + estimates_table(results)
    (Path(out) / "share.md").write_text(table)
    return table


def estimates_table(results: dict[float, dict]) -> str:
    """Markdown: the afdsmc's estimates at the end of its tracking runs, per condition (empty
    without afdsmc)."""
    rows = [(j, res["afdsmc"]) for j, res in results.items() if "param_error_median" in
            res.get("afdsmc", {})]
    if not rows:
        return ""
    lines = ["", "afdsmc, tracking runs: model and dead time identified at the end (20 s)", "",
             "| jitter (ms) | median param_error | identified dead time minus the applied "
             "command's mean age: mean | within one period |", "|---|---|---|---|"]
    lines += [f"| ±{j * 1e3:g} | {100 * r['param_error_median']:.2g} % | "
              f"{r['dead_time_bias'] * 1e3:+.2f} ms | {100 * r['dead_time_found']:.0f} % |"
              for j, r in rows]
    return "\n".join(lines) + "\n"


#: The command that makes the title maps (``DIR`` of the user's choice).
COMMAND = "python -m ros_fdsmc.atlas.title_maps --out DIR --workers 2"


def title_section(out: Path, demo: bool, log) -> dict:
    """``ros-fdsmc reproduce``'s part: the title maps under ``out/title`` (not with ``demo``:
    3 x 1,800 runs of 20 s, about 10-15 min on 2 loaded cores; the section then names the
    command). Returns ``{"summary", "ours", "figures", "sections"}``."""
    import time

    title = "The maps that answer the title (uncertain delay x 60 % uncertainty)"
    if demo:
        return {"summary": {"run": False}, "ours": {}, "figures": [],
                "sections": [(title, "Not run by `--demo` (3 x 1,800 runs of 20 s, about "
                              "10-15 min on 2 cores): `ros-fdsmc reproduce` without `--demo`, "
                              f"or `{COMMAND}`; the last figures are in docs/atlas.md.\n")]}
    t0 = time.perf_counter()
    text = run(Path(out) / "title", log=log)
    wall = time.perf_counter() - t0
    figs = [(f"{c}, jitter ±5 ms + 5 % loss, delay unknown: share of each class",
             f"title/jitter-0.005/classes-{c}.png") for c in CONTROLLERS]
    intro = (f"Per delay condition one atlas over uncertainty 0-0.6 x true dead time 5-30 ms, "
             f"20 draws per cell, 20 s runs, 5 % loss, the delay unknown to every controller "
             f"(15 ms assumed, or the afdsmc's start guess); `{COMMAND}` ({wall:.0f} s here). "
             "Maps and reports in `title/jitter-*/`.\n\n")
    return {"summary": {"run": True, "wall_s": wall}, "ours": {}, "figures": figs,
            "sections": [(title, intro + text)]}


def main(argv: list[str] | None = None) -> int:
    """``python -m ros_fdsmc.atlas.title_maps``: see the module docstring."""
    p = argparse.ArgumentParser(prog="python -m ros_fdsmc.atlas.title_maps",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument("--samples", type=int, default=20, help="draws per cell (default 20)")
    p.add_argument("--duration", type=float, default=20.0, help="s per run (default 20)")
    p.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    a = p.parse_args(argv)
    from ros_fdsmc.errors import FdsmcError

    try:
        print(run(a.out, a.samples, a.duration, a.workers,
                  log=lambda m: print(m, file=sys.stderr)))
    except FdsmcError as exc:
        print(f"title_maps: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
