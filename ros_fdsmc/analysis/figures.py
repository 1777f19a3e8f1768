"""PNG figures of the paper (Figs. 2-4 and the synchronisation plots), from plain arrays.

Each function takes arrays (SI units: s, rad, rad/s, N·m, m) and an output path, draws one
figure with labelled axes and units, writes it as PNG and returns the path. Matplotlib is
imported lazily and used through its object API with the Agg canvas (no pyplot, no global
backend switch, no display needed), so importing this module costs nothing and it works in
headless processes and worker threads.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ros_fdsmc.analysis.embedding import delay_embed
from ros_fdsmc.analysis.poincare import poincare_section
from ros_fdsmc.core.robot import NOMINAL, RobotParams, forward_kinematics
from ros_fdsmc.errors import DataError

#: rcParams of every figure (``figure_style``).
STYLE: dict[str, Any] = {
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "legend.fontsize": 8,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "lines.linewidth": 0.9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "savefig.dpi": 120,
}
#: Default figure size (inches).
SIZE = (6.4, 4.0)


@contextlib.contextmanager
def figure_style(**overrides: Any) -> Iterator[None]:
    """Context in which figures get the house fonts and sizes (:data:`STYLE`, overridable)."""
    import matplotlib

    with matplotlib.rc_context({**STYLE, **overrides}):
        yield


def _figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = SIZE,
            **kw: Any) -> tuple[Any, Any]:
    """A Figure on an Agg canvas and its axes (created inside :func:`figure_style`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=True, **kw)
    return fig, axes


def _save(fig: Any, path: str | Path) -> Path:
    p = Path(path)
    if p.suffix.lower() != ".png":
        raise DataError(f"`path` = {str(path)!r} must end in .png")
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, format="png")
    return p


def _arr(name: str, x: object, ndim: Sequence[int] = (1,)) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim not in ndim or a.shape[0] == 0:
        raise DataError(f"`{name}` has shape {a.shape}; expected a non-empty {ndim}-D array")
    return a


def _same_len(**arrays: np.ndarray) -> None:
    lens = {k: v.shape[0] for k, v in arrays.items()}
    if len(set(lens.values())) != 1:
        raise DataError(f"arrays of different lengths: {lens}")


def _columns(x: np.ndarray) -> np.ndarray:
    return x[:, None] if x.ndim == 1 else x


def workspace_path(theta1: object, theta2: object, path: str | Path, *,
                   params: RobotParams = NOMINAL, title: str = "end-effector path") -> Path:
    """End-effector path (x, y in m) in the workspace; links are ``2 l_i`` long."""
    q1, q2 = _arr("theta1", theta1), _arr("theta2", theta2)
    _same_len(theta1=q1, theta2=q2)
    x, y = forward_kinematics(q1, q2, params, np)
    reach = 2.0 * (params.l1 + params.l2)
    with figure_style():
        fig, ax = _figure(size=(5.0, 5.0))
        ax.plot(x, y, lw=0.5)
        return _workspace_axes(fig, ax, reach, title, path)


def _circle(r: float) -> Any:
    from matplotlib.patches import Circle

    return Circle((0.0, 0.0), r, fill=False, ls=":", color="0.5", label="reach")


def _workspace_axes(fig, ax, reach: float, title: str, path: str | Path) -> Path:
    """Finish a workspace plot (the reach circle, the base, equal metres on both axes) and
    save it."""
    ax.add_patch(_circle(reach))
    ax.plot([0.0], [0.0], "ko", ms=4, label="base")
    ax.set_aspect("equal")
    ax.set_xlim(-1.05 * reach, 1.05 * reach)
    ax.set_ylim(-1.05 * reach, 1.05 * reach)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(loc="lower left")
    return _save(fig, path)


def mark_changes(axes: Sequence[Any], marks: Sequence[tuple[float, str]]) -> None:
    """Vertical dotted lines at ``marks`` ``(t in s, label)`` (live gain changes) on each
    of ``axes``, the labels on the first."""
    for i, ax in enumerate(axes):
        for t, label in marks:
            ax.axvline(t, color="0.35", ls=":", lw=0.8)
            if i == 0:
                ax.annotate(label, (t, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(2, -2), textcoords="offset points", va="top",
                            fontsize=7, color="0.25", rotation=90)


def time_series(t: object, y: object, path: str | Path, *, ylabel: str = "θ2 (rad)",
                labels: Sequence[str] | None = None, title: str | None = None,
                marks: Sequence[tuple[float, str]] = ()) -> Path:
    """One or more series against time (s); ``y`` shape (n,) or (n, k); ``marks``:
    :func:`mark_changes`."""
    tt, Y = _arr("t", t), _columns(_arr("y", y, (1, 2)))
    _same_len(t=tt, y=Y)
    with figure_style():
        fig, ax = _figure()
        for j in range(Y.shape[1]):
            ax.plot(tt, Y[:, j], label=labels[j] if labels else None)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        if title:
            ax.set_title(title)
        if labels:
            ax.legend()
        mark_changes([ax], marks)
        return _save(fig, path)


def theta2_series(t: object, theta2: object, path: str | Path, *,
                  title: str = "link 2 angle") -> Path:
    """θ2 (rad) against time (s) (Fig. 2 a/b)."""
    return time_series(t, theta2, path, ylabel="θ2 (rad)", title=title)


def bifurcation(L: object, maxima: object, path: str | Path, *,
                ylabel: str = "local maxima of θ2 (rad)") -> Path:
    """Bifurcation diagram: each local maximum (rad) at its dead time (``L`` in s, drawn in ms)."""
    LL, m = _arr("L", L), _arr("maxima", maxima)
    _same_len(L=LL, maxima=m)
    with figure_style():
        fig, ax = _figure()
        ax.scatter(1e3 * LL, m, s=1.0, c="k", marker=".", linewidths=0)
        ax.set_xlabel("dead time L (ms)")
        ax.set_ylabel(ylabel)
        ax.set_title("bifurcation diagram")
        return _save(fig, path)


def reconstructed_attractor(t: object, theta2: object, path: str | Path, *,
                            delay: float = 5.0, title: str = "reconstructed attractor") -> Path:
    """θ2(t) against θ2(t − delay) (rad), the paper's reconstructed attractor (delay 5 s).

    ``t`` must be uniform; the lag is ``round(delay / dt)`` samples (``delay_embed``).
    """
    tt, q = _arr("t", t), _arr("theta2", theta2)
    _same_len(t=tt, theta2=q)
    if tt.size < 2:
        raise DataError("`t` needs at least 2 samples")
    lag = max(1, round(delay / float(tt[1] - tt[0])))
    Y = delay_embed(q, 2, lag)[:, ::-1]  # columns: θ2(t), θ2(t − delay)
    with figure_style():
        fig, ax = _figure(size=(5.0, 5.0))
        ax.plot(Y[:, 1], Y[:, 0], lw=0.4)
        ax.set_xlabel(f"θ2(t − {delay:g} s) (rad)")
        ax.set_ylabel("θ2(t) (rad)")
        ax.set_title(title)
        return _save(fig, path)


def joint_attractor(theta1: object, theta2: object, path: str | Path, *,
                    title: str = "joint-space attractor") -> Path:
    """θ2 against θ1 (rad): the attractor in joint space."""
    q1, q2 = _arr("theta1", theta1), _arr("theta2", theta2)
    _same_len(theta1=q1, theta2=q2)
    with figure_style():
        fig, ax = _figure(size=(5.0, 5.0))
        ax.plot(q1, q2, lw=0.4)
        ax.set_xlabel("θ1 (rad)")
        ax.set_ylabel("θ2 (rad)")
        ax.set_title(title)
        return _save(fig, path)


def poincare_map(t: object, theta1: object, theta2: object, dtheta2: object,
                 path: str | Path, *, level: float = 0.5, title: str = "") -> Path:
    """Poincaré section θ1 = ``level`` (rad, upward): (θ2, θ̇2) at each crossing; the title
    says the section, the number of crossings and the time span (``title`` is prepended)."""
    tt, q1, q2, w2 = (_arr("t", t), _arr("theta1", theta1), _arr("theta2", theta2),
                      _arr("dtheta2", dtheta2))
    _same_len(t=tt, theta1=q1, theta2=q2, dtheta2=w2)
    sec = poincare_section(tt, np.c_[q1, q2, w2], coord=0, level=level, method="cubic")
    with figure_style():
        fig, ax = _figure(size=(5.6, 5.0))
        ax.plot(sec.points[:, 1], sec.points[:, 2], "k.", ms=3 if len(sec) < 300 else 1.5)
        if len(sec):
            # a period-1 orbit is one point: keep a readable scale instead of zooming into
            # rounding (1e-10 rad), and say how tight the point is
            for lim, col, half in ((ax.set_xlim, 1, 0.05), (ax.set_ylim, 2, 0.5)):
                v = sec.points[:, col]
                if np.ptp(v) < half / 50:
                    lim(v.mean() - half, v.mean() + half)
            ax.annotate(f"RMS spread {sec.spread():.2g}", (0.02, 0.97), xycoords="axes fraction",
                        va="top", fontsize=8)
        ax.ticklabel_format(useOffset=False)
        ax.set_xlabel("θ2 (rad)")
        ax.set_ylabel("θ̇2 (rad/s)")
        head = f"{title}\n" if title else ""
        ax.set_title(f"{head}Poincaré section θ1 = {level:g} rad, upward\n{len(sec)} "
                     f"crossings in t = {tt[0]:.0f}–{tt[-1]:.0f} s", fontsize=10)
        return _save(fig, path)


def tracking_error(t: object, e2: object, path: str | Path, *,
                   title: str = "link 2 tracking error",
                   marks: Sequence[tuple[float, str]] = ()) -> Path:
    """Link-2 error e2 = θ2,s − θ2,m (rad), linear and log10 |e2| panels; ``marks``:
    :func:`mark_changes`."""
    tt, e = _arr("t", t), _arr("e2", e2)
    _same_len(t=tt, e2=e)
    with figure_style():
        fig, (a0, a1) = _figure(2, 1, size=(6.4, 5.0), sharex=True)
        a0.plot(tt, e)
        a0.set_ylabel("e2 (rad)")
        a0.set_title(title)
        with np.errstate(divide="ignore"):
            a1.plot(tt, np.log10(np.abs(e)))
        a1.set_ylabel("log10(|e2| / 1 rad)")
        a1.set_xlabel("time (s)")
        mark_changes([a0, a1], marks)
        return _save(fig, path)


def sliding_surfaces(t: object, S: object, path: str | Path, *, unit: str = "rad/s",
                     title: str = "sliding surfaces", zoom_from: float | None = None) -> Path:
    """Sliding surfaces S1, S2 against time; ``S`` shape (n, 2) or (n,) in ``unit``.

    Two panels: the whole run on a symmetric-log axis (linear within the steady state's
    scale, logarithmic beyond it, so the start-up transient does not flatten the rest) and
    the steady state from ``zoom_from`` (s; default 5 s, or the second half of a shorter run)
    on a linear axis.
    """
    tt, Y = _arr("t", t), _columns(_arr("S", S, (1, 2)))
    _same_len(t=tt, S=Y)
    t0 = zoom_from if zoom_from is not None else (5.0 if tt[-1] > 10.0 else tt[-1] / 2)
    late = tt >= t0
    scale = float(np.max(np.abs(Y[late]))) if late.any() else 0.0
    with figure_style():
        fig, (a0, a1) = _figure(2, 1, size=(6.4, 5.4))
        for j in range(Y.shape[1]):
            a0.plot(tt, Y[:, j], label=f"S{j + 1}")
            a1.plot(tt[late], Y[late, j], label=f"S{j + 1}")
        if scale > 0.0:
            a0.set_yscale("symlog", linthresh=scale, linscale=3.0)
            top = float(np.max(np.abs(Y[np.isfinite(Y)])))
            k0, k1 = math.ceil(math.log10(scale)), math.floor(math.log10(max(top, scale)))
            step = max(1, math.ceil((k1 - k0 + 1) / 3))  # at most ~3 decades labelled a side
            pos = [10.0 ** k for k in range(k1, k0 - 1, -step)]
            a0.set_yticks(sorted([-v for v in pos] + [0.0] + pos))
        a0.set_ylabel(f"S ({unit}, symlog)")
        a0.set_title(title)
        a0.legend(loc="upper right")
        a1.set_ylabel(f"S ({unit})")
        a1.set_xlabel("time (s)")
        a1.set_title(f"steady state, t ≥ {t0:g} s", fontsize=9)
        return _save(fig, path)


def workspace_overlay(master: tuple[object, object], slave: tuple[object, object],
                      path: str | Path, *, params_master: RobotParams = NOMINAL,
                      params_slave: RobotParams = NOMINAL,
                      title: str = "end-effector paths, master and slave") -> Path:
    """The master's and the slave's end-effector paths (x, y in m) in one workspace
    (paper Figs. 2a / 5a); ``master``, ``slave`` are ``(theta1, theta2)`` arrays (rad), each
    robot drawn with its own link lengths ``2 l_i`` (an Eq. 26 slave has shorter links, so
    synchronised joints trace a smaller path)."""
    m1, m2 = _arr("master theta1", master[0]), _arr("master theta2", master[1])
    s1, s2 = _arr("slave theta1", slave[0]), _arr("slave theta2", slave[1])
    _same_len(theta1=m1, theta2=m2)
    _same_len(theta1=s1, theta2=s2)
    xm, ym = forward_kinematics(m1, m2, params_master, np)
    xs, ys = forward_kinematics(s1, s2, params_slave, np)
    reach = 2.0 * max(params_master.l1 + params_master.l2, params_slave.l1 + params_slave.l2)
    with figure_style():
        fig, ax = _figure(size=(5.4, 5.4))
        ax.plot(xm, ym, lw=2.2, color="0.7", label="master")
        ax.plot(xs, ys, lw=0.7, color="C3", ls="--", label="slave")
        return _workspace_axes(fig, ax, reach, title, path)


def control_inputs(t: object, tau: object, path: str | Path, *,
                   marks: Sequence[tuple[float, str]] = (),
                   title: str = "control inputs") -> Path:
    """Joint torques τ1, τ2 (N·m) against time; ``tau`` shape (n, 2) or (n,); ``marks``:
    :func:`mark_changes`."""
    Y = _columns(_arr("tau", tau, (1, 2)))
    return time_series(t, Y, path, ylabel="torque (N·m)",
                       labels=[f"τ{j + 1}" for j in range(Y.shape[1])],
                       title=title, marks=marks)


def rosenstein_curve(time: object, divergence: object, fit: tuple[float, float],
                     fit_range: tuple[float, float], path: str | Path) -> Path:
    """Rosenstein's mean ln divergence (ln rad) against time (s), with the fitted line.

    ``fit`` is (slope 1/s, intercept), ``fit_range`` (t0, t1) in s, as in ``RosensteinResult``.
    """
    tt, y = _arr("time", time), _arr("divergence", divergence)
    _same_len(time=tt, divergence=y)
    slope, icpt = fit
    sel = (tt >= fit_range[0]) & (tt <= fit_range[1])
    with figure_style():
        fig, ax = _figure()
        ax.plot(tt, y, label="⟨ln d(t)⟩")
        ax.plot(tt[sel], slope * tt[sel] + icpt, "--", lw=1.5,
                label=f"fit: λ = {slope:.3g} 1/s")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("mean ln divergence (ln rad)")
        ax.set_title("Rosenstein divergence curve")
        ax.legend()
        return _save(fig, path)


def benettin_running(time: object, running: object, path: str | Path, *,
                     per_seed: object | None = None, title: str = "Benettin estimate") -> Path:
    """Benettin's running estimate of the largest exponent (1/s) against time (s)."""
    tt, r = _arr("time", time), _arr("running", running)
    _same_len(time=tt, running=r)
    with figure_style():
        fig, ax = _figure()
        if per_seed is not None:
            P = _columns(_arr("per_seed", per_seed, (1, 2)))
            _same_len(time=tt, per_seed=P)
            ax.plot(tt, P, color="0.7", lw=0.6)
        ax.plot(tt, r, "k", lw=1.2, label=f"mean: λ = {r[-1]:.3g} 1/s")
        ax.axhline(0.0, color="0.3", lw=0.6)
        ax.set_xlabel("time after transient (s)")
        ax.set_ylabel("running λ (1/s)")
        ax.set_title(title, fontsize=10)
        ax.legend()
        return _save(fig, path)
