"""Figure of the adaptive FDSMC: the identified base parameters against the true ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ros_fdsmc.analysis.figures import _figure, figure_style
from ros_fdsmc.core.regressor import BASE_NAMES

#: Diagnostic labels of pi^ in an afdsmc run (:class:`AFDSMCController`).
PI_LABELS = tuple(f"{n}_hat" for n in BASE_NAMES)


def base_parameters(t: object, estimate: object, true: tuple, path: str | Path) -> Path:
    """``pi^(t) / pi_true`` of each base parameter (J1, J2, beta, D1, D2) against time, and
    the relative error on a log axis; ``estimate`` shape (n, 5), ``true`` the run's slave.
    """
    tt = np.asarray(t, dtype=float)
    est = np.asarray(estimate, dtype=float).reshape(len(tt), 5)
    tr = np.asarray(true, dtype=float)
    with figure_style():
        fig, (ax1, ax2) = _figure(2, 1, size=(6.4, 5.6), sharex=True)
        for j, name in enumerate(BASE_NAMES):
            ax1.plot(tt, est[:, j] / tr[j], label=f"{name}^ / {name} ({tr[j]:.4g})")
            err = np.abs(est[:, j] / tr[j] - 1.0)
            ax2.semilogy(tt, np.maximum(err, 1e-8), label=name)
        ax1.axhline(1.0, color="k", lw=0.6)
        ax1.set_yscale("log")
        ax1.set_ylabel("estimate / true")
        ax1.set_title("identified base parameters of the slave (true values from the run config)")
        ax1.legend(loc="upper right", ncol=2)
        ax2.axhline(0.01, color="k", lw=0.6, ls="--")
        ax2.set_ylabel("|relative error|")
        ax2.set_xlabel("t (s)")
        ax2.legend(loc="upper right", ncol=3)
        fig.savefig(path)
    return Path(path)
