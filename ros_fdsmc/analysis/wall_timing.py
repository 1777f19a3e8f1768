"""Timing of a wall-clock run from its nodes' schedules: jitter, misses, realised delays.

Inputs are the schedule rows of :mod:`ros_fdsmc.core.wall_clock` (``k``, ``late_ns``, then
each kind's columns; times in ns after the run's epoch, on the host's clock). Definitions:

* **lateness** of tick ``k``: its start minus its due time ``epoch + (k + phase) h``;
* **period jitter**: ``|(start_k - start_(k-1)) - h|``, the deviation of each period;
* **deadline miss**: a tick that started when the next was due (lateness >= ``h``);
* **realised delay** of a robot at sample ``k``: ``(k - j) h``, the age of the command ``j``
  it holds over ``[t_k, t_(k+1))`` (the configured dead time, the transport, the controller's
  phase and any lateness together); **transport**: controller tick start -> relay arrival,
  relay release -> simulator arrival.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: Nodes whose rows are one per tick (the relays' are one per released command).
TICK_NODES = ("clock", "master", "slave", "master_pd", "controller")
_PCT = (50, 99, 100)


def _stats(values_us: np.ndarray) -> dict[str, float]:
    if values_us.size == 0:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    p = np.percentile(values_us, _PCT)
    return {"p50": float(p[0]), "p99": float(p[1]), "max": float(p[2])}


def _sorted(rows: np.ndarray) -> np.ndarray:
    return rows[np.argsort(rows[:, 0], kind="stable")]


def timing_metrics(schedules: Mapping[str, np.ndarray], h_ns: int) -> dict[str, Any]:
    """Per node: ticks, misses, lateness and period jitter (µs: p50, p99, max); per robot the
    realised delay (ms) and the transport latencies (µs); the totals over every node.

    Parameters
    ----------
    schedules : mapping
        Node name -> its schedule rows.
    h_ns : int
        Control period (ns).
    """
    per_node: dict[str, Any] = {}
    ticks = misses = 0
    jitter_p99 = 0.0
    for node in TICK_NODES:
        if node not in schedules:
            continue
        rows = _sorted(np.asarray(schedules[node], dtype=float))
        late = rows[:, 1]
        jitter = np.abs(np.diff(late))  # starts differ by h + the lateness change
        m = int((late >= h_ns).sum())
        per_node[node] = {"ticks": len(rows), "misses": m, "miss_fraction": m / len(rows),
                          "late_us": _stats(late / 1e3), "period_jitter_us": _stats(jitter / 1e3)}
        ticks += len(rows)
        misses += m
        jitter_p99 = max(jitter_p99, per_node[node]["period_jitter_us"]["p99"])
    out: dict[str, Any] = {"nodes": per_node, "ticks": ticks, "misses": misses,
                           "miss_fraction": misses / ticks if ticks else float("nan"),
                           "period_jitter_p99_us": jitter_p99, "robots": {}}
    for robot, ctrl, relay in (("master", "master_pd", "relay_master"),
                               ("slave", "controller", "relay_slave")):
        if robot not in schedules:
            continue
        rows = _sorted(np.asarray(schedules[robot], dtype=float))
        held = rows[rows[:, 2] >= 0]
        age_ms = (held[:, 0] - held[:, 2]) * h_ns / 1e6
        entry: dict[str, Any] = {"delay_ms": _stats(age_ms), "samples_without_command":
                                 int((rows[:, 2] < 0).sum())}
        values, counts = np.unique(np.rint(age_ms / (h_ns / 1e6)).astype(int),
                                   return_counts=True)
        entry["delay_histogram_samples"] = {int(v): int(c) for v, c in zip(values, counts,
                                                                             strict=True)}
        if ctrl in schedules and relay in schedules:
            r, to_relay = _to_relay(schedules, ctrl, relay, h_ns)
            j = r[:, 0].astype(int)
            entry["to_relay_us"] = _stats(to_relay / 1e3)
            sent = dict(zip(j.tolist(), r[:, 3].tolist(), strict=True))
            first = {}
            for jj, recv in zip(held[:, 2].astype(int).tolist(), held[:, 3].tolist(),
                                strict=True):
                first.setdefault(jj, recv)
            lat = [recv - sent[jj] for jj, recv in first.items() if jj in sent]
            entry["to_robot_us"] = _stats(np.asarray(lat) / 1e3)
            entry["commands_released"] = int(len(r))
        out["robots"][robot] = entry
    return out


def _to_relay(schedules: Mapping[str, np.ndarray], ctrl: str, relay: str, h_ns: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """The relay's rows and, per released command, controller tick start -> relay arrival
    (ns; the controllers' phase is half a period)."""
    c = _sorted(np.asarray(schedules[ctrl], dtype=float))
    started = (c[:, 0] + 0.5) * h_ns + c[:, 1]
    r = np.asarray(schedules[relay], dtype=float)
    j = r[:, 0].astype(int)
    ok = (j >= 0) & (j < len(started))
    return r, r[ok, 2] - started[j[ok]]


def timing_section(t: Mapping[str, Any], rmse_lockstep: Mapping[str, Any] | None = None,
                   rmse_wall: Mapping[str, Any] | None = None) -> str:
    """The report's *Wall-clock timing* section (markdown)."""
    rows = ["| node | ticks | misses | lateness p50 / p99 / max (µs) | "
            "period jitter p50 / p99 / max (µs) |", "|---|---|---|---|---|"]
    for node, v in t["nodes"].items():
        la, ji = v["late_us"], v["period_jitter_us"]
        rows.append(f"| {node} | {v['ticks']} | {v['misses']} ({100 * v['miss_fraction']:.2f} "
                    f"%) | {la['p50']:.0f} / {la['p99']:.0f} / {la['max']:.0f} | "
                    f"{ji['p50']:.0f} / {ji['p99']:.0f} / {ji['max']:.0f} |")
    rows += ["", "| robot | realised delay p50 / p99 / max (ms) | controller → relay "
             "p50 / p99 (µs) | relay → robot p50 / p99 (µs) |", "|---|---|---|---|"]
    for robot, v in t["robots"].items():
        d = v["delay_ms"]
        tr, tb = v.get("to_relay_us"), v.get("to_robot_us")
        rows.append(f"| {robot} | {d['p50']:.0f} / {d['p99']:.0f} / {d['max']:.0f} | "
                    + (f"{tr['p50']:.0f} / {tr['p99']:.0f}" if tr else "–") + " | "
                    + (f"{tb['p50']:.0f} / {tb['p99']:.0f}" if tb else "–") + " |")
    text = "\n".join(rows)
    if rmse_lockstep and rmse_wall:
        lines = [f"| {w} | {_f(rmse_wall[w]['link2'])} | {_f(rmse_lockstep[w]['link2'])} |"
                 for w in rmse_wall if w in rmse_lockstep]
        text += ("\n\nEffect on tracking: link-2 RMSE (rad) of this run and of the lockstep "
                 "reference (`simulate`, the configured delays exactly):\n\n| window (s) | wall "
                 "clock | lockstep |\n|---|---|---|\n" + "\n".join(lines))
    return text


def _f(v: Any) -> str:
    return "diverged" if v is None else f"{v:.3g}"


def timing_figure(schedules: Mapping[str, np.ndarray], h_ns: int, out: str | Path,
                  errors: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None) -> Path:
    """``wall_timing.png``: tick lateness over the run per node; the realised delay of each
    robot (histogram, ms); the transport latencies (histograms, µs); and, given ``errors``
    (label -> (t s, link-2 error rad), e.g. this run and its lockstep reference), the tracking
    error over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 4 if errors else 3, figsize=(20 if errors else 15, 4.2))
    for node in TICK_NODES:
        if node in schedules:
            rows = _sorted(np.asarray(schedules[node], dtype=float))
            ax[0].plot(rows[:, 0] * h_ns / 1e9, np.maximum(rows[:, 1], 1.0) / 1e3, lw=0.6,
                       label=node)
    ax[0].axhline(h_ns / 1e3, color="k", ls="--", lw=0.8, label="h (a miss above)")
    ax[0].set(yscale="log", xlabel="t (s)", ylabel="tick lateness (µs)",
              title="Tick start after its due time")
    ax[0].legend(fontsize=7)
    for robot in ("master", "slave"):
        if robot in schedules:
            rows = np.asarray(schedules[robot], dtype=float)
            held = rows[rows[:, 2] >= 0]
            age = (held[:, 0] - held[:, 2]) * h_ns / 1e6
            if age.size:
                ax[1].hist(age, bins=np.arange(age.min() - 0.5, age.max() + 1.5, 1.0),
                           alpha=0.6, label=robot)
    ax[1].set(xlabel="realised delay (ms)", ylabel="samples", yscale="log",
              title="Age of the command each sample holds")
    ax[1].legend(fontsize=8)
    for _robot, ctrl, relay in (("master", "master_pd", "relay_master"),
                               ("slave", "controller", "relay_slave")):
        if ctrl in schedules and relay in schedules:
            ax[2].hist(_to_relay(schedules, ctrl, relay, h_ns)[1] / 1e3, bins=60, alpha=0.6,
                       label=f"{ctrl} → {relay}")
    ax[2].set(xlabel="transport (µs)", ylabel="commands", yscale="log",
              title="Controller tick → relay arrival")
    ax[2].legend(fontsize=8)
    for label, (t, e) in (errors or {}).items():
        ax[3].plot(t, np.maximum(np.abs(e), 1e-12), lw=0.6, label=label)
    if errors:
        ax[3].set(yscale="log", xlabel="t (s)", ylabel="|θ2 master − θ2 slave| (rad)",
                  title="Link-2 tracking error: the real timing vs lockstep")
        ax[3].legend(fontsize=8)
    fig.tight_layout()
    path = Path(out) / "wall_timing.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
