"""``ros-fdsmc run``'s end-of-run summary, and the bag options ``run`` and ``record`` share.

References: the graph computes what the reference simulation computes, bit for bit, so the
summary's RMSE and torque total variation equal ``simulate --json``'s (equal floats); its
recorded-message count equals what ``bag info`` counts on the data topics (all but the
run configuration's ``/run_config``).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ros_fdsmc.cli import build_parser


def _action(command: str, dest: str):
    sub = next(a for a in build_parser([command])._actions if a.dest == "command")
    return next(a for a in sub.choices[command]._actions if a.dest == dest)


def test_run_and_record_share_the_compression_option():
    """``--compression`` of run and record: the same choices (none, zstd), the same default."""
    run, record = _action("run", "compression"), _action("record", "compression")
    assert tuple(run.choices) == tuple(record.choices) == ("none", "zstd")
    assert run.default == record.default == "none"


def _ros_fdsmc(*words: str, cwd=None):
    out = subprocess.run([sys.executable, "-m", "ros_fdsmc", *words], capture_output=True,
                         text=True, timeout=600, cwd=cwd)
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.mark.graph
@pytest.mark.slow
def test_summary_is_the_reference_metrics(domain_id, tmp_path):
    """A 0.6 s graph run with ``--json``: RMSE per window, torque TV and diverged equal
    ``simulate --json``'s; recorded messages equal the bag's count; the text form names them."""
    bag = tmp_path / "bag"
    got = json.loads(_ros_fdsmc("run", "--duration", "0.6", "--quiet", "--json",
                                "--domain-id", str(domain_id), "--bag", str(bag)))
    ref = json.loads(_ros_fdsmc("simulate", "--duration", "0.6", "--json", "--quiet"))
    assert got["rmse"] == ref["rmse"]
    assert got["torque_tv_per_s"] == ref["chattering"]["tv_per_s"]
    assert got["diverged"] is ref["diverged"] is False
    assert got["link2_rmse_5_end"] is None  # no [5, end] window in 0.6 s
    info = json.loads(_ros_fdsmc("bag", "info", str(bag), "--json"))
    data = {t["name"]: t["count"] for t in info["topics"] if t["name"] != "/run_config"}
    assert (got["recorded_messages"], got["recorded_topics"]) == (sum(data.values()), len(data))
    assert got["bag"] == str(bag) and got["rtf"] > 0

    from ros_fdsmc.cli.run_summary import format_summary

    text = format_summary(got)
    assert f"into {bag}" in text and "diverged: no" in text and "torque TV: " in text
