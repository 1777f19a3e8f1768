"""The ablation from the paper's law to ``fdsmc``: its steps, ends and table."""

from dataclasses import replace

import pytest

from ros_fdsmc.analysis.ablation import (
    PAPER_STEP,
    STEPS,
    ablation_markdown,
    ablation_specs,
    key,
    specs,
)
from ros_fdsmc.analysis.results_file import entry, run_spec
from ros_fdsmc.control.fdsmc import PAPER, PROJECT
from ros_fdsmc.sim.controllers import resolved_config

#: The FDSMCConfig fields each step changes over the one before (the step's text says so).
CHANGED = {"2-position-surface": {"surface"}, "3-active-from-0": {"activation_time"},
           "4-loop-gain": {"K_d"}, "5-gains": {"K_p", "K_s"}, "6-order": {"lam"},
           "7-boundary-layer": {"switch"}, "8-predictor": {"compensation"}}


def _configs(placement="through-relay"):
    by_key = dict(specs())
    return [resolved_config(by_key[key(s, "sync-nominal", placement)].build()) for s, _ in STEPS]


def test_ends_are_the_paper_law_and_the_fdsmc_preset():
    """Reference: the presets of control/fdsmc.py. Step 1 is ``PAPER`` without dead-time
    compensation (the paper has none), the last step is ``PROJECT`` (= ``--controller
    fdsmc``) field for field, for both slaves."""
    for scen in ("sync-nominal", "sync-uncertain"):
        by_key = dict(specs())
        first = resolved_config(by_key[key(STEPS[0][0], scen, "at-actuator")].build())
        last = resolved_config(by_key[key(STEPS[-1][0], scen, "through-relay")].build())
        assert first == replace(PAPER, compensation="none")
        assert last == PROJECT


def test_each_step_changes_only_what_it_says():
    """Consecutive steps differ in exactly the fields their description names (one change
    at a time); reference: :data:`CHANGED`, read from the step files."""
    cfgs = _configs()
    for (step, _), before, after in zip(STEPS[1:], cfgs[:-1], cfgs[1:], strict=True):
        a, b = before.as_dict(), after.as_dict()
        assert {f for f in a if a[f] != b[f]} == CHANGED[step], step


@pytest.mark.slow
def test_ablation_cells_equal_the_presets_runs():
    """Reference: the reference simulation of the presets themselves. The last step through
    the relay is bit for bit ``--controller fdsmc``; the paper preset at the actuator (where
    its predictor has no delay to bridge) is bit for bit step 1."""
    from ros_fdsmc.analysis.results_file import RunSpec

    by_key = dict(specs())
    fd = run_spec(RunSpec("sync-nominal", "fdsmc"))
    assert run_spec(by_key[key(STEPS[-1][0], "sync-nominal", "through-relay")]) == fd
    paper = run_spec(RunSpec("sync-nominal", "paper", "at-actuator"))
    assert run_spec(by_key[key(STEPS[0][0], "sync-nominal", "at-actuator")]) == paper
    # the paper's law at the actuator stays bounded but does not synchronise (0.31 rad)
    assert 0.2 < paper["rmse"]["5-20"]["link2"] < 0.4 and not paper["diverged"]


def test_markdown_puts_the_paper_numbers_beside_the_literal_row():
    """The paper's 7.089e-5 / 1.675e-2 (Sec. 5) appear once, on step 1's row; a diverged
    cell reads 'diverged' and has no TV."""
    fake = {"rmse": {"5-20": {"link1": 1.0, "link2": 2e-3}}, "chattering": {"tv_per_s": 4.0},
            "diverged": False, "diverged_at_s": None}
    bad = {"rmse": {"5-20": {"link1": None, "link2": None}}, "chattering": {"tv_per_s": None},
           "diverged": True, "diverged_at_s": 0.2}
    entries = {k: entry(s, bad if "relay" in k else fake, w) for k, s, w in ablation_specs()}
    md = ablation_markdown(entries)
    rows = [ln for ln in md.splitlines() if ln.startswith("| ")][1:]
    assert len(rows) == len(STEPS) + 1
    assert [r for r in rows if "7.089e-05 / 0.01675" in r] == [rows[0]]
    assert PAPER_STEP == STEPS[0][0]
    assert "| 0.002 / 4 | diverged / – | 0.002 / 4 | diverged / – |" in rows[0]


def test_background_runs_equal_the_pool_runs():
    """Reference: :func:`run_entries` of the same specs. Started in the background and
    collected (pending runs moved to a fresh pool), the entries are the same doubles; a spec
    listed twice runs once and fills both keys."""
    from ros_fdsmc.analysis.results_file import BackgroundRuns, RunSpec, run_entries

    a = RunSpec("sync-nominal", "fdsmc", duration=1.0)
    b = RunSpec("sync-uncertain", "paper", "at-actuator", duration=1.0)
    labelled = [("a", a, "a"), ("b", b, "b"), ("a again", a, "a")]
    bg = BackgroundRuns(labelled, workers=1)
    assert len(bg.specs) == 2
    seen = []
    got = bg.collect(workers=2, progress=lambda i, n, s: seen.append((i, n)))
    assert got == run_entries(labelled, workers=1)
    assert got["a"]["metrics"] == got["a again"]["metrics"]
    assert seen[-1] == (2, 2)
