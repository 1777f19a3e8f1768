"""The adaptive FDSMC's study: its named target cases, each a reference simulation.

Cases (20 s, torque through the slave's 15 ms dead time, link-2 RMSE over [5, 20] s):

* ``nominal`` / ``eq26``: the nominal and the Eq. 26 slave;
* ``box``: a slave drawn from the ``u = 0.6`` box: each of ``l1, l2, m1, m2, D1, D2`` of the
  nominal robot scaled by ``1 + 0.6 xi``, ``xi ~ U[-1, 1]`` independent, drawn in that order
  from ``numpy.random.default_rng(seed)``;
* ``delay``: Eq. 26 slave, the controller assuming another dead time than the true 15 ms;
* ``noise``: Eq. 26 slave, seeded measurement noise on the slave's theta and dtheta as the
  controller sees them;
* ``true 19 ms``: Eq. 26 slave whose relay holds 19 ms, the controller starting from 15 ms;
* ``jitter``: Eq. 26 slave through an uncertain delay, uniform 10-20 ms per command with 5 %
  loss (delay seed 0), the controller told nothing of it (15 ms start guess).
"""

from __future__ import annotations

import multiprocessing
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ros_fdsmc.analysis.sync_metrics import sync_metrics, window_key
from ros_fdsmc.core.robot import NOMINAL, RobotParams
from ros_fdsmc.sim import build_scenario, simulate

#: Relative half-width of the uncertainty box.
BOX_U = 0.6
BOX_NAMES = ("l1", "l2", "m1", "m2", "D1", "D2")


def box_draw(seed: int, u: float = BOX_U) -> RobotParams:
    """The slave of draw ``seed`` from the ``u`` box around the nominal robot."""
    xi = np.random.default_rng(seed).uniform(-1.0, 1.0, len(BOX_NAMES))
    nom = NOMINAL.as_dict()
    return RobotParams(**{n: nom[n] * (1.0 + u * x) for n, x in zip(BOX_NAMES, xi, strict=True)})


def _yaml(slave: RobotParams | None, controller: dict[str, Any],
          relay: dict[str, Any] | None = None) -> str:
    lines = []
    if relay:
        lines += ["relay_slave:", "  ros__parameters:"]
        lines += [f"    {k}: {v!r}" for k, v in relay.items()]
    if slave is not None:
        lines += ["slave:", "  ros__parameters:", "    preset: nominal"]
        lines += [f"    {k}: {v!r}" for k, v in slave.as_dict().items()]
    if controller:
        lines += ["controller:", "  ros__parameters:"]
        lines += [f"    {k}: {v!r}" for k, v in controller.items()]
    return "\n".join(lines) + "\n"


def scenario_for(case: str, controller: str = "afdsmc", duration: float = 20.0,
                 slave: RobotParams | None = None, params: dict | None = None,
                 relay: dict | None = None):
    """The :class:`~ros_fdsmc.sim.scenario.Scenario` of one case.

    Parameters
    ----------
    case : {'nominal', 'eq26'}
        Base scenario (``sync-nominal`` or ``sync-uncertain``).
    controller : str
        Controller kind.
    duration : float
        Simulated time (s).
    slave : RobotParams, optional
        Replaces the slave's parameters (``box`` draws).
    params : dict, optional
        Controller parameters (``assumed_dead_time``, ``noise_theta``, ...).
    relay : dict, optional
        The slave relay's parameters (``dead_time``, ``delay_model``, ...).
    """
    from ros_fdsmc.sim.controllers import controller_config

    name = {"nominal": "sync-nominal", "eq26": "sync-uncertain"}[case]
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        if slave is not None or params or relay:
            f = Path(tmp) / "case.yaml"
            f.write_text(_yaml(slave, params or {}, relay))
            files.append(f)
        return build_scenario(name, duration=duration, param_files=files,
                              controller=controller_config(controller))


def run_case(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one case ``spec`` = ``{"case", "controller", "duration", "seed" (box draw),
    "params", "relay"}``; return its metrics (RMSE [5, 20] s, TV, divergence, base-parameter
    error)."""
    slave = box_draw(spec["seed"]) if spec.get("seed") is not None else None
    sc = scenario_for(spec.get("case", "eq26"), spec.get("controller", "afdsmc"),
                      spec.get("duration", 20.0), slave, spec.get("params"), spec.get("relay"))
    res = simulate(sc)
    m = sync_metrics(res)
    win = m["rmse"].get(window_key(5.0, min(20.0, sc.duration)), {})  # [5, 20] s, clipped
    out = {**spec, "rmse_link2": win.get("link2"), "rmse_link1": win.get("link1"),
           "tv_per_s": m["chattering"]["tv_per_s"], "diverged": m["diverged"]}
    labels = list(res.diagnostic_labels)
    if "J1_hat" in labels:
        i = labels.index("J1_hat")
        true = np.asarray(sc.slave.params.coeffs)
        k5 = int(round(5.0 / sc.control_period))
        est = res.diagnostics[min(k5, len(res.t) - 1), i:i + 5]
        out["param_error_5s"] = float(np.max(np.abs(est - true) / true))
        out["param_error_end"] = float(np.max(np.abs(res.diagnostics[-1, i:i + 5] - true)
                                              / true))
    return out


def run_cases(specs: list[dict[str, Any]], processes: int = 2) -> list[dict[str, Any]]:
    """:func:`run_case` over ``specs`` on ``processes`` worker processes (order kept)."""
    if processes <= 1 or len(specs) == 1:
        return [run_case(s) for s in specs]
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(processes) as pool:
        return pool.map(run_case, specs, chunksize=1)


def box_study(n: int = 64, processes: int = 2, controller: str = "afdsmc",
              duration: float = 20.0) -> dict[str, Any]:
    """The ``n`` seeded box draws (seeds ``0 .. n-1``): per-draw rows and the summary
    (95th percentile and maximum of the link-2 RMSE, number diverged)."""
    rows = run_cases([{"case": "nominal", "controller": controller, "duration": duration,
                       "seed": s} for s in range(n)], processes)
    r = np.array([np.inf if (x["diverged"] or x["rmse_link2"] is None) else x["rmse_link2"]
                  for x in rows])
    return {"rows": rows, "p95": float(np.percentile(r, 95)), "max": float(r.max()),
            "median": float(np.median(r)), "n_diverged": int(sum(x["diverged"] for x in rows))}


#: The uncertain delay of the ``jitter`` case (relay parameters).
JITTER = {"delay_model": "uniform", "delay_min": 0.010, "delay_max": 0.020, "delay_loss": 0.05,
          "delay_seed": 0}

#: The named target cases of the adaptive study (besides the box), as run specs.
TARGET_CASES = {
    "nominal": {"case": "nominal"},
    "eq26": {"case": "eq26"},
    "eq26, assumed 13 ms": {"case": "eq26", "params": {"assumed_dead_time": 0.013}},
    "eq26, assumed 17 ms": {"case": "eq26", "params": {"assumed_dead_time": 0.017}},
    "eq26, noise": {"case": "eq26", "params": {"noise_theta": 1e-5, "noise_dtheta": 1e-3,
                                               "noise_seed": 1}},
    "eq26, true 19 ms, start 15 ms": {"case": "eq26", "relay": {"dead_time": 0.019},
                                      "params": {"assumed_dead_time": 0.015}},
    "eq26, uniform 10-20 ms + 5 % loss, not told": {"case": "eq26", "relay": JITTER},
}
