"""Headline figures of a run: tracking RMSE over the paper's windows, chattering, chaos."""

from __future__ import annotations

from typing import Any

import numpy as np

from ros_fdsmc.analysis.metrics import chattering_index, rmse
from ros_fdsmc.errors import DataError
from ros_fdsmc.sim.result import DIVERGED, RMSE_WINDOWS, SimResult

__all__ = ["DIVERGED", "RMSE_WINDOWS", "chaos_metrics", "sync_metrics", "window_key"]


def window_key(t0: float, t1: float) -> str:
    """``"0.1-20"``-style key of a window."""
    return f"{t0:g}-{t1:g}"


def sync_metrics(res: SimResult) -> dict[str, Any]:
    """RMSE per link (rad) over :data:`RMSE_WINDOWS` and the chattering index of the slave's
    applied torque (total variation per second in N*m/s, energy fraction above 50 Hz)."""
    assert res.slave is not None
    end = float(res.t[-1])
    err = res.error
    bad = ~np.isfinite(err).all(axis=1) | (np.abs(np.nan_to_num(err, nan=np.inf)) > DIVERGED
                                            ).any(axis=1)
    out: dict[str, Any] = {"rmse": {}, "diverged": bool(bad.any()),
                           "diverged_at_s": float(res.t[np.argmax(bad)]) if bad.any() else None}
    for t0, t1 in RMSE_WINDOWS:
        t1 = min(t1, end)
        if t1 - t0 < 10 * (res.t[1] - res.t[0]):
            continue
        if np.isfinite(err).all():
            r = np.atleast_1d(rmse(res.t, err, (t0, t1)))
            out["rmse"][window_key(t0, t1)] = {"link1": float(r[0]), "link2": float(r[1])}
        else:  # a run that blew up has no RMSE (JSON null)
            out["rmse"][window_key(t0, t1)] = {"link1": None, "link2": None}
    tau = res.slave.tau_app
    out["chattering"] = {"tv_per_s": None, "hf_fraction": None}
    if np.isfinite(tau).all() and np.abs(tau).max() < 1e100:
        try:
            ch = chattering_index(res.t, tau)
            out["chattering"] = {"tv_per_s": float(ch.tv_per_s),
                                 "hf_fraction": float(ch.hf_fraction)}
        except DataError:  # a torque that overflowed the spectrum: no index
            pass
    with np.errstate(invalid="ignore"):
        out["max_abs_error"] = {f"link{j + 1}": float(np.nanmax(np.abs(err[:, j])))
                                for j in (0, 1)}
    return out


def chaos_metrics(res: SimResult, period: float) -> dict[str, Any]:
    """Max joint speeds and the spread of stroboscopic samples at the reference period.

    A period-1 orbit locked to the reference gives a spread near zero; a chaotic one a spread
    of the order of the attractor.
    """
    h = float(res.t[1] - res.t[0])
    step = int(round(period / h))
    start = step * max(1, int(len(res.t) // step) // 2)  # skip the first half as transient
    strobe = res.master.theta[start::step]
    spread = float(np.max(np.ptp(strobe, axis=0))) if len(strobe) > 1 else float("nan")
    return {"max_abs_dtheta": [float(v) for v in np.abs(res.master.dtheta).max(axis=0)],
            "stroboscopic_spread_rad": spread, "stroboscopic_samples": int(len(strobe))}
