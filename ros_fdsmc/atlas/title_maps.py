"""The maps that answer the paper's title: robustness to an uncertain delay and 60 % uncertainty.

Per delay condition (jitter ``j`` = 0, 3, 5 ms around each cell's dead time, 5 % of the commands
lost in every condition; ``delay_jitter`` of :mod:`ros_fdsmc.atlas.delay_axes`) one atlas over
uncertainty 0-0.6 x true dead time 5-30 ms, the delay unknown to every controller: the
FDSMC/DSMC predictors assume the nominal 15 ms (``assumed_dead_time`` axis at one value) and
are told no bounds. (The jitter is whole control periods: 3 ms stands for the 2.5 ms of the
question.) Each condition's ``report.md`` and maps (``map-*.png``, ``classes-*.png``) are in
its directory; :func:`share_table` is the summary "share of the box tracked" per controller
and condition.

Run: ``python -m ros_fdsmc.atlas.title_maps --out DIR [--samples 20] [--workers 2]`` (resumes
finished chunks). The batched simulator runs ``fdsmc`` and ``dsmc``; the adaptive ``afdsmc``
has no batched form yet, so it is not in these maps.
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
CONTROLLERS = ("fdsmc", "dsmc")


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
    bounded / diverge, over the whole box and over its u >= 0.3 part."""
    lines = ["| controller | jitter (ms) | runs | tracks | bounded | diverged | tracks, u >= 0.3 |",
             "|---|---|---|---|---|---|---|"]
    for j, res in results.items():
        for c, (all_f, hi_f, n) in res.items():
            lines.append(f"| {c} | ±{j * 1e3:g} | {n} | {100 * all_f[0]:.0f} % | "
                         f"{100 * all_f[1]:.0f} % | {100 * all_f[2]:.0f} % | "
                         f"{100 * hi_f[0]:.0f} % |")
    return "\n".join(lines) + "\n"


def run(out: Path, samples: int = 20, duration: float = 20.0, workers: int | None = None,
        log=print) -> str:
    """Compute (or resume) every condition under ``out/jitter-<j>``; return the share table."""
    from ros_fdsmc.atlas.classes import CLASSES
    from ros_fdsmc.atlas.engine import run_atlas
    from ros_fdsmc.atlas.report import write_outputs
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
        res = {}
        for c in spec.controllers:
            mine = [r for r in rows if r["controller"] == c]
            hi = [r for r in mine if r["uncertainty"] >= 0.3]
            res[c] = tuple(np.array([sum(r["class"] == k for r in pool) for k in CLASSES])
                           / max(len(pool), 1) for pool in (mine, hi)) + (len(mine),)
        results[j] = res
    table = share_table(results)
    (Path(out) / "share.md").write_text(table)
    return table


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
