"""``ros-fdsmc simulate --replay BAG``: a wall-clock run re-run exactly from its bag.

The scenario is rebuilt from the bag's run configuration, the nodes' choices from their
``/<node>/schedule`` topics (:mod:`ros_fdsmc.bag.schedules`), and
:func:`ros_fdsmc.sim.wall_replay.replay` recomputes every sample; the recorded joint states
must come out bit for bit (exit 0), else the first differing sample is named (exit 1).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def compare(recorded, replayed) -> dict:
    """Per robot: whether theta and dtheta are equal bit for bit, and the first sample (and
    largest difference) where they are not."""
    out = {}
    for robot in ("master", "slave"):
        a, b = getattr(recorded, robot), getattr(replayed, robot)
        if a is None or b is None:
            continue
        ra = np.hstack([a.theta, a.dtheta])
        rb = np.hstack([b.theta, b.dtheta])
        same = ra.shape == rb.shape and np.array_equal(ra.view(np.int64), rb.view(np.int64))
        entry = {"samples": len(rb), "bit_for_bit": bool(same)}
        if not same and ra.shape == rb.shape:
            bad = np.flatnonzero((ra.view(np.int64) != rb.view(np.int64)).any(axis=1))
            entry["first_differing_sample"] = int(bad[0])
            with np.errstate(invalid="ignore"):
                entry["max_abs_difference"] = float(np.nanmax(np.abs(ra - rb)))
        out[robot] = entry
    return out


def run_replay(args: argparse.Namespace) -> int:
    """Replay ``args.replay``; print the comparison and the metrics; write ``--out``."""
    from ros_fdsmc.analysis.run_data import load_run
    from ros_fdsmc.analysis.sync_metrics import sync_metrics
    from ros_fdsmc.bag.schedules import read_schedules
    from ros_fdsmc.sim.schedule import Change, Schedule
    from ros_fdsmc.sim.wall_replay import replay, scenario_of_run_config

    t0 = time.perf_counter()
    recorded = load_run(args.replay)
    sc = scenario_of_run_config(recorded.scenario)
    schedules = {node: rows for node, (_cols, rows) in read_schedules(args.replay).items()}
    changes = Schedule(tuple(Change(int(k), str(p), float(v))
                             for k, p, v in recorded.param_changes))
    res = replay(sc, schedules, changes or None)
    same = compare(recorded, res)
    metrics: dict = {"replay": str(args.replay), "scenario": sc.name, "duration": sc.duration,
                     "wall_s": time.perf_counter() - t0, "comparison": same,
                     "bit_for_bit": all(v["bit_for_bit"] for v in same.values())}
    if sc.slave is not None:
        metrics.update(sync_metrics(res))
    if args.out:
        metrics["out"] = str(res.save(args.out))
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:
        for robot, v in same.items():
            word = "bit for bit" if v["bit_for_bit"] else (
                f"DIFFERS from sample {v.get('first_differing_sample')} (max |diff| "
                f"{v.get('max_abs_difference', float('nan')):.3g})")
            print(f"replay of {args.replay}: {robot} {v['samples']} samples, {word}")
        for window, links in metrics.get("rmse", {}).items():
            print(f"  RMSE over [{window.replace('-', ', ')}] s: "
                  + ", ".join(f"{k} {v:.3e} rad" for k, v in links.items()))
        if metrics.get("diverged"):
            print(f"  diverged at {metrics['diverged_at_s']:g} s")
    if not metrics["bit_for_bit"]:
        print("ros-fdsmc simulate --replay: the replay does not reproduce the recording",
              file=sys.stderr)
        return 1
    return 0
