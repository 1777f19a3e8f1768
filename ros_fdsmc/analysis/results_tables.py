"""The README's results tables, rendered from the results file.

:data:`HEADLINE` lists the runs of README's headline table (key, spec, label); together with
the ablation (:mod:`ros_fdsmc.analysis.ablation`) they are every entry ``ros-fdsmc reproduce``
writes to ``results.json``. :func:`readme_tables` renders the Markdown that README's
"Results" section shows between :data:`BEGIN` and :data:`END`; a test checks that README holds
exactly what the committed ``docs/results.json`` renders, and that every command of the file
prints the numbers stored for it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ros_fdsmc.analysis.ablation import ablation_markdown, ablation_specs
from ros_fdsmc.analysis.results_file import RunSpec, fmt3, rmse2, run_entries, tv

BEGIN, END = "<!-- results tables: begin -->", "<!-- results tables: end -->"
JITTER = {"delay_model": "uniform", "delay_min": 0.01, "delay_max": 0.02, "delay_loss": 0.05}
#: (key, spec, label, paper's link-2 RMSE or None) of README's headline table.
HEADLINE: tuple[tuple[str, RunSpec, str, float | None], ...] = (
    ("headline/fdsmc/sync-nominal", RunSpec("sync-nominal", "fdsmc"),
     "nominal slave, `fdsmc`, torque through the 15 ms dead time", 7.089e-5),
    ("headline/fdsmc/sync-uncertain", RunSpec("sync-uncertain", "fdsmc"),
     "60 % uncertain slave (Eq. 26), `fdsmc`, through the dead time", 1.675e-2),
    ("headline/afdsmc/sync-uncertain", RunSpec("sync-uncertain", "afdsmc"),
     "Eq. 26 slave, adaptive FDSMC (`afdsmc`, identifies the slave online)", 1.675e-2),
    ("headline/afdsmc/sync-nominal", RunSpec("sync-nominal", "afdsmc"),
     "nominal slave, `afdsmc`", 7.089e-5),
    ("headline/fdsmc-jitter/sync-nominal",
     RunSpec("sync-nominal", "fdsmc", params=("msgs_config/params/delay-bounds-10-20ms.yaml",),
             delay=JITTER),
     "nominal slave, `fdsmc` told the bounds, delay uniform 10–20 ms, 5 % loss", None),
    ("headline/fdsmc-jitter-untold/sync-nominal", RunSpec("sync-nominal", "fdsmc", delay=JITTER),
     "the same delay, `fdsmc` not told the bounds (predictor assumes a fixed 15 ms)", None),
)


#: ``--params`` file of each override of the controller comparison's variants
#: (:data:`ros_fdsmc.analysis.compare.VARIANTS`).
VARIANT_FILES = {(("surface", "paper"),): "msgs_config/params/variants/paper-surface.yaml",
                 (("compensation", "none"),): "msgs_config/params/variants/no-compensation.yaml"}


#: The comparison rows ``--demo`` keeps: these variants, through the relay.
DEMO_VARIANTS = ("pd", "paper", "fdsmc", "smc (sgn)")


def comparison_specs(demo: bool = False) -> list[tuple[str, RunSpec, str]]:
    """``(key, spec, label)`` of docs/controller.md's comparison table, in its row order
    (scenario, placement, variant; :func:`ros_fdsmc.analysis.compare.controller_table`);
    ``demo``: only :data:`DEMO_VARIANTS` through the relay."""
    from ros_fdsmc.analysis.compare import PLACEMENTS, SCENARIOS, VARIANTS

    out = []
    for scen in SCENARIOS:
        for pl in (("through-relay",) if demo else PLACEMENTS):
            for label, kind, ov in VARIANTS:
                if demo and label not in DEMO_VARIANTS:
                    continue
                params = (VARIANT_FILES[tuple(sorted(ov.items()))],) if ov else ()
                out.append((f"comparison/{label}/{scen}/{pl}", RunSpec(scen, kind, pl, params),
                            label))
    return out


def all_specs(demo: bool = False) -> list[tuple[str, RunSpec, str]]:
    """``(key, spec, what)`` of every entry of the results file: headline, ablation and the
    controller comparison (``demo``: its reduced rows, :data:`DEMO_VARIANTS`)."""
    return ([(k, s, label) for k, s, label, _ in HEADLINE] + ablation_specs()
            + comparison_specs(demo))


def all_entries(workers: int | None = None,
                progress: Callable[[int, int, RunSpec], None] | None = None,
                demo: bool = False) -> dict[str, dict[str, Any]]:
    """Run every entry of the results file over one process pool (key -> entry)."""
    return run_entries(all_specs(demo), workers=workers, progress=progress)


def comparison_rows(entries: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """The comparison entries as the rows :func:`~ros_fdsmc.analysis.compare.table_markdown`
    prints (label, surface, placement, scenario, rmse, chattering)."""
    from ros_fdsmc.sim.controllers import resolved_config

    rows = []
    for k, spec, label in comparison_specs():  # every row there is, in table order
        if k not in entries:
            continue
        cfg = resolved_config(spec.build())
        m = entries[k]["metrics"]
        rows.append({"label": label, "controller": spec.controller,
                     "surface": getattr(cfg, "surface", "-") if cfg is not None else "-",
                     "placement": spec.placement, "scenario": spec.scenario,
                     "rmse": m["rmse"], "chattering": m["chattering"],
                     "diverged": m["diverged"], "command": entries[k]["command"]})
    return rows


def controller_doc_table(entries: dict[str, dict[str, Any]]) -> str:
    """docs/controller.md's comparison table between :data:`BEGIN` and :data:`END`."""
    from ros_fdsmc.analysis.compare import table_markdown

    return (BEGIN + "\n" + table_markdown(comparison_rows(entries)) + "\nEach row: "
            "`ros-fdsmc simulate --scenario S --controller C --delay-placement P [--params "
            "msgs_config/params/variants/...] --json`, the exact command per row in "
            "[results.json](results.json) (`comparison/<controller>/<scenario>/<placement>`).\n"
            + END)


def headline_markdown(entries: dict[str, dict[str, Any]]) -> str:
    """README's headline table: label, RMSE, paper, TV, and the command of each row."""
    lines = ["| scenario | link-2 RMSE 5–20 s (rad) | paper | torque total variation (N·m/s) |"
             " command |", "|---|---|---|---|---|"]
    for k, _, label, paper in HEADLINE:
        e = entries.get(k)
        if e is None:
            continue
        m = e["metrics"]
        d = bool(m["diverged"])
        lines.append(f"| {label} | {fmt3(rmse2(m), d)} | "
                     f"{'—' if paper is None else f'{paper:g}'} | "
                     f"{'–' if d else fmt3(tv(m))} | `{e['command']}` |")
    return "\n".join(lines) + "\n"


def readme_tables(entries: dict[str, dict[str, Any]]) -> str:
    """The block README shows between :data:`BEGIN` and :data:`END`: the ablation first,
    then the headline table."""
    return (BEGIN + "\n" + "**From the paper's law to `fdsmc`, one change at a time** "
            "(cells: link-2 RMSE over [5, 20] s in rad / torque TV in N·m/s):\n\n"
            + ablation_markdown(entries) + "\n**The project's controllers** (reference "
            "simulation, 20 s, h = 1 ms; the node graph gives the same doubles):\n\n"
            + headline_markdown(entries) + END)
