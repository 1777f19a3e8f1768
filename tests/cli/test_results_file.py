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
from ros_fdsmc.analysis.results_tables import BEGIN, END, all_specs, readme_tables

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


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(ENTRIES))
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
