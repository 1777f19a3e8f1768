"""``reproduce``'s results stage: the ablation, the headline table and ``results.json``.

The full run makes every run of :func:`~ros_fdsmc.analysis.results_tables.all_specs` (the
headline table, the ablation from the paper's law to ``fdsmc``, the controller comparison):
:func:`results_start` starts them on one niced process before the node-graph runs (which
leave a core mostly idle), :func:`results_and_ablation` collects them on two, writes
``results.json`` (each entry with the command that prints it: the committed copy is
``docs/results.json``) and ``ablation.md``, and puts the ablation first in the report.

``--demo`` keeps today's time: it runs none of them. Its report shows the ablation from the
committed ``docs/results.json``, says so, and checks the file against the demo's own
node-graph runs of ``fdsmc`` (the graph equals the reference bit for bit, so the RMSEs must be
the file's exactly).
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

from ros_fdsmc.cli.reproduce_progress import eta

if TYPE_CHECKING:
    from ros_fdsmc.analysis.paper_report import ReportContext

#: What the report says under the ablation table.
NOTE = ("\nStep 1 is the paper's law as we read it (docs/controller.md); the `fdsmc` rows "
        "are a redesign, not the paper's controller. Every number here and in README's "
        "results tables is in `results.json` with the command that prints it.")


def results_start(ctx: ReportContext) -> None:
    """Start the results runs on one process (the full run; the demo runs none)."""
    if ctx.demo:
        return
    from ros_fdsmc.analysis.results_file import BackgroundRuns
    from ros_fdsmc.analysis.results_tables import all_specs

    bg = BackgroundRuns(all_specs(), workers=1)
    ctx.shared["results_runs"] = bg
    ctx.log(f"results: {len(bg.specs)} reference runs of 20 s started in the background "
            "(headline table, ablation, controller comparison)")


def results_and_ablation(ctx: ReportContext) -> None:
    """Collect (or, without :func:`results_start`, make) the results runs; write
    ``results.json`` and ``ablation.md``; the ablation is the report's first section. The
    demo uses the committed file instead (module docstring)."""
    from ros_fdsmc.analysis.ablation import ablation_markdown
    from ros_fdsmc.analysis.results_file import write_results
    from ros_fdsmc.analysis.results_tables import all_entries, all_specs

    if ctx.demo:
        _demo_from_committed(ctx)
        return
    bg = ctx.shared.pop("results_runs", None)
    if bg is not None:  # started by results_start before the graph runs
        ctx.log(f"results: collecting {len(bg.specs)} reference runs, 2 processes")
        entries = bg.collect(workers=2, progress=eta(ctx, "results: run"))
    else:
        n = len({s.command() for _, s, _ in all_specs()})
        ctx.log(f"results: {n} reference runs of 20 s (headline table, ablation, controller "
                "comparison), 2 processes")
        entries = all_entries(workers=2, progress=eta(ctx, "results: run"))
    ctx.shared["results"] = entries
    write_results(ctx.out / "results.json", entries, "ros-fdsmc reproduce")
    table = ablation_markdown(entries)
    (ctx.out / "ablation.md").write_text(table)
    ctx.summary["results_file"] = {"path": "results.json", "entries": len(entries)}
    ctx.sections.insert(0, ("From the paper's law to `fdsmc`, one change at a time",
                            table + NOTE))


def _demo_from_committed(ctx: ReportContext) -> None:
    """The demo's ablation section: the committed file's table, checked against the demo's
    graph runs of ``fdsmc`` where they overlap."""
    from ros_fdsmc.analysis.ablation import ablation_markdown
    from ros_fdsmc.analysis.results_file import load_results
    from ros_fdsmc.core.params_file import config_dir

    path = config_dir().parent / "docs" / "results.json"
    if not path.is_file():
        ctx.log(f"results: {path} not found (an installed copy?): no ablation in the demo")
        return
    entries = load_results(path)
    checks = []
    for scen in ("sync-nominal", "sync-uncertain"):
        ours = (ctx.summary.get(scen) or {}).get("rmse")
        e = entries.get(f"headline/fdsmc/{scen}")
        if ours and e:
            same = json.dumps(ours, sort_keys=True) == json.dumps(e["metrics"]["rmse"],
                                                                    sort_keys=True)
            checks.append({"scenario": scen, "equal": same})
    ctx.summary["results_file"] = {"path": str(path), "entries": len(entries),
                                   "checked_against_graph_runs": checks}
    verdict = "; ".join(f"{c['scenario']}: {'equal' if c['equal'] else 'DIFFERENT'}"
                        for c in checks) or "no graph run to compare"
    ctx.log(f"results: the ablation from {path.name} (not re-run in --demo); its fdsmc "
            f"RMSEs against this run's graph runs: {verdict}")
    ctx.sections.insert(0, (
        "From the paper's law to `fdsmc`, one change at a time (from docs/results.json)",
        f"`--demo` does not re-run these {len(entries)} entries: the table is the committed "
        "`docs/results.json` (`ros-fdsmc reproduce` without `--demo` regenerates it). This "
        f"run's node-graph fdsmc RMSEs against the file: {verdict}.\n\n"
        + ablation_markdown(entries) + NOTE))
