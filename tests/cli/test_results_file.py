"""README's results tables and ``docs/results.json``: one number per claim.

The committed results file is what ``ros-fdsmc reproduce`` writes (``results.json``); README's
"Results" tables must be exactly what that file renders, and every entry's command must print
the numbers stored for it.
"""

import contextlib
import io
import json
import math
from pathlib import Path

import pytest

from ros_fdsmc.analysis.results_file import load_results, spec_of
from ros_fdsmc.analysis.results_tables import (
    BEGIN,
    END,
    all_specs,
    controller_doc_table,
    readme_tables,
)

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results.json"
ENTRIES = load_results(RESULTS)


def test_readme_tables_are_rendered_from_the_results_file():
    """Reference: ``docs/results.json``. README holds, between its markers, exactly the
    tables :func:`readme_tables` renders from the file (no hand-typed number)."""
    readme = (ROOT / "README.md").read_text()
    assert readme.count(BEGIN) == 1 and readme.count(END) == 1
    block = readme[readme.index(BEGIN):readme.index(END) + len(END)]
    assert block == readme_tables(ENTRIES)


def test_controller_doc_table_is_rendered_from_the_results_file():
    """Reference: ``docs/results.json``. docs/controller.md's comparison table (controller ×
    placement × scenario) is exactly what the file's comparison entries render."""
    doc = (ROOT / "docs" / "controller.md").read_text()
    assert doc.count(BEGIN) == 1 and doc.count(END) == 1
    assert doc[doc.index(BEGIN):doc.index(END) + len(END)] == controller_doc_table(ENTRIES)


def test_controller_doc_adaptive_rows_agree_with_the_results_file():
    """Reference: ``docs/results.json``'s headline entries. docs/controller.md's adaptive
    table (written by the adaptive section of ``reproduce``) quotes the nominal and Eq. 26
    afdsmc runs and fdsmc's TV beside them at 3 significant digits: they must be the file's
    numbers to that precision (rtol 5e-3)."""
    doc = (ROOT / "docs" / "controller.md").read_text().splitlines()
    rows = {"| nominal slave |": ("afdsmc/sync-nominal", "fdsmc/sync-nominal"),
            "| Eq. 26 slave |": ("afdsmc/sync-uncertain", "fdsmc/sync-uncertain")}
    for head, (ad, fd) in rows.items():
        cells = [c.strip() for c in next(ln for ln in doc if ln.startswith(head)).split("|")]
        a, f = ENTRIES[f"headline/{ad}"]["metrics"], ENTRIES[f"headline/{fd}"]["metrics"]
        assert math.isclose(float(cells[2]), a["rmse"]["5-20"]["link2"], rel_tol=5e-3), head
        tv_a, tv_f = cells[5].replace(")", "").split(" (fdsmc ")
        assert math.isclose(float(tv_a), a["chattering"]["tv_per_s"], rel_tol=5e-3), head
        assert math.isclose(float(tv_f), f["chattering"]["tv_per_s"], rel_tol=5e-3), head


def test_results_file_has_every_spec_with_its_command():
    """The file's entries are the specs of the headline table and the ablation, each with the
    command its spec spells (so a README reader runs what the file ran)."""
    want = {k: s for k, s, _ in all_specs()}
    assert set(ENTRIES) == set(want)
    for k, e in ENTRIES.items():
        assert spec_of(e) == want[k], k
        assert e["command"] == want[k].command(), k


def _close(a, b):
    if a is None or b is None:
        return a is b
    return math.isclose(a, b, rel_tol=1e-10, abs_tol=0.0)


#: One key per distinct command (a command shared by several entries runs once; the file
#: must then hold the same metrics under each: checked below).
UNIQUE = sorted({e["command"]: k for k, e in sorted(ENTRIES.items(), reverse=True)}.values())


def test_a_shared_command_has_one_set_of_metrics():
    """Entries with the same command hold the same metrics (the runs are deterministic)."""
    by_cmd: dict = {}
    for e in ENTRIES.values():
        by_cmd.setdefault(e["command"], []).append(e["metrics"])
    for cmd, ms in by_cmd.items():
        assert all(m == ms[0] for m in ms), cmd


@pytest.mark.slow
@pytest.mark.parametrize("key", UNIQUE)
def test_each_command_prints_its_entry(key, monkeypatch):
    """Reference: the entry stored in ``docs/results.json``. The command runs in-process from
    the repository root (its ``--params`` paths are relative to it) and must print the same
    RMSEs (both windows, both links), TV and diverged flag. The simulation is deterministic,
    so the numbers are expected bit for bit; rtol 1e-10 leaves room only for a different
    libm, far below any change of the law (a changed gain moves them by > 1e-3)."""
    from ros_fdsmc.cli import main

    e = ENTRIES[key]
    monkeypatch.chdir(ROOT)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(spec_of(e).argv() + ["--quiet"]) == 0
    got = json.loads(buf.getvalue())
    want = e["metrics"]
    assert got["diverged"] == want["diverged"], key
    for w, links in want["rmse"].items():
        for link, v in links.items():
            assert _close(got["rmse"][w][link], v), (key, w, link)
    assert _close(got["chattering"]["tv_per_s"], want["chattering"]["tv_per_s"]), key


@pytest.mark.slow
def test_reproduce_results_stage_writes_the_committed_numbers(tmp_path, monkeypatch):
    """Reference: ``docs/results.json``. ``reproduce``'s results stage (here on two of its
    specs: the paper's literal law at the actuator and fdsmc on the Eq. 26 slave) writes
    ``results.json`` and ``ablation.md``, puts the ablation first in the report, and its
    entries equal the committed ones exactly (same runs, deterministic)."""
    from ros_fdsmc.analysis import results_tables
    from ros_fdsmc.analysis.paper_report import ReportContext
    from ros_fdsmc.cli import reproduce_results as reproduce

    keys = ("ablation/1-paper-literal/sync-nominal/at-actuator",
            "headline/fdsmc/sync-uncertain")
    subset = [t for t in results_tables.all_specs() if t[0] in keys]
    monkeypatch.setattr(results_tables, "all_specs", lambda demo=False: subset)
    ctx = ReportContext(out=tmp_path, demo=False, log=lambda line: None)
    ctx.sections.append(("earlier section", "text"))
    reproduce.results_and_ablation(ctx)
    written = load_results(tmp_path / "results.json")
    assert set(written) == set(keys)
    for k in keys:
        assert written[k] == ENTRIES[k], k
    assert ctx.sections[0][0].startswith("From the paper's law to `fdsmc`")
    assert "0.306 / 2.96" in (tmp_path / "ablation.md").read_text()


def test_demo_shows_the_committed_ablation_and_checks_it(tmp_path):
    """``--demo`` runs no results run: it shows the committed file's ablation (said so) and
    compares the file's fdsmc RMSEs with the demo's own graph runs (here: the file's own
    values for nominal, a perturbed one for Eq. 26, which must be reported DIFFERENT)."""
    import copy

    from ros_fdsmc.analysis.paper_report import ReportContext
    from ros_fdsmc.cli import reproduce_results

    lines: list[str] = []
    ctx = ReportContext(out=tmp_path, demo=True, log=lines.append)
    ctx.summary["sync-nominal"] = {"rmse": ENTRIES["headline/fdsmc/sync-nominal"]["metrics"]
                                   ["rmse"]}
    off = copy.deepcopy(ENTRIES["headline/fdsmc/sync-uncertain"]["metrics"]["rmse"])
    off["5-20"]["link2"] *= 1 + 1e-12
    ctx.summary["sync-uncertain"] = {"rmse": off}
    reproduce_results.results_start(ctx)
    assert "results_runs" not in ctx.shared
    reproduce_results.results_and_ablation(ctx)
    title, text = ctx.sections[0]
    assert "from docs/results.json" in title and "0.306 / 2.96" in text
    assert "sync-nominal: equal; sync-uncertain: DIFFERENT" in text
    assert not (tmp_path / "results.json").exists()
