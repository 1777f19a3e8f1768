"""``ros-fdsmc reproduce``: everything the paper's figures and numbers need, and the report.

Steps (each prints progress on stderr):

1. chaos study, reference simulation: one robot under delayed PD at L = 15 ms and 5 ms
   (Figs. 2-4), the bifurcation diagram w.r.t. L (Fig. 3a, batched, all cores) and the maximum
   Lyapunov exponent by Benettin on the delay system (the paper's 0.041);
2. master-slave through the node graph: ``ros-fdsmc run`` for sync-nominal and sync-uncertain
   with the FDSMC, recorded as bags, each analysed like ``ros-fdsmc analyze`` (Figs. 5-9, the
   RMSEs 7.089e-5 and 1.675e-2, the controlled exponent 0.0032);
3. the controller comparison (reference simulation; docs/controller.md);
4. ``report.md`` with every number of the paper next to ours.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``reproduce``."""
    p = sub.add_parser(
        "reproduce", help="run the whole reproduction of the paper and write report.md",
        description=__doc__.split("\n\n")[0] + " Runs the chaos study (reference simulation), "
        "the master-slave graph recorded as bags, the controller comparison, and writes "
        "report.md with the paper's numbers next to ours.")
    p.add_argument("--out", default="results/reproduce", metavar="DIR",
                   help="output directory (default %(default)s)")
    p.add_argument("--demo", action="store_true",
                   help="shorter runs (what `make demo` does: a few minutes)")
    p.add_argument("--no-graph", action="store_true",
                   help="use the reference simulation instead of the node graph for the "
                        "master-slave runs")
    p.add_argument("--loop", choices=("digital", "continuous"), default="digital",
                   help="digital: the chaos study of the graph's sampled loop only (default); "
                        "continuous: also the paper's DDE beside it (Figs. 2-4, bifurcation, "
                        "exponent table, h sweep), and the 0.041 row uses the DDE")
    p.set_defaults(func=run)


def log(msg: str) -> None:
    print(f"reproduce: {msg}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """Run every step; write ``report.md`` and ``metrics.json`` under ``--out``."""
    import numpy as np

    from ros_fdsmc.analysis import figures as fig
    from ros_fdsmc.analysis.bifurcation import bifurcation_diagram
    from ros_fdsmc.analysis.delay_lyapunov import max_lyapunov_delay
    from ros_fdsmc.analysis.report import fmt, render
    from ros_fdsmc.analysis.run_analysis import analyze_result
    from ros_fdsmc.cli.reproduce_chaos import chaos_continuous_section
    from ros_fdsmc.sim import build_scenario, simulate
    from ros_fdsmc.sim.compare import VARIANTS, controller_table, table_markdown

    t_start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    demo = args.demo
    summary: dict = {"demo": demo}
    ours: dict[str, str] = {}
    figs: list[tuple[str, str]] = []
    sections: list[tuple[str, str]] = []

    # 1. chaos study ------------------------------------------------------------------------
    chaos_T = 60.0 if demo else 100.0
    for L in (0.015, 0.005):
        tag = f"chaos-L{round(L * 1000)}ms"
        res = simulate(build_scenario("chaos", duration=chaos_T, L=L))
        m = analyze_result(res, out / tag, source="reference simulation")
        summary[tag] = {k: m[k] for k in ("lyapunov_data_master_theta2",)}
        log(f"{tag}: {chaos_T:g} s simulated and analysed")
    figs += [(f"one robot, L = 15 ms: {c}", f"chaos-L15ms/{f}") for c, f in (
        ("end-effector path (Fig. 2a)", "master_workspace.png"),
        ("time series of link 2 (Fig. 2b)", "master_theta2.png"),
        ("reconstructed attractor, 5 s delay (Fig. 3b)", "master_reconstructed.png"),
        ("joint-space attractor (Fig. 4a)", "master_joint_attractor.png"),
        ("Poincaré map θ1 = 0.5 rad (Fig. 4b)", "master_poincare.png"))]
    # L from 1 to 22 ms: beyond ~23 ms the arm starts to spin over (theta2 grows without
    # bound), which says nothing more about the onset and squashes the diagram
    n_L, bif_T = (22, 60.0) if demo else (85, 100.0)
    h_bif = 1e-3 if demo else 0.25e-3
    L_values = (np.arange(1, n_L + 1) * 1e-3 if demo
                else 1e-3 + np.arange(n_L) * h_bif)
    tb = time.perf_counter()
    bif = bifurcation_diagram(L_values, duration=bif_T, transient=bif_T / 2,
                              control_period=h_bif,
                              progress=lambda k, n: None)
    fig.bifurcation(bif.L_of_maxima, bif.maxima, out / "bifurcation.png")
    figs.insert(2, ("bifurcation diagram w.r.t. L (Fig. 3a)", "bifurcation.png"))
    n_dist = [bif.n_distinct(i) for i in range(len(bif.L))]
    onset = next((float(bif.L[i]) for i, n in enumerate(n_dist) if n > 4), None)
    summary["bifurcation"] = {"L_min": float(L_values[0]), "L_max": float(L_values[-1]),
                              "n": int(len(L_values)), "duration": bif_T,
                              "onset_L_s": onset, "wall_s": time.perf_counter() - tb}
    log(f"bifurcation: {len(L_values)} values of L, {bif_T:g} s each, "
        f"{time.perf_counter() - tb:.0f} s; irregular from L = {fmt(onset)} s")
    lyap: dict = {}
    for L in (0.015, 0.005):
        r = max_lyapunov_delay(L, duration=60.0 if demo else 200.0, seeds=2 if demo else 4)
        lyap[L] = r
        log(f"Benettin at L = {L * 1000:g} ms: {r.exponent:.3f} ± {r.stderr:.3f} 1/s")
    r15 = lyap[0.015]
    summary["lyapunov_benettin"] = {f"L{round(L * 1000)}ms": lyap[L].to_dict() for L in lyap}
    ours["lyapunov_chaotic"] = (
        f"{r15.exponent:.3f} ± {r15.stderr:.3f} 1/s (Benettin, L = 15 ms) = "
        f"{r15.per_sample:.3f} per {r15.sample_interval:g} s sample; "
        f"L = 5 ms: {lyap[0.005].exponent:.3f} 1/s")
    fig.benettin_running(r15.benettin.time, r15.benettin.running,
                       out / "benettin_L15ms.png")
    figs.append(("Benettin running estimate, L = 15 ms", "benettin_L15ms.png"))

    # 2. master-slave through the graph ------------------------------------------------------
    ms_T = 20.0
    for scen in ("sync-nominal", "sync-uncertain"):
        res, source = _master_slave(scen, ms_T, out, use_graph=not args.no_graph)
        m = analyze_result(res, out / scen, source=source)
        summary[scen] = {k: m.get(k) for k in ("rmse", "chattering", "diverged",
                                                "lyapunov_data_slave_theta2")}
        summary[scen]["source"] = source
        key = "rmse_uncertain" if scen == "sync-uncertain" else "rmse_nominal"
        ours[key] = "; ".join(f"{fmt(v['link2'])} rad over {w} s" for w, v in
                              m["rmse"].items()) + f" (fdsmc, through-relay; {source})"
        if scen == "sync-nominal":
            ls = m["lyapunov_data_slave_theta2"]
            ours["lyapunov_controlled"] = (
                f"{fmt(ls['exponent_per_s'])} 1/s (Rosenstein on the slave's θ2; verdict "
                f"{'chaotic' if ls['is_chaotic'] else 'not chaotic'})")
        figs += [(f"{scen}: {c}", f"{scen}/{f}") for c, f in (
            ("end-effector path of the slave (Fig. 5a)", "slave_workspace.png"),
            ("tracking error of link 2 (Figs. 5b, 8a)", "tracking_error.png"),
            ("sliding surfaces (Figs. 6, 9)", "sliding_surfaces.png"),
            ("control inputs (Figs. 6, 8b)", "control_inputs.png"),
            ("attractor of the slave (Fig. 7a)", "slave_joint_attractor.png"),
            ("reconstructed attractor of the slave (Fig. 7b)", "slave_reconstructed.png"))
            if (out / scen / f).exists()]
        log(f"{scen}: analysed ({source})")

    # 3. controller comparison ---------------------------------------------------------------
    variants = VARIANTS if not demo else tuple(v for v in VARIANTS
                                               if v[1] in ("pd", "paper", "fdsmc", "smc")
                                               and not v[2])
    rows = controller_table(20.0, variants=variants,
                            placements=None if not demo else ("through-relay",),
                            progress=lambda i, n, r: log(
                                f"controller table {i}/{n}: {r['label']}, {r['scenario']}, "
                                f"{r['placement']}"))
    table = table_markdown(rows)
    (out / "controllers.md").write_text(table)
    (out / "controllers.json").write_text(json.dumps(rows, indent=1, default=str))
    sections.append(("Controller comparison (reference simulation, 20 s)", table +
                     "\nWhat the rows mean and how the project's gains were chosen: "
                     "docs/controller.md."))
    sections.append(("Chaos study", (
        f"Bifurcation diagram: {len(L_values)} values of L from {L_values[0] * 1e3:g} to "
        f"{L_values[-1] * 1e3:g} ms, {bif_T:g} s each (maxima of θ2 after {bif_T / 2:g} s); "
        f"the motion is irregular from L ≈ {fmt(onset)} s on (more than 4 distinct maxima). "
        f"Benettin: {r15.exponent:.3f} ± {r15.stderr:.3f} 1/s at 15 ms, "
        f"{lyap[0.005].exponent:.3f} ± {lyap[0.005].stderr:.3f} 1/s at 5 ms.")))
    if getattr(args, "loop", "digital") == "continuous":  # the paper's DDE beside (#18)
        cc = chaos_continuous_section(out, demo, log)
        summary["chaos_continuous"] = cc["summary"]
        ours.update(cc["ours"])
        figs, sections = figs + cc["figures"], sections + cc["sections"]
    summary["wall_s"] = time.perf_counter() - t_start
    (out / "metrics.json").write_text(json.dumps(summary, indent=2, default=str))
    intro = ("Regenerated by `ros-fdsmc reproduce" + (" --demo" if demo else "") + "` "
             f"in {summary['wall_s']:.0f} s. Control period 1 ms (bifurcation: "
             f"{h_bif * 1e3:g} ms), zero-order hold, dead time as whole periods "
             "(docs/semantics.md). Sub-reports: `chaos-L15ms/`, `chaos-L5ms/`, "
             "`sync-nominal/`, `sync-uncertain/` (each with report.md and metrics.json).")
    (out / "report.md").write_text(render("Reproduction of Gholipour et al. (FDSMC)", intro,
                                          ours, sections, figs))
    print(f"results in {out.resolve()}/: report.md (open it first), metrics.json, "
          f"figures, bags/")
    return 0


def _master_slave(scen: str, duration: float, out: Path, use_graph: bool):
    """Run one master-slave scenario through the node graph, recorded as a bag, and load the
    bag back (the analysis then reads exactly what was recorded); else the reference."""
    from ros_fdsmc.cli.common import ProgressLine
    from ros_fdsmc.control.factory import controller_config
    from ros_fdsmc.errors import FdsmcError
    from ros_fdsmc.sim import build_scenario, simulate

    sc = build_scenario(scen, duration=duration, controller=controller_config("fdsmc"))
    if use_graph:
        from ros_fdsmc.analysis.run_data import load_run
        from ros_fdsmc.nodes.launch import GraphOptions, run_graph

        bag = out / "bags" / f"{scen}-fdsmc"
        log(f"{scen}: the node graph for {duration:g} s (8 processes), recording {bag}")
        try:
            g = run_graph(GraphOptions(scenario=scen, controller="fdsmc", duration=duration,
                                       bag=str(bag), force=True),
                          progress=ProgressLine(f"reproduce {scen}", sc.control_period))
            return load_run(bag), (f"node graph bag {bag.relative_to(out)}, real-time factor "
                                   f"{g.rtf:.2f}, {sum(g.bag_counts.values())} messages")
        except FdsmcError as exc:
            log(f"{scen}: the graph run failed ({exc}); using the reference simulation")
    return simulate(sc), "reference simulation"
