"""From the paper's law to the project's ``fdsmc``, one change at a time.

Each step is a parameter file ``msgs_config/params/ablation/<step>.yaml`` over the ``paper``
preset (``--controller paper``); step ``n`` keeps every change of the steps before it, and
the last step is the ``fdsmc`` preset field for field (``tests/analysis/test_ablation.py``).
Every step runs the nominal and the Eq. 26 slave, with the torque at the actuator (the
paper's assumption: it designs ``tau(t - L)`` directly) and through the slave's 15 ms relay,
20 s each; a row reports the link-2 RMSE over [5, 20] s, the torque's total variation and
whether the run diverged.

What is the same in every row: the master's jerk is the backward difference of its model
acceleration and the slave's acceleration the backward difference of its measured velocity
(``slave_accel='difference'``); the paper leaves both open, and the law has no analytic-jerk
option to ablate. The nominal model is inside the law also for the Eq. 26 slave.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ros_fdsmc.analysis.results_file import RunSpec, fmt3, rmse2, run_entries, tv

#: (step id = file name without .yaml, what the step changes) in order.
STEPS: tuple[tuple[str, str], ...] = (
    ("1-paper-literal", "the paper's law read literally: S = K_p ė + K_d D^λ ė + "
     "K_f D^{λ+1} ė, K_s = 1, K_p = 2, K_d = 10, K_f = 0.1, λ = 0.7, sgn, PD until 0.1 s, "
     "no dead-time compensation"),
    ("2-position-surface", "+ position term: S = K_p e + K_d D^λ ė + K_f D^λ ë"),
    ("3-active-from-0", "+ law active from t = 0 (not PD until 0.1 s)"),
    ("4-loop-gain", "+ K_d 10 → 1: ë-loop gain (K_d/K_f)·L through 15 ms 1.5 → 0.15"),
    ("5-gains", "+ K_p 2 → 30, K_s 1 → 10 (K_p/K_f = 300, K_s/K_f = 100)"),
    ("6-order", "+ λ 0.7 → 0.1"),
    ("7-boundary-layer", "+ sat(S/φ), φ = 0.1, instead of sgn(S)"),
    ("8-predictor", "+ dead-time predictor = `fdsmc`"),
)
#: The paper's link-2 RMSEs (rad), Sec. 5, shown beside the literal row.
PAPER_RMSE = {"sync-nominal": 7.089e-5, "sync-uncertain": 1.675e-2}
SCENARIOS = ("sync-nominal", "sync-uncertain")
PLACEMENTS = ("at-actuator", "through-relay")
#: The row that is the paper's law.
PAPER_STEP = STEPS[0][0]
#: Beside the steps: the ``paper`` preset itself (step 1 with the project's predictor on:
#: what ``--controller paper`` runs through the relay; at the actuator it equals step 1).
PRESET_ROW = ("paper-preset", "`--controller paper` as shipped (step 1 + the predictor)")


def step_file(step: str) -> str:
    """The step's parameter file, relative to the repository."""
    return f"msgs_config/params/ablation/{step}.yaml"


def specs() -> list[tuple[str, RunSpec]]:
    """``(entry key, spec)`` of every run: steps (and the preset row) × scenarios × placements."""
    out = []
    rows = [(s, (step_file(s),)) for s, _ in STEPS] + [(PRESET_ROW[0], ())]
    for step, params in rows:
        for scen in SCENARIOS:
            for pl in PLACEMENTS:
                out.append((key(step, scen, pl), RunSpec(scen, "paper", pl, params)))
    return out


def key(step: str, scenario: str, placement: str) -> str:
    """Entry key in the results file, e.g. ``ablation/6-order/sync-nominal/at-actuator``."""
    return f"ablation/{step}/{scenario}/{placement}"


def ablation_specs() -> list[tuple[str, RunSpec, str]]:
    """``(entry key, spec, what)`` of every run of the ablation (:func:`specs` with labels)."""
    what = dict(STEPS) | {PRESET_ROW[0]: PRESET_ROW[1]}
    return [(k, s, f"ablation {k.split('/')[1]}: {what[k.split('/')[1]]}") for k, s in specs()]


def ablation_entries(workers: int | None = None,
                     progress: Callable[[int, int, RunSpec], None] | None = None
                     ) -> dict[str, dict[str, Any]]:
    """Run every step; return the results-file entries (key -> entry)."""
    return run_entries(ablation_specs(), workers=workers, progress=progress)


def _cell(e: dict[str, Any] | None) -> tuple[str, str]:
    if e is None:
        return "–", "–"
    m = e["metrics"]
    d = bool(m["diverged"])
    return fmt3(rmse2(m), d), ("–" if d else fmt3(tv(m)))


def ablation_markdown(entries: dict[str, dict[str, Any]]) -> str:
    """The ablation as a Markdown table: one row per step, the paper's numbers beside the
    literal row; cells ``RMSE / TV``."""
    head = ["| step | what changes | nominal, at actuator | nominal, through relay | "
            "Eq. 26, at actuator | Eq. 26, through relay | paper (nominal / Eq. 26) |",
            "|---|---|---|---|---|---|---|"]
    lines = []
    for step, what in list(STEPS) + [PRESET_ROW]:
        cells = []
        for scen in SCENARIOS:
            for pl in PLACEMENTS:
                r, t = _cell(entries.get(key(step, scen, pl)))
                cells.append(f"{r} / {t}")
        paper = (f"{PAPER_RMSE['sync-nominal']:g} / {PAPER_RMSE['sync-uncertain']:g}"
                 if step == PAPER_STEP else "")
        lines.append(f"| {step.split('-')[0] if step[0].isdigit() else 'preset'} | {what} | "
                     + " | ".join(cells) + f" | {paper} |")
    note = ("\nCells: link-2 RMSE over [5, 20] s (rad) / total variation of the slave's "
            "applied torque (N·m/s); `diverged`: the error exceeded 10 rad or turned non-finite. "
            "20 s reference runs, h = 1 ms, master L = 5 ms, slave L = 15 ms. Step n keeps "
            "steps 1…n−1; the command of each cell is `ros-fdsmc simulate --scenario "
            "{sync-nominal,sync-uncertain} --controller paper --delay-placement "
            "{at-actuator,through-relay} --params msgs_config/params/ablation/<step>.yaml "
            "--json` (every cell with its command: results.json).\n")
    return "\n".join(head + lines) + "\n" + note
