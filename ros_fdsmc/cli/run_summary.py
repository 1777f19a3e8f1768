"""What ``ros-fdsmc run`` prints at its end: one screen, or one JSON object with ``--json``.

Computed from what the run already holds (the nodes' records, the recorder's counts), not
from the bag: :func:`ros_fdsmc.analysis.sync_metrics.sync_metrics` on the trajectories the
launcher read back, the same metrics ``simulate --json`` prints, in milliseconds. A run whose
trajectories are not here (an external controller, a split part) has no metrics in it:
``ros-fdsmc analyze BAG`` computes them from the bag.
"""

from __future__ import annotations

from typing import Any


def run_summary(graph: Any, sc: Any, what: str) -> dict[str, Any]:
    """The summary of a finished run.

    Parameters
    ----------
    graph : ros_fdsmc.launch.GraphRun
        The run.
    sc : ros_fdsmc.sim.scenario.Scenario
        Its scenario.
    what : str
        ``graph <scenario>`` or the part that ran here.

    Returns
    -------
    dict
        ``what``, ``scenario``, ``controller``, ``duration_s``, ``step_wall_s``, ``rtf``,
        ``messages``, ``rejected``, ``domain_id``, ``bag`` (str or None), ``recorded_messages``,
        ``recorded_topics``, ``rejections`` (per node, per topic: counts by reason and the
        topic's publishers; :mod:`ros_fdsmc.protocol.rejections`); for a sync scenario whose
        trajectories are here also ``rmse``
        (per window, link1/link2 in rad), ``link2_rmse_5_end`` (rad), ``torque_tv_per_s``
        (N*m/s, the slave's applied torque) and ``diverged`` / ``diverged_at_s``.
    """
    import math

    out: dict[str, Any] = {
        "what": what, "scenario": sc.name,
        "controller": sc.controller.get("type") if sc.slave is not None else None,
        "duration_s": float(sc.duration), "step_wall_s": float(graph.step_wall_s),
        "rtf": None if math.isnan(graph.rtf) else float(graph.rtf),
        "messages": int(graph.messages), "rejected": int(sum(graph.rejected.values())),
        "domain_id": int(graph.domain_id),
        "bag": None if graph.bag is None else str(graph.bag),
        "recorded_messages": int(sum(graph.bag_counts.values())),
        "recorded_topics": len(graph.bag_counts),
        "rejections": dict(getattr(graph, "rejections", {}) or {}),
    }
    if graph.result is not None and sc.slave is not None:
        from ros_fdsmc.analysis.sync_metrics import sync_metrics

        m = sync_metrics(graph.result)
        late = [v for k, v in m["rmse"].items() if k.startswith("5")]
        out.update({"rmse": m["rmse"],
                    "link2_rmse_5_end": late[0]["link2"] if late else None,
                    "torque_tv_per_s": m["chattering"]["tv_per_s"],
                    "diverged": m["diverged"], "diverged_at_s": m["diverged_at_s"]})
    records = getattr(graph, "records", None) or {}
    schedules = {node: r["schedule"] for node, r in records.items()
                 if hasattr(r, "get") and r.get("schedule") is not None}
    if schedules:  # a wall-clock run (docs/wallclock.md)
        from ros_fdsmc.analysis.wall_timing import timing_metrics

        t = timing_metrics(schedules, round(sc.control_period * 1e9))
        out["wall_clock"] = {"ticks": t["ticks"], "misses": t["misses"],
                             "miss_fraction": t["miss_fraction"],
                             "period_jitter_p99_us": t["period_jitter_p99_us"],
                             "delay_ms": {r: v["delay_ms"] for r, v in t["robots"].items()}}
    return out


def _num(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def format_summary(s: dict[str, Any]) -> str:
    """The summary as the lines ``ros-fdsmc run`` prints (one screen)."""
    rtf = _num(s["rtf"], ".2f")
    lines = [f"{s['what']}: {s['duration_s']:g} s simulated in {s['step_wall_s']:.2f} s of "
             f"stepping (real-time factor {rtf}), {s['messages']} messages, "
             f"{s['rejected']} rejected, ROS domain {s['domain_id']}"]
    if s.get("rejections"):
        from ros_fdsmc.protocol.rejections import summary_lines

        lines += ["rejected messages, per node:", *summary_lines(s["rejections"])]
    if s["bag"] is not None:
        lines.append(f"recorded {s['recorded_messages']} messages on {s['recorded_topics']} "
                     f"topics (all published) into {s['bag']}")
    if "rmse" in s:
        late = next(((k, v) for k, v in s["rmse"].items() if k.startswith("5")), None)
        if late is not None:
            lines.append(f"  link-2 RMSE [{late[0]}] s: {_num(late[1]['link2'], '.4g')} rad "
                         f"(link 1: {_num(late[1]['link1'], '.4g')} rad)")
        else:  # shorter than 5 s: the whole-run window
            first = next(iter(s["rmse"].items()), None)
            if first is None:
                lines.append("  link-2 RMSE: - (the run is too short for a window)")
            else:
                lines.append(f"  link-2 RMSE [{first[0]}] s: {_num(first[1]['link2'], '.4g')} "
                             "rad (no [5, end] window: the run is shorter than 5 s)")
        lines.append(f"  torque TV: {_num(s['torque_tv_per_s'], '.4g')} N*m/s "
                     "(slave's applied torque, total variation per second)")
        lines.append("  diverged: " + (f"yes, at {s['diverged_at_s']:g} s" if s["diverged"]
                                       else "no"))
    if "wall_clock" in s:
        w = s["wall_clock"]
        lines.append(f"  wall clock: {w['misses']} of {w['ticks']} ticks missed their deadline "
                     f"({100 * w['miss_fraction']:.2f} %), period jitter p99 "
                     f"{w['period_jitter_p99_us']:.0f} µs; realised delay p50 / p99 (ms): "
                     + ", ".join(f"{r} {v['p50']:.0f} / {v['p99']:.0f}"
                                 for r, v in w["delay_ms"].items()))
    if s["bag"] is not None:
        lines.append(f"  more: ros-fdsmc analyze {s['bag']}   (figures, report.md)")
    return "\n".join(lines)
