"""Figure of the adaptive FDSMC: the identified base parameters against the true ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ros_fdsmc.analysis.figures import _figure, _save, figure_style
from ros_fdsmc.core.regressor import BASE_NAMES

#: Diagnostic labels of pi^ in an afdsmc run (:class:`AFDSMCController`).
PI_LABELS = tuple(f"{n}_hat" for n in BASE_NAMES)
#: Unit of each base parameter (J1, J2, beta: inertias; D1, D2: viscous friction).
PI_UNITS = ("kg·m²", "kg·m²", "kg·m²", "N·m·s", "N·m·s")


def base_parameters(t: object, estimate: object, true: tuple, path: str | Path, *,
                    title: str = "identified base parameters of the slave") -> Path:
    """One panel per base parameter (J1, J2, beta, D1, D2): the estimate ``pi^(t)`` and the
    true value (dashed), each on its own scale and unit, and a sixth panel with every
    relative error ``|pi^/pi - 1|`` on a log axis; ``estimate`` shape (n, 5), ``true`` the
    run's slave (``RobotParams.coeffs``)."""
    tt = np.asarray(t, dtype=float)
    est = np.asarray(estimate, dtype=float).reshape(len(tt), 5)
    tr = np.asarray(true, dtype=float)
    with figure_style():
        fig, axes = _figure(3, 2, size=(8.0, 7.2), sharex=True)
        for j, (name, unit) in enumerate(zip(BASE_NAMES, PI_UNITS, strict=True)):
            ax = axes.flat[j]
            ax.plot(tt, est[:, j], label="estimate")
            ax.axhline(tr[j], color="k", lw=0.9, ls="--", label=f"true {tr[j]:.4g}")
            # the first instants can jump far off: scale the axis to the settled part
            late = est[tt >= min(1.0, tt[-1] / 2), j]
            lo, hi = min(late.min(), tr[j]), max(late.max(), tr[j])
            pad = 0.15 * (hi - lo) or 0.05 * abs(tr[j]) or 1e-6
            ax.set_ylim(lo - pad, hi + pad)
            ax.set_ylabel(f"{name} ({unit})")
            ax.legend(loc="lower right", fontsize=7)
        ax = axes.flat[5]
        for j, name in enumerate(BASE_NAMES):
            err = np.abs(est[:, j] / tr[j] - 1.0)
            ax.semilogy(tt, np.maximum(err, 1e-8), label=name)
        ax.axhline(0.01, color="k", lw=0.6, ls="--")
        ax.set_ylabel("|estimate / true − 1|")
        ax.legend(loc="upper right", ncol=3, fontsize=7)
        for ax in axes[-1]:
            ax.set_xlabel("time (s)")
        fig.suptitle(title + "\n(axes scaled from t = 1 s: the first jumps are off scale)",
                     fontsize=10)
        return _save(fig, path)
