"""Result of a simulation run: time-indexed arrays per robot."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ros_fdsmc.errors import ParameterError

#: RMSE windows (s): the whole controlled run and the steady state (end clipped to the run);
#: the loop's metrics (:mod:`ros_fdsmc.analysis.sync_metrics`) and the batched loop share them.
RMSE_WINDOWS = ((0.1, 20.0), (5.0, 20.0))
#: A tracking error above this (rad) counts as divergence.
DIVERGED = 10.0
#: Rows converted to text at a time by :meth:`SimResult.save` (CSV).
_CSV_BLOCK = 8192


@dataclass
class RobotTrace:
    """Samples of one robot at ``t_k = k h``, ``k = 0..n``.

    Attributes
    ----------
    theta, dtheta : ndarray, shape (n + 1, 2)
        Joint angles (rad) and velocities (rad/s) at ``t_k``.
    tau_cmd : ndarray, shape (n + 1, 2)
        Torque commanded at ``t_k`` (N*m).
    tau_app : ndarray, shape (n + 1, 2)
        Torque applied at the joints over ``[t_k, t_k + h)`` (N*m): the command of sample
        ``k - d`` (zero for ``k < d``).
    """

    theta: np.ndarray
    dtheta: np.ndarray
    tau_cmd: np.ndarray
    tau_app: np.ndarray


@dataclass
class SimResult:
    """Result of :func:`ros_fdsmc.sim.simulate`.

    Attributes
    ----------
    t : ndarray, shape (n + 1,)
        Sample times (s).
    master : RobotTrace
        The master (the single robot of the ``chaos`` scenario).
    slave : RobotTrace or None
        The slave (``None`` for ``chaos``).
    diagnostics : ndarray, shape (n + 1, m)
        Controller diagnostics per sample (e.g. sliding surface), labels in
        ``diagnostic_labels``.
    scenario : dict
        The scenario's record (:meth:`Scenario.to_dict`).
    param_changes : tuple of (int, str, float)
        Live gain changes ``(k, name, value)``, applied from sample ``k`` on (a tuned graph
        run's ``/controller/param_changes``, or the reference's ``--schedule``).
    """

    t: np.ndarray
    master: RobotTrace
    slave: RobotTrace | None
    diagnostics: np.ndarray
    diagnostic_labels: tuple[str, ...] = ()
    scenario: dict[str, Any] = field(default_factory=dict)
    events: dict[str, int] = field(default_factory=dict)
    param_changes: tuple[tuple[int, str, float], ...] = ()

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``theta_s - theta_m`` (rad), shape (n + 1, 2)."""
        if self.slave is None:
            raise ParameterError("`scenario` = 'chaos' has no slave, so no tracking error")
        return self.slave.theta - self.master.theta

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns (the CSV header)."""
        cols = {"t": self.t}
        robots = [("master", self.master)] + ([("slave", self.slave)] if self.slave else [])
        for name, r in robots:
            for j in (0, 1):
                cols[f"{name}_theta{j + 1}"] = r.theta[:, j]
            for j in (0, 1):
                cols[f"{name}_dtheta{j + 1}"] = r.dtheta[:, j]
            for j in (0, 1):
                cols[f"{name}_tau{j + 1}"] = r.tau_app[:, j]
            for j in (0, 1):
                cols[f"{name}_tau_cmd{j + 1}"] = r.tau_cmd[:, j]
        for i, label in enumerate(self.diagnostic_labels):
            cols[label] = self.diagnostics[:, i]
        return cols

    def save(self, path: str | Path) -> Path:
        """Write ``.csv`` (full double precision, ``repr`` round trip) or ``.npz``."""
        path = Path(path)
        cols = self.columns()
        if path.suffix == ".npz":
            np.savez_compressed(path, scenario=json.dumps(self.scenario), **cols)
        elif path.suffix == ".csv":
            names = list(cols)
            with path.open("w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(names)
                n = len(self.t)
                for i in range(0, n, _CSV_BLOCK):  # in blocks: memory O(block), not O(run)
                    block = np.column_stack([cols[c][i:i + _CSV_BLOCK] for c in names])
                    for row in block.tolist():
                        w.writerow([repr(v) for v in row])
        else:
            raise ParameterError(f"`--out` = {str(path)!r} must end in .csv or .npz")
        return path
