"""``reproduce`` prints a progress line with an ETA before every stage."""

from ros_fdsmc.analysis.paper_report import ReportContext
from ros_fdsmc.cli import reproduce_progress


def test_every_stage_logs_start_with_eta_and_its_wall_time(tmp_path):
    """Two stand-in stages: each gets a ``[i/n] name: start; ... ETA`` line and a ``done``
    line, and its wall time lands in ``summary['stage_wall_s']``; the ETA before the first
    stage is the typical time of all stages (:data:`reproduce_progress.TYPICAL_DEMO_S`)."""
    lines: list[str] = []
    ctx = ReportContext(out=tmp_path, demo=True, log=lines.append)

    def master_slave(c):
        pass

    def adaptive_fdsmc(c):
        pass

    reproduce_progress.run_sections(ctx, [master_slave, adaptive_fdsmc])
    starts = [ln for ln in lines if ": start;" in ln]
    assert [ln.split(":")[0] for ln in starts] == ["[1/2] master_slave", "[2/2] adaptive_fdsmc"]
    typ = reproduce_progress.TYPICAL_DEMO_S
    typical = typ["master_slave"] + typ["adaptive_fdsmc"]
    assert f"ETA of the whole run ≈ {typical:.0f} s more" in starts[0]
    assert sum("done in" in ln for ln in lines) == 2
    assert set(ctx.summary["stage_wall_s"]) == {"master_slave", "adaptive_fdsmc"}


def test_stage_progress_callback_reports_eta():
    """``eta(ctx, label)`` prints ``label i/n`` with the remaining time at the end."""
    lines: list[str] = []
    ctx = ReportContext(out=".", demo=True, log=lines.append)
    cb = reproduce_progress.eta(ctx, "results: run")
    for i in range(1, 4):
        cb(i, 3)
    assert lines and lines[-1].startswith("results: run 3/3") and "ETA" in lines[-1]
