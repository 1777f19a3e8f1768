"""Headline figures of a run: tracking RMSE over the paper's windows, chattering, chaos."""

from __future__ import annotations

from typing import Any

import numpy as np

from ros_fdsmc.analysis.metrics import chattering_index, rmse
from ros_fdsmc.errors import DataError
from ros_fdsmc.sim.result import DIVERGED, RMSE_WINDOWS, SimResult

__all__ = ["DIVERGED", "RMSE_WINDOWS", "chaos_metrics", "sync_metrics", "torque_chattering",
           "tracking_metrics", "window_key", "with_chattering"]


def window_key(t0: float, t1: float) -> str:
    """``"0.1-20"``-style key of a window."""
    return f"{t0:g}-{t1:g}"


def sync_metrics(res: SimResult) -> dict[str, Any]:
    """RMSE per link (rad) over :data:`RMSE_WINDOWS` and the chattering index of the slave's
    applied torque (total variation per second in N*m/s, energy fraction above 50 Hz).

    The same object as ``with_chattering(tracking_metrics(t, error), torque_chattering(t,
    tau_app))``: a caller that holds only those series (``ros-fdsmc simulate`` frees the rest
    of the run before the spectrum) gets the same doubles.
    """
    assert res.slave is not None
    return with_chattering(tracking_metrics(res.t, res.error),
                           torque_chattering(res.t, res.slave.tau_app))


def tracking_metrics(t: np.ndarray, err: np.ndarray) -> dict[str, Any]:
    """Divergence, RMSE per link (rad) over :data:`RMSE_WINDOWS` and the largest error.

    Parameters
    ----------
    t : ndarray, shape (n + 1,)
        Sample times (s).
    err : ndarray, shape (n + 1, 2)
        Tracking error ``theta_s - theta_m`` (rad).

    Returns
    -------
    dict
        ``rmse`` (per window key, per link; ``None`` for a run that blew up), ``diverged``,
        ``diverged_at_s`` (s or ``None``) and ``max_abs_error`` (rad, per link).
    """
    end = float(t[-1])
    bad = ~np.isfinite(err).all(axis=1) | (np.abs(np.nan_to_num(err, nan=np.inf)) > DIVERGED
                                            ).any(axis=1)
    out: dict[str, Any] = {"rmse": {}, "diverged": bool(bad.any()),
                           "diverged_at_s": float(t[np.argmax(bad)]) if bad.any() else None}
    del bad
    for t0, t1 in RMSE_WINDOWS:
        t1 = min(t1, end)
        if t1 - t0 < 10 * (t[1] - t[0]):
            continue
        if np.isfinite(err).all():
            r = np.atleast_1d(rmse(t, err, (t0, t1)))
            out["rmse"][window_key(t0, t1)] = {"link1": float(r[0]), "link2": float(r[1])}
        else:  # a run that blew up has no RMSE (JSON null)
            out["rmse"][window_key(t0, t1)] = {"link1": None, "link2": None}
    with np.errstate(invalid="ignore"):
        out["max_abs_error"] = {f"link{j + 1}": float(np.nanmax(np.abs(err[:, j])))
                                for j in (0, 1)}
    return out


def torque_chattering(t: np.ndarray, tau: np.ndarray, *, overwrite_tau: bool = False
                      ) -> dict[str, float | None]:
    """Chattering index of an applied torque: ``tv_per_s`` (N*m/s) and ``hf_fraction`` (energy
    share above 50 Hz), both ``None`` for a torque that is not finite or overflows the spectrum.

    Parameters
    ----------
    t : ndarray, shape (n + 1,)
        Sample times (s).
    tau : ndarray, shape (n + 1, 2)
        Torque applied over ``[t_k, t_k + h)`` (N*m).
    overwrite_tau : bool
        Let the spectrum work in ``tau`` itself (its values are lost; same figures, no copy).
    """
    if np.isfinite(tau).all() and np.abs(tau).max() < 1e100:
        try:
            ch = chattering_index(t, tau, overwrite_tau=overwrite_tau)
            return {"tv_per_s": float(ch.tv_per_s), "hf_fraction": float(ch.hf_fraction)}
        except DataError:  # a torque that overflowed the spectrum: no index
            pass
    return {"tv_per_s": None, "hf_fraction": None}


def with_chattering(tracking: dict[str, Any], chattering: dict[str, Any]) -> dict[str, Any]:
    """:func:`sync_metrics`' object from its two parts, keys in its order (``chattering``
    before ``max_abs_error``)."""
    out = {k: v for k, v in tracking.items() if k != "max_abs_error"}
    out["chattering"] = chattering
    out["max_abs_error"] = tracking["max_abs_error"]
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
