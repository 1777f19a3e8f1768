"""λ(L): the largest Lyapunov exponent against the dead time, its chaos onset and its figure.

Works on the rows ``ros-fdsmc lyapunov --json`` prints (``DelayLyapunovResult.to_dict()``):
each has ``L`` (s), ``exponent_per_s``, ``stderr_per_s`` and the settings (loop, method, step,
duration, seeds, blocks). Matplotlib is imported only to draw.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ros_fdsmc.errors import DataError

#: Standard errors by which an exponent must exceed zero to count as chaotic.
ONSET_SE = 2.0


def chaos_onset(rows: Sequence[dict[str, Any]], k: float = ONSET_SE) -> float | None:
    """The smallest L (s) whose exponent exceeds zero by more than ``k`` standard errors.

    Parameters
    ----------
    rows : sequence of dict
        ``L``, ``exponent_per_s``, ``stderr_per_s`` per dead time (any order).
    k : float
        Margin in standard errors.

    Returns
    -------
    float or None
        The onset (s), or None if no row is positive beyond the margin.
    """
    best = None
    for r in rows:
        if r["exponent_per_s"] > k * r["stderr_per_s"] and (best is None or r["L"] < best):
            best = float(r["L"])
    return best


def exponent_curve(rows: Sequence[dict[str, Any]], path: str | Path, *,
                   title: str | None = None) -> Path:
    """Plot λ(L) (1/s) with ±2 SE error bars, zero line and onset; write a PNG.

    Parameters
    ----------
    rows : sequence of dict
        As :func:`chaos_onset`; one loop/method/step (the title is taken from the first row).
    path : str or Path
        Output ``.png``.
    title : str, optional
        Figure title; default names the loop, the step, the method and the run length.

    Returns
    -------
    Path
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not rows:
        raise DataError("`rows` is empty: no exponent to plot")
    p = Path(path)
    if p.suffix.lower() != ".png":
        raise DataError(f"`path` = {str(path)!r} must end in .png")
    rows = sorted(rows, key=lambda r: r["L"])
    L = 1e3 * np.array([r["L"] for r in rows])
    lam = np.array([r["exponent_per_s"] for r in rows])
    se = np.nan_to_num(np.array([r["stderr_per_s"] for r in rows]))
    r0 = rows[0]
    if title is None:
        loop = r0.get("loop", "digital")
        step = r0.get("step", r0.get("control_period", 1e-3))
        what = "h" if loop == "digital" else "RK4 step"
        title = (f"Largest Lyapunov exponent, {loop} loop ({what} {1e3 * step:g} ms), "
                 f"{r0.get('method', 'tangent')}\n{r0.get('duration', 0):g} s × "
                 f"{r0.get('seeds', 0)} seeds × {r0.get('blocks', 0)} blocks, ±2 SE")
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.errorbar(L, lam, yerr=2.0 * se, fmt="o-", ms=3.5, lw=0.9, capsize=2, color="C0",
                label="λ ± 2 SE")
    ax.axhline(0.0, color="k", lw=0.7)
    onset = chaos_onset(rows)
    if onset is not None:
        ax.axvline(1e3 * onset, color="C3", ls="--", lw=0.9,
                   label=f"onset (λ > 2 SE): L = {1e3 * onset:g} ms")
    ax.set_xlabel("dead time L (ms)")
    ax.set_ylabel("λ (1/s)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, format="png", dpi=110)
    return p


def _label(r0: dict[str, Any]) -> str:
    loop = r0.get("loop", "digital")
    step = 1e3 * r0.get("step", r0.get("control_period", 1e-3))
    return f"{loop}, {'h' if loop == 'digital' else 'RK4 step'} {step:g} ms"


def exponent_curves(sets: Sequence[Sequence[dict[str, Any]]], path: str | Path, *,
                    title: str | None = None) -> Path:
    """Overlay several λ(L) scans (e.g. both loops) with ±2 SE bars and each onset; write a PNG.

    Parameters
    ----------
    sets : sequence of sequences of dict
        One scan per entry (rows as :func:`chaos_onset`), labelled by loop and step.
    path : str or Path
        Output ``.png``.
    title : str, optional
        Default names the method and the run lengths.

    Returns
    -------
    Path
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    sets = [sorted(rows, key=lambda r: r["L"]) for rows in sets if rows]
    if not sets:
        raise DataError("`sets` holds no exponent to plot")
    p = Path(path)
    if p.suffix.lower() != ".png":
        raise DataError(f"`path` = {str(path)!r} must end in .png")
    fig = Figure(figsize=(7.0, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    marks = "osd^v"
    for i, rows in enumerate(sets):
        L = 1e3 * np.array([r["L"] for r in rows])
        lam = np.array([r["exponent_per_s"] for r in rows])
        se = np.nan_to_num(np.array([r["stderr_per_s"] for r in rows]))
        onset = chaos_onset(rows)
        lab = _label(rows[0]) + (f" (onset {1e3 * onset:g} ms)" if onset is not None else "")
        ax.errorbar(L + 0.04 * (i - (len(sets) - 1) / 2), lam, yerr=2.0 * se,
                    fmt=marks[i % len(marks)] + "-", ms=3.5, lw=0.8, capsize=2,
                    color=f"C{i}", label=lab)
    ax.axhline(0.0, color="k", lw=0.7)
    ax.set_xlabel("dead time L (ms)")
    ax.set_ylabel("largest Lyapunov exponent λ (1/s)")
    if title is None:
        r0 = sets[0][0]
        title = (f"λ(L) of the robot under delayed PD\n({r0.get('method', 'tangent')} "
                 f"Benettin; {r0.get('duration', 0):g} s × {r0.get('seeds', 0)} seeds × "
                 f"{r0.get('blocks', 0)} blocks, ±2 SE)")
    ax.set_title(title, fontsize=9.5)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, format="png", dpi=110)
    return p
