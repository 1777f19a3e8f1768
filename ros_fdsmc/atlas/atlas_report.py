"""The atlas's report: marginal tables per axis, heat maps, reproduce commands, and the
section ``ros-fdsmc reproduce`` embeds."""

from __future__ import annotations

import shlex
import shutil
import time
from pathlib import Path

import numpy as np
import yaml

from ros_fdsmc.atlas.classes import CLASSES, MIN_DRAWS_FOR_PERCENTILES, TRACKS, class_of
from ros_fdsmc.atlas.delay_axes import DELAY_AXES, delay_flags
from ros_fdsmc.atlas.maps import class_maps, heat_maps, metric_for
from ros_fdsmc.atlas.spec import AtlasSpec, row_param_file, row_scenario
from ros_fdsmc.atlas.table import load_table


def reproduce_command(spec: AtlasSpec, out: Path, r: int) -> str:
    """Write ``out/params/row-R.yaml`` and return the command that re-runs row ``r`` alone.

    Rows without measurement noise get ``ros-fdsmc simulate``; noisy rows ``ros-fdsmc atlas
    replay`` (the same options; it applies the file's ``measurement_noise`` block). Rows of
    the delay axes carry the ``--delay-*`` options of their relay (with the row's delay seed,
    :mod:`ros_fdsmc.atlas.delay_axes`; the parameter file holds them too).
    """
    row = spec.row(r)
    path = Path(out) / "params" / f"row-{r}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"# atlas row {r}: {row}\n" + yaml.safe_dump(row_param_file(spec, row),
                                                                 sort_keys=False))
    sc, noise = row_scenario(spec, row)
    cmd = ["ros-fdsmc", "atlas", "replay"] if noise.active else ["ros-fdsmc", "simulate"]
    cmd += ["--scenario", spec.scenario, "--controller", row["controller"],
            "--duration", repr(spec.duration), "--params", str(path)]
    if any(k in row for k in DELAY_AXES):
        cmd += delay_flags(sc.slave.delay, sc.control_period)
    cmd += ["--json"]
    return shlex.join(cmd)


def _fmt(v: float) -> str:
    return "diverged" if not np.isfinite(v) else f"{v:.3g}"


def _classes(spec: AtlasSpec, rows: list[dict]) -> np.ndarray:
    """Share of ``rows`` in each class of :data:`CLASSES`."""
    cls = [r.get("class") or class_of(r, spec.duration) for r in rows]
    return np.array([cls.count(c) for c in CLASSES], dtype=float) / max(len(cls), 1)


def _stats_cell(spec: AtlasSpec, pool: list[dict]) -> str:
    """Median / p95 (>= 20 draws), else the draws themselves; then the class shares."""
    a = np.array([np.inf if r["diverged"] else r[metric_for(spec)] for r in pool])
    if a.size >= MIN_DRAWS_FOR_PERCENTILES:
        head = (f"{_fmt(np.percentile(a, 50, method='inverted_cdf'))} / "
                f"{_fmt(np.percentile(a, 95, method='inverted_cdf'))}")
    else:
        head = "draws " + ", ".join(_fmt(v) for v in np.sort(a))
    f = _classes(spec, pool)
    return f"{head}; {100 * f[0]:.0f} % tr, {100 * f[1]:.0f} % bd, {100 * f[2]:.0f} % div"


def marginals(spec: AtlasSpec, rows: list[dict]) -> str:
    """Markdown: per controller and axis value, median/p95 link-2 RMSE (the draws when
    fewer than 20) and the share of each class (pooled over the other axes and the draws)."""
    lines = []
    for name, values in spec.axes.items():
        lines += [f"\n**{name}** (pooled over the other axes and the draws; tracks = "
                  f"{metric_for(spec)} <= {TRACKS:g} rad)\n",
                  "| controller | " + " | ".join(f"{v:g}" for v in values) + " |",
                  "|---|" + "---|" * len(values)]
        for c in spec.controllers:
            cells = [_stats_cell(spec, [r for r in rows if r["controller"] == c
                                        and r[name] == v]) for v in values]
            lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n\nCells: median / 95th percentile link-2 RMSE (rad), or " \
        f"the draws when fewer than {MIN_DRAWS_FOR_PERCENTILES}; share of runs that track " \
        "(tr), stay bounded without tracking (bd), diverge (div).\n"


def summary(spec: AtlasSpec, rows: list[dict]) -> dict:
    """Per-controller counts: runs, share of each class, median RMSE."""
    out = {}
    for c in spec.controllers:
        pool = [r for r in rows if r["controller"] == c]
        a = np.array([np.inf if r["diverged"] else r[metric_for(spec)] for r in pool])
        f = _classes(spec, pool)
        out[c] = {"runs": int(a.size), "tracking_fraction": float(f[0]),
                  "bounded_fraction": float(f[1]), "diverged_fraction": float(f[2]),
                  "median_rmse_link2": float(np.percentile(a, 50, method="inverted_cdf"))}
    return out


def write_outputs(spec: AtlasSpec, out: Path, runs_per_s: float | None = None) -> dict:
    """Heat maps and ``report.md`` from the assembled table; return the summary."""
    rows = load_table(out)
    figs = (heat_maps(spec, rows, out) + class_maps(spec, rows, out)) if spec.axes else []
    summ = summary(spec, rows)
    axes = ", ".join(f"{k} ({len(v)} values, {min(v):g}..{max(v):g})"
                     for k, v in spec.axes.items()) or "none"
    speed = f" Computed at {runs_per_s:.1f} runs/s." if runs_per_s else ""
    text = [f"# Robustness atlas\n\n{spec.n_rows} runs: controllers {', '.join(spec.controllers)};"
            f" axes {axes}; {spec.samples} Monte-Carlo draws per cell (seeds {spec.seed}.."
            f"{spec.seed + spec.samples - 1}); base scenario {spec.scenario}, {spec.duration:g} s."
            f"{speed} Model and engines: docs/atlas.md. Table: `atlas.csv`; re-run a row "
            "alone with `ros-fdsmc atlas show DIR ROW`.\n",
            f"| controller | runs | tracks | bounded | diverged | median {metric_for(spec)} "
            "(rad) |", "|---|---|---|---|---|---|"]
    for c, s in summ.items():
        text.append(f"| {c} | {s['runs']} | {100 * s['tracking_fraction']:.0f} % | "
                    f"{100 * s['bounded_fraction']:.0f} % | "
                    f"{100 * s['diverged_fraction']:.0f} % | "
                    f"{_fmt(s['median_rmse_link2'])} |")
    text.append(marginals(spec, rows))
    for cap, f in figs:
        text.append(f"![{cap}]({f})\n\n*{cap}; circles/squares: the paper's nominal and "
                    "Eq. 26 operating points.*\n")
    (Path(out) / "report.md").write_text("\n".join(text))
    return {"summary": summ, "figures": figs, "marginals": marginals(spec, rows)}


#: The grids ``ros-fdsmc reproduce`` runs (``--demo`` finishes in well under a minute).
DEMO_GRID = dict(axes={"uncertainty": (0.0, 0.3, 0.6, 0.9), "dead_time": (0.01, 0.015, 0.02)},
                 samples=2, controllers=("fdsmc",), duration=6.0, chunk=12)
FULL_GRID = dict(axes={"uncertainty": tuple(np.round(np.linspace(0, 0.9, 10), 3)),
                       "dead_time": tuple(np.round(np.linspace(0.005, 0.03, 6), 3))},
                 samples=4, controllers=("fdsmc", "dsmc", "smc-bl", "pd"), duration=20.0)


def atlas_section(out: Path, demo: bool, log) -> dict:
    """Run the reproduction's atlas under ``out/atlas``; return what the report embeds.

    Returns
    -------
    dict
        ``{"summary", "ours", "figures": [(caption, relpath)], "sections": [(title, md)]}``.
    """
    from ros_fdsmc.atlas.engine import run_atlas
    from ros_fdsmc.atlas.table import SPEC_FILE, assemble

    t0 = time.perf_counter()
    spec = AtlasSpec(**(DEMO_GRID if demo else FULL_GRID))
    d = Path(out) / "atlas"
    d.mkdir(parents=True, exist_ok=True)
    if (d / SPEC_FILE).is_file() and (d / SPEC_FILE).read_text() != spec.to_json():
        shutil.rmtree(d / "chunks", ignore_errors=True)  # another grid's chunks: start over
    (d / SPEC_FILE).write_text(spec.to_json())
    log(f"atlas: {spec.n_rows} runs ({'demo' if demo else 'full'} grid)")
    prog = run_atlas(spec, d, progress=False)
    assemble(spec, d)
    res = write_outputs(spec, d, runs_per_s=prog.rate or None)
    wall = time.perf_counter() - t0
    log(f"atlas: done in {wall:.0f} s")
    f = res["summary"].get("fdsmc", {})
    ours = {"atlas_fdsmc": (f"{100 * f.get('tracking_fraction', 0):.0f} % of {f.get('runs', 0)} "
                            f"runs track (link-2 RMSE <= {TRACKS:g} rad), "
                            f"{100 * f.get('diverged_fraction', 0):.0f} % diverge")}
    return {"summary": {**res["summary"], "wall_s": wall}, "ours": ours,
            "figures": [(cap, f"atlas/{p}") for cap, p in res["figures"]],
            "sections": [("Robustness atlas (batched reference simulation)",
                          f"Grid: {spec.n_rows} runs; full report in `atlas/report.md`.\n"
                          + res["marginals"])]}
