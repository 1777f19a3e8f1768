"""The robustness-to-delay section of ``ros-fdsmc reproduce``.

``robustness_section(ctx)`` runs :func:`ros_fdsmc.analysis.robustness.robustness_table`,
writes ``robustness.md`` and ``robustness.json`` under ``ctx.out`` and returns the report
section. ``ctx`` is any object with ``out`` (a directory) and optionally ``demo`` (bool: a
reduced grid), ``log`` (callable taking one line) and ``summary`` (dict: the section adds
``summary["robustness"]``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from ros_fdsmc.analysis.robustness import (
    CONTROLLERS,
    LOSSES,
    RANGES_MS,
    SCENARIOS,
    robustness_markdown,
    robustness_table,
)

#: The reduced grid of ``--demo`` (a few minutes instead of ~120 runs).
DEMO_GRID = {"controllers": tuple(c for c in CONTROLLERS if c[0] in ("pd", "fdsmc")),
             "scenarios": ("sync-nominal",), "ranges": ((15, 15), (10, 20)),
             "losses": (0.0, 0.05)}


def robustness_section(ctx: Any) -> tuple[str, str]:
    """Run the grid, write its files, return ``(title, markdown)`` (module docstring)."""
    out = Path(ctx.out)
    out.mkdir(parents=True, exist_ok=True)
    demo = bool(getattr(ctx, "demo", False))
    log = getattr(ctx, "log", None) or (lambda line: None)
    grid = DEMO_GRID if demo else {"controllers": CONTROLLERS, "scenarios": SCENARIOS,
                                   "ranges": RANGES_MS, "losses": LOSSES}
    t0 = time.perf_counter()
    rows = robustness_table(20.0, workers=2, progress=lambda i, n, r: log(
        f"robustness {i}/{n}: {r['label']}, {r['scenario']}, {r['range_ms']} ms, "
        f"loss {r['loss']:g}"), **grid)
    wall = time.perf_counter() - t0
    table = robustness_markdown(rows)
    (out / "robustness.md").write_text(table)
    (out / "robustness.json").write_text(json.dumps({"wall_s": wall, "rows": rows}, indent=1))
    summary = getattr(ctx, "summary", None)
    if isinstance(summary, dict):
        summary["robustness"] = {"wall_s": wall, "rows": rows}
    text = (f"{len(rows)} reference runs of 20 s ({wall:.0f} s wall): the slave's delay uniform "
            "on the range, seeded loss, the newest command arrived applied "
            "(docs/semantics.md); FDSMC and DSMC told the bounds.\n\n" + table +
            "\nHow the predictor uses the bounds: docs/controller.md, uncertain delay.")
    return "Robustness to an uncertain delay (jitter and loss)", text
