"""``reproduce``'s chaos study of both loops: the paper's continuous DDE beside the digital one.

:func:`chaos_continuous_section` adds to the report (docs/semantics.md, "Two loops"):

1. Figs. 2-4 of one robot at L = 15 and 5 ms in the continuous loop, shown beside the digital
   loop's (which ``reproduce`` makes in ``chaos-L15ms/``, ``chaos-L5ms/``);
2. the bifurcation diagram of the continuous loop beside the digital one (``bifurcation.png``);
3. the exponent table: Benettin for both loops at L = 5, 10, 15, 20 ms with standard errors,
   and jitcdde's continuous-DDE values quoted from an earlier external check;
4. the digital loop's exponent as its hold h shrinks (1, 0.5, 0.25, 0.1 ms) at L = 10, 15 ms.

The report's comparison with the paper's 0.041 uses the continuous loop's L = 15 ms value.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

#: jitcdde 1.8.3 ``jitcdde_lyap`` on the continuous DDE, 1000 s after 100 s, SE of 5 blocks
#: (an earlier external check): L (s) -> (exponent, standard error) in 1/s (SE not stated at
#: 5 ms). The 10 ms value was started without the exact history at rtol 1e-7 and is too low
#: (a later check with the exact history and the tangent equation disagrees); shown as quoted.
JITCDDE = {0.005: (-0.928, None), 0.010: (0.04, 0.02), 0.015: (0.54, 0.03),
           0.020: (-0.004, 0.003)}
#: RK4 step of the continuous loop in the full run's trajectories and exponents (s); the demo
#: uses 0.5 ms.
DDE_STEP = 0.25e-3
TABLE_L = (0.005, 0.010, 0.015, 0.020)
SWEEP_L = (0.010, 0.015)
SWEEP_H = (1e-3, 0.5e-3, 0.25e-3, 0.1e-3)
#: (figure caption, file) of the per-robot analysis shown side by side.
FIGS = (("end-effector path (Fig. 2a)", "master_workspace.png"),
        ("time series of link 2 (Fig. 2b)", "master_theta2.png"),
        ("reconstructed attractor, 5 s delay (Fig. 3b)", "master_reconstructed.png"),
        ("joint-space attractor (Fig. 4a)", "master_joint_attractor.png"),
        ("Poincaré map θ1 = 0.5 rad (Fig. 4b)", "master_poincare.png"))


def _settings(demo: bool) -> dict[str, Any]:
    """Run lengths (s), seeds and grids for the demo and the full run."""
    if demo:
        return {"dde_step": 0.5e-3, "traj_T": 60.0, "bif_L": np.arange(1, 23) * 1e-3, "bif_T": 60.0,
                "bif_dt": 0.5e-3, "lyap": {"duration": 20.0, "transient": 5.0, "align": 5.0,
                                           "seeds": 2, "blocks": 2},
                "sweep": {"duration": 10.0, "transient": 5.0, "align": 5.0, "seeds": 2,
                          "blocks": 2}}
    return {"dde_step": DDE_STEP, "traj_T": 100.0, "bif_L": 1e-3 + np.arange(85) * 0.25e-3,
            "bif_T": 100.0,
            "bif_dt": 0.25e-3, "lyap": {"duration": 200.0, "transient": 20.0, "align": 20.0,
                                        "seeds": 4, "blocks": 5},
            "sweep": {"duration": 60.0, "transient": 10.0, "align": 10.0, "seeds": 4,
                      "blocks": 3}}


def _trajectories(out: Path, cfg: dict, log: Callable[[str], None]) -> dict:
    """One robot per L in the continuous loop, analysed like the digital one."""
    from ros_fdsmc.analysis.run_analysis import analyze_result
    from ros_fdsmc.sim import build_scenario
    from ros_fdsmc.sim.continuous import simulate_continuous

    summary = {}
    for L in (0.015, 0.005):
        tag = f"chaos-continuous-L{round(L * 1000)}ms"
        res = simulate_continuous(build_scenario("chaos", duration=cfg["traj_T"], L=L),
                                  dt=cfg["dde_step"])
        m = analyze_result(res, out / tag, source="reference simulation, continuous loop")
        summary[tag] = {"lyapunov_data_master_theta2": m["lyapunov_data_master_theta2"]}
        log(f"{tag}: {cfg['traj_T']:g} s simulated and analysed")
    return summary


def _bifurcation(out: Path, cfg: dict, log: Callable[[str], None]) -> dict:
    """The continuous loop's diagram on the digital one's L grid."""
    from ros_fdsmc.analysis import figures as fig
    from ros_fdsmc.analysis.bifurcation_diagram import bifurcation_diagram

    L, T = cfg["bif_L"], cfg["bif_T"]
    bif = bifurcation_diagram(L, duration=T, transient=T / 2, control_period=cfg["bif_dt"],
                              loop="continuous")
    fig.bifurcation(bif.L_of_maxima, bif.maxima, out / "bifurcation_continuous.png")
    n_dist = [bif.n_distinct(i) for i in range(len(bif.L))]
    onset = next((float(bif.L[i]) for i, n in enumerate(n_dist) if n > 4), None)
    log(f"bifurcation, continuous loop: {len(L)} values of L; irregular from {onset} s")
    return {"n": int(len(L)), "duration": T, "step": cfg["bif_dt"], "onset_L_s": onset,
            "n_distinct": n_dist, "diverged": [bool(v) for v in bif.diverged]}


def _exponents(cfg: dict, log: Callable[[str], None]) -> dict:
    """Benettin for both loops at every L of the table."""
    from ros_fdsmc.analysis.delay_lyapunov import max_lyapunov_delay

    rows = {}
    for L in TABLE_L:
        for loop in ("continuous", "digital"):
            r = max_lyapunov_delay(L, loop=loop, dde_step=cfg["dde_step"], **cfg["lyap"])
            rows[f"{loop}_L{round(L * 1000)}ms"] = r.to_dict()
            log(f"Benettin, {loop}, L = {L * 1e3:g} ms: {r.exponent:+.3f} ± {r.stderr:.3f} 1/s")
    return rows


def _h_sweep(cfg: dict, log: Callable[[str], None]) -> dict:
    """The digital loop's exponent as the hold shrinks."""
    from ros_fdsmc.analysis.delay_lyapunov import max_lyapunov_delay

    rows = {}
    for L in SWEEP_L:
        for h in SWEEP_H:
            r = max_lyapunov_delay(L, loop="digital", control_period=h,
                                   renorm_every=round(0.1 / h), **cfg["sweep"])
            rows[f"L{round(L * 1000)}ms_h{h * 1e3:g}ms"] = r.to_dict()
            log(f"Benettin, digital h = {h * 1e3:g} ms, L = {L * 1e3:g} ms: "
                f"{r.exponent:+.3f} ± {r.stderr:.3f} 1/s")
    return rows


def _pm(row: dict) -> str:
    return f"{row['exponent_per_s']:+.3f} ± {row['stderr_per_s']:.3f}"


def _tables(exps: dict, sweep: dict, cfg: dict) -> str:
    """Markdown: the exponent table and the h sweep."""
    ly, sw = cfg["lyap"], cfg["sweep"]
    from ros_fdsmc.analysis.paper_report import estimator_label

    first = exps[f"continuous_L{round(TABLE_L[0] * 1000)}ms"]
    lines = [f"Largest Lyapunov exponent (1/s): {estimator_label(first)} as "
             "`max_lyapunov_delay` reports it (requested: "
             f"{ly['duration']:g} s after a {ly['transient']:g} s transient and a "
             f"{ly['align']:g} s alignment, {ly['seeds']} seeds × {ly['blocks']} blocks; "
             f"± standard error). Continuous: RK4 step {cfg['dde_step'] * 1e3:g} ms; digital: "
             "h = 1 ms. jitcdde: an earlier external check, quoted; its 10 ms value was started "
             "without the exact history (rtol 1e-7) and is too low.\n",
             "| L | continuous (ours) | continuous (jitcdde, quoted) | "
             "digital h = 1 ms (ours) |", "|---|---|---|---|"]
    for L in TABLE_L:
        k = round(L * 1000)
        j, se = JITCDDE[L]
        jit = f"{j:+.3f}" + (f" ± {se:.3f}" if se is not None else "")
        lines.append(f"| {k} ms | {_pm(exps[f'continuous_L{k}ms'])} | {jit} | "
                     f"{_pm(exps[f'digital_L{k}ms'])} |")
    lines += ["", f"The digital loop as its hold h shrinks ({sw['duration']:g} s, "
              f"{sw['seeds']} seeds × {sw['blocks']} blocks):\n",
              "| L | " + " | ".join(f"h = {h * 1e3:g} ms" for h in SWEEP_H)
              + " | continuous |", "|---" * (len(SWEEP_H) + 2) + "|"]
    for L in SWEEP_L:
        k = round(L * 1000)
        cells = [_pm(sweep[f"L{k}ms_h{h * 1e3:g}ms"]) for h in SWEEP_H]
        lines.append(f"| {k} ms | " + " | ".join(cells)
                     + f" | {_pm(exps[f'continuous_L{k}ms'])} |")
    return "\n".join(lines) + "\n"


def _side_by_side() -> str:
    """Markdown table of the digital and continuous figures."""
    lines = ["| | digital loop (the node graph's) | continuous loop (the paper's DDE) |",
             "|---|---|---|",
             "| bifurcation diagram (Fig. 3a) | ![](bifurcation.png) | "
             "![](bifurcation_continuous.png) |"]
    for L in (15, 5):
        for cap, f in FIGS:
            lines.append(f"| L = {L} ms: {cap} | ![](chaos-L{L}ms/{f}) | "
                         f"![](chaos-continuous-L{L}ms/{f}) |")
    return "\n".join(lines) + "\n"


def chaos_continuous_section(out: Path, demo: bool, log: Callable[[str], None]) -> dict:
    """Run the two-loop chaos study; return its part of the report.

    Parameters
    ----------
    out : Path
        ``reproduce``'s output directory (sub-directories ``chaos-continuous-L15ms/``,
        ``chaos-continuous-L5ms/`` and ``bifurcation_continuous.png`` are written there).
    demo : bool
        Shorter runs.
    log : callable
        ``log(message)`` for progress.

    Returns
    -------
    dict
        ``{"summary": {...}, "ours": {...}, "figures": [(caption, relpath)],
        "sections": [(title, markdown)]}``; ``ours["lyapunov_chaotic"]`` is the continuous
        loop's L = 15 ms exponent (the paper's system).
    """
    cfg = _settings(demo)
    summary: dict[str, Any] = {"trajectories": _trajectories(out, cfg, log),
                               "bifurcation": _bifurcation(out, cfg, log)}
    summary["exponents"] = exps = _exponents(cfg, log)
    summary["h_sweep"] = sweep = _h_sweep(cfg, log)
    c15, d15 = exps["continuous_L15ms"], exps["digital_L15ms"]
    from ros_fdsmc.analysis.paper_report import estimator_label

    ours = {"lyapunov_chaotic": (
        f"{_pm(c15)} 1/s (continuous loop = the paper's DDE, L = 15 ms; "
        f"{estimator_label(c15)}); the per-sample value at Δt = {c15['sample_interval']:g} s "
        f"is λ·{c15['sample_interval']:g} = {c15['per_sample']:+.3f}; digital loop "
        f"(h = 1 ms): {_pm(d15)} 1/s ({estimator_label(d15)})")}
    onset = summary["bifurcation"]["onset_L_s"]
    text = (_tables(exps, sweep, cfg) + "\nBifurcation diagram of the continuous loop: "
            f"irregular from L ≈ {onset} s (more than 4 distinct maxima). Sampling and holding "
            "the PD (the digital loop) moves the chaos onset and the exponents; "
            "docs/semantics.md explains when each loop is the right model.\n\n"
            + _side_by_side())
    return {"summary": summary, "ours": ours,
            "figures": [("bifurcation diagram, continuous loop (Fig. 3a, the paper's DDE)",
                         "bifurcation_continuous.png")],
            "sections": [("Chaos study: the continuous loop (paper) beside the digital loop "
                          "(graph)", text)]}
