"""The reproduction report: every number of the paper next to ours, with the reason for each
difference, and the figures embedded (Markdown)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: The paper's numbers, quoted as printed (Sec. 4.1 and 5).
PAPER = {
    "lyapunov_chaotic": ("0.041", "maximum Lyapunov exponent, one robot, L = 15 ms (no unit)"),
    "lyapunov_controlled": ("0.0032", "maximum Lyapunov exponent, controlled master-slave"),
    "rmse_nominal": ("7.089e-5", "RMSE of link 2, nominal slave (window not stated)"),
    "rmse_uncertain": ("1.675e-2", "RMSE of link 2, 60 % uncertain slave (window not stated)"),
}

WHY = {
    "lyapunov_chaotic": (
        "The paper gives no unit, method or sampling. Ours is in 1/s, with its estimator and "
        "run length beside it; the per-sample value at Δt = 0.05 s is λ·0.05. Neither form can "
        "be matched to the unit-less 0.041 without the paper's Δt, so we compare signs (chaos: "
        "positive) and say which value is which."),
    "lyapunov_controlled": (
        "Rosenstein on the slave's θ2 (100 Hz). A synchronised slave follows the periodic master, "
        "so the honest value is ≤ 0 (neighbours converge onto a stable "
        "periodic orbit) and the verdict 'not chaotic'; the paper's small positive "
        "0.0032 has no unit and is within the method's noise of zero."),
    "rmse_nominal": (
        "Our window is stated (steady state 5–20 s and whole controlled run 0.1–20 s). The "
        "paper's surface and gains read literally do not synchronise (ablation, step 1); "
        "ours is a redesign, the project's FDSMC (position surface, λ = 0.1, boundary layer, "
        "dead-time predictor), with the torque passing the slave's 15 ms dead time."),
    "rmse_uncertain": (
        "Same controller, nominal model inside, real slave with Eq. 26 parameters. The "
        "uncertain robot is unstable under the delayed PD alone, so the FDSMC is active from "
        "t = 0 (not 0.1 s) in this scenario."),
}


def estimator_label(d: dict[str, Any]) -> str:
    """Estimator and run length of a Lyapunov result's record (``to_dict()`` of
    :func:`~ros_fdsmc.analysis.delay_lyapunov.max_lyapunov_delay`: method, duration,
    transient, seeds, blocks, d0 when it has them), e.g. ``"tangent Benettin, 60 s after a
    20 s transient, 2 seeds × 2 blocks"``. A record without ``method`` is the twin estimate."""
    method = d.get("method")
    if method is None or method == "twin":
        name = "twin Benettin" + (f" (d0 = {d['d0']:g})" if d.get("d0") is not None else "")
    else:
        name = str(method) if "benettin" in str(method).lower() else f"{method} Benettin"
    parts = [name]
    if d.get("duration") is not None:
        parts.append(f"{d['duration']:g} s" + (f" after a {d['transient']:g} s transient"
                                                if d.get("transient") is not None else ""))
    if d.get("seeds") is not None:
        parts.append(f"{d['seeds']} seeds" + (f" × {d['blocks']} blocks" if d.get("blocks")
                                               else ""))
    return ", ".join(parts)


def fmt(v: Any, unit: str = "") -> str:
    """A number for the report (``–`` when missing, ``diverged`` for None in RMSE)."""
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}{(' ' + unit) if unit else ''}"
    return str(v)


#: The reason for a data-based (Rosenstein) value in the chaotic row (a run's own report).
WHY_ROSENSTEIN = (
    "The paper gives no unit, method or sampling. This run's value is Rosenstein's on the "
    "recorded θ2 alone (data-based, 1/s; fragile here: it depends on the embedding and fit "
    "range), not the Benettin estimate on the delay system that `ros-fdsmc reproduce` and "
    "`ros-fdsmc lyapunov` report; the per-sample value at Δt = 0.05 s is λ·0.05.")


def comparison_table(ours: dict[str, str]) -> str:
    """Markdown table: quantity, paper (as printed), ours, why they differ; a chaotic-row
    value computed by Rosenstein's method gets :data:`WHY_ROSENSTEIN`."""
    lines = ["| quantity | paper (as printed) | ours | why the numbers differ |",
             "|---|---|---|---|"]
    for key, (paper, what) in PAPER.items():
        why = WHY[key]
        if key == "lyapunov_chaotic" and "Rosenstein" in ours.get(key, ""):
            why = WHY_ROSENSTEIN
        lines.append(f"| {what} | {paper} | {ours.get(key, 'not in this run')} | {why} |")
    return "\n".join(lines) + "\n"


def render(title: str, intro: str, ours: dict[str, str], sections: list[tuple[str, str]],
           figures: list[tuple[str, str]]) -> str:
    """The whole report.

    Parameters
    ----------
    title, intro : str
        Heading and first paragraph.
    ours : dict
        Our value per key of :data:`PAPER`, already formatted with units and windows.
    sections : list of (heading, markdown)
        Further sections (metrics tables, notes).
    figures : list of (caption, relative path)
        PNGs to embed.
    """
    out = [f"# {title}\n", intro.strip() + "\n", "## The paper's numbers and ours\n",
           comparison_table(ours)]
    for head, body in sections:
        out += [f"## {head}\n", body.strip() + "\n"]
    if figures:
        out.append("## Figures\n")
        for caption, path in figures:
            out.append(f"**{caption}**\n\n![{caption}]({path})\n")
    return "\n".join(out)


@dataclass
class ReportContext:
    """What the sections of ``ros-fdsmc reproduce`` add to, and what they share.

    A section is a function ``section(ctx) -> None`` (see
    :data:`ros_fdsmc.cli.reproduce.SECTIONS`); it writes its files under ``out``, adds its
    numbers to ``summary`` (→ ``metrics.json``), its values of :data:`PAPER` to ``ours``, its
    figures to ``figures`` and its report sections to ``sections``, in the order they appear.

    Attributes
    ----------
    out : Path
        Output directory (exists).
    demo : bool
        Shorter runs (``--demo``).
    log : callable
        ``log(message)``: one progress line on stderr.
    use_graph : bool
        Master-slave runs through the node graph (else the reference simulation).
    summary : dict
        ``metrics.json``.
    ours : dict of str to str
        Our value per key of :data:`PAPER`.
    figures : list of (caption, relative path)
        Figures of the report.
    sections : list of (heading, markdown)
        Sections of the report after the comparison table.
    shared : dict
        Results one section leaves for a later one (e.g. the bifurcation diagram).
    """

    out: Path
    demo: bool
    log: Callable[[str], None]
    use_graph: bool = True
    summary: dict[str, Any] = field(default_factory=dict)
    ours: dict[str, str] = field(default_factory=dict)
    figures: list[tuple[str, str]] = field(default_factory=list)
    sections: list[tuple[str, str]] = field(default_factory=list)
    shared: dict[str, Any] = field(default_factory=dict)
