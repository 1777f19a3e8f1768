"""Heat maps of an atlas: median and 95th-percentile link-2 RMSE, divergence fraction.

One figure per controller, three panels, over the first two axes (the x axis is the first);
further axes and the Monte-Carlo samples are pooled per cell. A diverged run counts as an
infinite RMSE, so a cell whose median (or 95th percentile) run diverged is drawn black. The
RMSE colour scale is logarithmic; the paper's two operating points (nominal slave and the
Eq. 26 slave, both at the 15 ms dead time the FDSMC assumes) are marked where they lie in the
plane.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ros_fdsmc.atlas.axes import AXES
from ros_fdsmc.atlas.spec import AtlasSpec

METRIC = "rmse_link2_5_20"


def metric_for(spec: AtlasSpec) -> str:
    """The link-2 RMSE column the maps show: from 5 s to the run's end, or from 0.1 s for
    runs shorter than 6 s, named by the run (``rmse_link2_5_20`` for 20 s runs)."""
    from ros_fdsmc.atlas.classes import late_metric

    return late_metric(spec.duration)
#: Value of each axis at the paper's two operating points (None: the controller's preset).
OPERATING_POINTS = {
    "nominal (Eq. 22)": {"uncertainty": 0.0, "dead_time": 0.015, "assumed_dead_time": 0.015,
                         "noise_theta": 0.0, "noise_dtheta": 0.0},
    "Eq. 26 (u = 0.6)": {"uncertainty": 0.6, "dead_time": 0.015, "assumed_dead_time": 0.015,
                         "noise_theta": 0.0, "noise_dtheta": 0.0},
}


def cell_stats(spec: AtlasSpec, rows: list[dict], controller: str):
    """Per-cell statistics over the first two axes.

    Returns
    -------
    xs, ys : tuple of float
        Axis values (``ys == (0.0,)`` for a one-axis atlas).
    median, p95, frac : ndarray, shape (len(ys), len(xs))
        Median and 95th percentile of the link-2 RMSE (rad; inf if that run diverged) and the
        divergence fraction.
    """
    names = list(spec.axes)
    xs = spec.axes[names[0]] if names else (0.0,)
    ys = spec.axes[names[1]] if len(names) > 1 else (0.0,)
    pools: dict[tuple[int, int], list[float]] = {}
    for r in rows:
        if r["controller"] != controller:
            continue
        i = xs.index(r[names[0]]) if names else 0
        j = ys.index(r[names[1]]) if len(names) > 1 else 0
        v = np.inf if r["diverged"] else r[metric_for(spec)]
        pools.setdefault((j, i), []).append(v)
    shape = (len(ys), len(xs))
    med, p95, frac = np.full(shape, np.nan), np.full(shape, np.nan), np.full(shape, np.nan)
    for (j, i), vals in pools.items():
        a = np.asarray(vals)
        frac[j, i] = float(np.mean(np.isinf(a)))
        med[j, i] = float(np.percentile(a, 50, method="inverted_cdf"))
        p95[j, i] = float(np.percentile(a, 95, method="inverted_cdf"))
    return xs, ys, med, p95, frac


def _edges(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def axis_label(name: str) -> str:
    """An axis title with its unit: ``dead_time (s)``, ``uncertainty u (relative, 0-1)``;
    a unit-less gain or probability says so."""
    a = AXES.get(name)
    if a is None or a.unit:
        return f"{name} ({a.unit})" if a is not None else name
    if name == "uncertainty":
        return "uncertainty u (relative parameter change, 0–1)"
    if name == "delay_loss":
        return "delay_loss (probability)"
    return f"{name} (dimensionless)"


def heat_maps(spec: AtlasSpec, rows: list[dict], out: Path) -> list[tuple[str, str]]:
    """Write ``map-<controller>.png`` per controller; return ``(caption, file name)`` pairs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    names = list(spec.axes)
    figs = []
    for ctrl in spec.controllers:
        xs, ys, med, p95, frac = cell_stats(spec, rows, ctrl)
        fin = np.concatenate([med[np.isfinite(med)], p95[np.isfinite(p95)]])
        fin = fin[fin > 0]
        lo, hi = (fin.min(), fin.max()) if fin.size else (1e-6, 1.0)
        hi = max(hi, lo * 10)
        fig, axs = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
        for ax, data, title in ((axs[0], med, f"median {metric_for(spec)} (rad)"),
                                (axs[1], p95, "95th percentile link-2 RMSE (rad)"),
                                (axs[2], frac, "divergence fraction")):
            cmap = plt.get_cmap("viridis" if ax is not axs[2] else "Reds").with_extremes(
                bad="black")
            if ax is axs[2]:
                m = ax.pcolormesh(_edges(xs), _edges(ys), data, cmap=cmap, vmin=0, vmax=1)
            else:
                shown = np.where(np.isfinite(data), data, np.nan)
                m = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(shown),
                                  cmap=cmap, norm=LogNorm(lo, hi))
            fig.colorbar(m, ax=ax)
            ax.set_title(title, fontsize=10)
            ax.set_xlabel(axis_label(names[0]) if names else "")
            ax.set_ylabel(axis_label(names[1]) if len(names) > 1 else "")
            _mark_points(ax, names, xs, ys)
        fig.suptitle(f"{ctrl}: {spec.scenario}, {spec.duration:g} s, {spec.samples} draws per "
                     "cell (black: that run diverged)")
        name = f"map-{ctrl}.png"
        fig.savefig(Path(out) / name, dpi=90)
        plt.close(fig)
        figs.append((f"{ctrl}: median / p95 link-2 RMSE and divergence fraction", name))
    return figs


def _mark_points(ax, names, xs, ys) -> None:
    for (label, pt), marker in zip(OPERATING_POINTS.items(), ("o", "s"), strict=False):
        if not names or any(n not in pt for n in names[:2]):
            continue
        x = pt[names[0]]
        y = pt[names[1]] if len(names) > 1 else 0.0
        if min(xs) <= x <= max(xs) and min(ys) <= y <= max(ys):
            ax.plot([x], [y], marker, mfc="none", mec="red", ms=11, mew=2, label=label)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left")


def class_fractions(spec: AtlasSpec, rows: list[dict], controller: str):
    """Per-cell share of each class (:mod:`ros_fdsmc.atlas.classes`) over the first two axes.

    Returns
    -------
    xs, ys : tuple of float
    fractions : ndarray, shape (3, len(ys), len(xs))
        Share of the cell's runs that track, stay bounded, diverge (NaN: empty cell).
    counts : ndarray of int, shape (len(ys), len(xs))
        Runs per cell.
    """
    from ros_fdsmc.atlas.classes import CLASSES, class_of

    names = list(spec.axes)
    xs = spec.axes[names[0]] if names else (0.0,)
    ys = spec.axes[names[1]] if len(names) > 1 else (0.0,)
    tally = np.zeros((3, len(ys), len(xs)))
    for r in rows:
        if r["controller"] != controller:
            continue
        i = xs.index(r[names[0]]) if names else 0
        j = ys.index(r[names[1]]) if len(names) > 1 else 0
        tally[CLASSES.index(r.get("class") or class_of(r, spec.duration)), j, i] += 1
    counts = tally.sum(axis=0)
    with np.errstate(invalid="ignore"):
        return xs, ys, tally / np.where(counts > 0, counts, np.nan), counts.astype(int)


def class_maps(spec: AtlasSpec, rows: list[dict], out: Path) -> list[tuple[str, str]]:
    """Write ``classes-<controller>.png`` per controller (share of the runs that track, stay
    bounded, diverge, per cell; the cell's number of draws written in it when below 20);
    return ``(caption, file name)`` pairs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ros_fdsmc.atlas.classes import BOUNDED, CLASSES, MIN_DRAWS_FOR_PERCENTILES, TRACKS

    names = list(spec.axes)
    figs = []
    for ctrl in spec.controllers:
        xs, ys, frac, counts = class_fractions(spec, rows, ctrl)
        fig, axs = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
        for ax, data, cls, cmap in zip(axs, frac, CLASSES, ("Greens", "Oranges", "Reds"),
                                       strict=True):
            m = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(data),
                              cmap=cmap, vmin=0, vmax=1)
            fig.colorbar(m, ax=ax)
            verb = {"tracks": "track", "bounded": "stay bounded", "diverged": "diverge"}[cls]
            ax.set_title(f"share of the runs that {verb}", fontsize=10)
            ax.set_xlabel(names[0] if names else "")
            ax.set_ylabel(names[1] if len(names) > 1 else "")
            for j, y in enumerate(ys):
                for i, x in enumerate(xs):
                    if 0 < counts[j, i] < MIN_DRAWS_FOR_PERCENTILES:
                        ax.text(x, y, f"{round(data[j, i] * counts[j, i])}/{counts[j, i]}",
                                ha="center", va="center", fontsize=7)
            _mark_points(ax, names, xs, ys)
        fig.suptitle(f"{ctrl}: {spec.scenario}, {spec.duration:g} s; tracks: "
                     f"{metric_for(spec)} <= {TRACKS:g} rad; bounded: not tracking, max error "
                     f"<= {BOUNDED:.4g} rad; else diverged")
        name = f"classes-{ctrl}.png"
        fig.savefig(Path(out) / name, dpi=90)
        plt.close(fig)
        figs.append((f"{ctrl}: share of runs that track / stay bounded / diverge", name))
    return figs
