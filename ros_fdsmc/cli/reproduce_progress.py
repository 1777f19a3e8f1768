"""Progress of ``ros-fdsmc reproduce``: a line with an ETA before and after every stage.

:func:`run_sections` runs the report's sections in order and logs ``[i/n] name: start;
elapsed ..., ETA of the whole run ≈ ... s more`` and ``done in ... s``; :func:`eta` is the
``progress(i, n)`` callback of a stage with many runs (``label i/n, ..., ETA of this stage``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ros_fdsmc.analysis.paper_report import ReportContext

#: Wall time (s) of each section of a quiet ``--demo`` run on 2 cores (the stage walls of a
#: loaded run, ``metrics.json`` ``stage_wall_s``, scaled to the quiet ≈ 100 s total; the
#: continuous loop's section with ``--loop continuous``): what the ETA lines assume before the
#: run has measured its own pace.
TYPICAL_DEMO_S = {"chaos_one_robot": 2.0, "chaos_bifurcation": 15.0, "chaos_benettin": 22.0,
                  "chaos_continuous": 40.0, "results_start": 0.0,
                  "results_and_ablation": 0.5, "master_slave": 28.0,
                  "controller_comparison": 5.0, "delay_robustness": 6.5, "adaptive_fdsmc": 12.5,
                  "robustness_atlas": 9.0, "title_maps": 0.0, "chaos_summary": 0.0}
#: How much longer each section runs without ``--demo`` (rough, for the ETA only) ...
FULL_FACTOR = 8.0
#: ... except these, measured apart (s): the 74 results runs (partly behind the graph runs),
#: the one-robot runs with their 2100 s Poincaré runs, the title maps (3 x 1,800 20 s runs,
#: not run by --demo).
TYPICAL_FULL_S = {"results_and_ablation": 60.0, "chaos_one_robot": 90.0,
                  "controller_comparison": 0.5, "title_maps": 600.0}


def _typical(ctx: ReportContext, section: Callable) -> float:
    name = section.__name__
    if name == "chaos_continuous" and ctx.shared.get("loop") != "continuous":
        return 0.0
    if not ctx.demo and name in TYPICAL_FULL_S:
        return TYPICAL_FULL_S[name]
    return TYPICAL_DEMO_S.get(name, 5.0) * (1.0 if ctx.demo else FULL_FACTOR)


def run_sections(ctx: ReportContext, sections: list[Callable[[ReportContext], None]]) -> None:
    """Run ``sections`` in order, with a progress line and an ETA before and after each.

    The ETA is the typical time of the remaining sections (:data:`TYPICAL_DEMO_S`) scaled by
    this run's pace so far (elapsed / typical time of the sections done), so a loaded machine
    gets a proportionally longer ETA. Each section's wall time goes to
    ``summary["stage_wall_s"]``.
    """
    t0 = time.perf_counter()
    walls = ctx.summary.setdefault("stage_wall_s", {})
    n = len(sections)
    for i, section in enumerate(sections):
        name = section.__name__
        typ_done = sum(_typical(ctx, s) for s in sections[:i])
        elapsed = time.perf_counter() - t0
        pace = elapsed / typ_done if typ_done > 0 and elapsed > 1.0 else 1.0
        rest = pace * sum(_typical(ctx, s) for s in sections[i:])
        if _typical(ctx, section) > 0:
            ctx.log(f"[{i + 1}/{n}] {name}: start; elapsed {elapsed:.0f} s, "
                    f"ETA of the whole run ≈ {rest:.0f} s more")
        ts = time.perf_counter()
        section(ctx)
        walls[name] = round(time.perf_counter() - ts, 2)
        if _typical(ctx, section) > 0:
            ctx.log(f"[{i + 1}/{n}] {name}: done in {walls[name]:.0f} s")


def eta(ctx: ReportContext, label: str, every: float = 5.0) -> Callable[..., None]:
    """A ``progress(i, n, *rest)`` callback logging ``label i/n`` with this stage's ETA, at
    most once per ``every`` wall seconds (and at the end)."""
    t0 = time.perf_counter()
    last = [t0]

    def progress(i: int, n: int, *_rest: object) -> None:
        now = time.perf_counter()
        if i < n and (i <= 0 or now - last[0] < every):
            return
        last[0] = now
        el = now - t0
        ctx.log(f"{label} {i}/{n}, {el:.0f} s, ETA of this stage ≈ {el / i * (n - i):.0f} s")

    return progress
