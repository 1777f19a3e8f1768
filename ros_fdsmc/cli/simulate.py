"""``ros-fdsmc simulate``: the in-process reference simulation (no ROS)."""

from __future__ import annotations

import argparse
import json
import sys
import time

from ros_fdsmc.cli.common import (
    ProgressLine,
    add_delay_options,
    add_scenario_options,
    check_before_run,
    scenario_from_args,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``simulate``."""
    p = sub.add_parser(
        "simulate", help="run the in-process reference simulation (no ROS)",
        description="Run the reference simulation of a scenario: the same cores the node graph "
                    "runs, in one process, as the oracle for the graph and the fast path for "
                    "studies. Writes the trajectories (--out) and prints metrics (--json).")
    add_scenario_options(p)
    add_delay_options(p)
    p.add_argument("--out", metavar="FILE.csv|FILE.npz",
                   help="write every sample: t, per robot theta1..2, dtheta1..2, applied torque "
                        "tau1..2 (over [t, t+h)), commanded torque tau_cmd1..2, diagnostics; CSV "
                        "values at full double precision (they read back bit for bit)")
    p.add_argument("--loop", choices=("digital", "continuous"), default="digital",
                   help="digital: PD sampled and held over h, as the node graph (default); "
                        "continuous: the paper's delay-differential equation (chaos scenario "
                        "only; docs/semantics.md)")
    p.add_argument("--schedule", metavar="FILE.csv|FILE.yaml",
                   help="gain changes (k or t, param, value) applied at those samples, as a "
                        "live `ros2 param set /controller ...` is in the graph (docs/protocol.md, "
                        "Live tuning; `ros-fdsmc bag schedule BAG` writes one from a bag)")
    p.add_argument("--replay", metavar="BAG",
                   help="re-run a wall-clock recording (`run --clock wall`) from the schedule "
                        "in its bag (which sample each controller step used, which command "
                        "each simulator step applied) and check that the recorded joint "
                        "states come out bit for bit (exit 1 if not); the scenario is the "
                        "bag's, the scenario options are ignored")
    p.add_argument("--json", action="store_true", help="print a metrics object to stdout")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the scenario, write ``--out``, print metrics."""
    from ros_fdsmc.analysis.sync_metrics import (
        chaos_metrics,
        torque_chattering,
        tracking_metrics,
        with_chattering,
    )
    from ros_fdsmc.sim.oracle import simulate

    if getattr(args, "replay", None):
        from ros_fdsmc.cli.replay import run_replay
        return run_replay(args)
    sc = scenario_from_args(args)
    check_before_run(sc, args)
    schedule = None
    if getattr(args, "schedule", None):
        from ros_fdsmc.sim.schedule import load_schedule
        schedule = load_schedule(args.schedule, sc)
    progress = ProgressLine("simulate", sc.control_period, enabled=not args.quiet)
    t0 = time.perf_counter()
    if getattr(args, "loop", "digital") == "continuous":
        if schedule:
            from ros_fdsmc.errors import ParameterError
            raise ParameterError("`--schedule` changes controller gains: it needs a slave "
                                 "scenario, not `--loop continuous`")
        from ros_fdsmc.sim.continuous import simulate_continuous

        res = simulate_continuous(sc)
    else:
        res = simulate(sc, progress=progress, schedule=schedule)
    wall = time.perf_counter() - t0
    metrics: dict = {"scenario": sc.name, "duration": sc.duration,
                     "control_period": sc.control_period, "wall_s": wall,
                     "master_dead_time": sc.master.dead_time,
                     "loop": getattr(args, "loop", "digital")}
    path = None
    if args.out:  # on disk before the analysis, which then needs only three of its series
        path = res.save(args.out)
        if not args.json:
            print(f"wrote {path}", file=sys.stderr)
    if sc.slave is None:
        metrics.update(chaos_metrics(res, sc.reference.period))
    else:
        metrics.update({"controller": sc.controller, "slave_dead_time": sc.slave.dead_time,
                        "slave_delay": sc.slave_delay.to_dict(sc.control_period)})
        # The analysis needs three series of the run: t, the tracking error and the slave's
        # applied torque. The run's arrays (160 B a sample for FDSMC) are freed before the
        # torque's spectrum, whose FFT at an awkward length (Bluestein) needs ~140 B a sample
        # on its own: the peak is then the larger of the two, not their sum. The doubles are
        # sync_metrics' (the same operations on the same values).
        events, changes, t = res.events, res.param_changes, res.t
        theta_m, theta_s, tau = res.master.theta, res.slave.theta, res.slave.tau_app
        del res  # the diagnostics go; the views keep the master's and the slave's rows
        err = theta_s - theta_m  # SimResult.error
        del theta_m, theta_s  # the master's rows go
        tau = tau.copy()  # the slave's rows go
        tracking = tracking_metrics(t, err)
        del err
        metrics.update(with_chattering(tracking, torque_chattering(t, tau, overwrite_tau=True)))
        del tau
        metrics["events"] = events
        if changes:
            metrics["param_changes"] = [list(c) for c in changes]
    if path is not None:
        metrics["out"] = str(path)
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:
        _print_summary(metrics)
    return 0


def _print_summary(m: dict) -> None:
    print(f"scenario {m['scenario']}: {m['duration']:g} s simulated in {m['wall_s']:.2f} s")
    if "rmse" in m:
        for win, v in m["rmse"].items():
            print(f"  RMSE [{win}] s: link1 {v['link1']:.4g} rad, link2 {v['link2']:.4g} rad")
        c = m["chattering"]
        print(f"  chattering: {c['tv_per_s']:.4g} N*m/s total variation, "
              f"{100 * c['hf_fraction']:.3g} % of torque energy above 50 Hz")
    else:
        print(f"  max |dtheta| = {m['max_abs_dtheta']} rad/s; stroboscopic spread at the "
              f"reference period {m['stroboscopic_spread_rad']:.3g} rad")
