"""``ros-fdsmc reproduce`` is a list of section functions adding to one ReportContext."""

import argparse
import json

from ros_fdsmc.analysis.paper_report import ReportContext
from ros_fdsmc.cli import reproduce


def test_sections_are_functions_of_the_context_in_report_order():
    """The shipped list: the paper's steps in the order the report has always had them, with
    the later features' sections (continuous loop, delay robustness, adaptive FDSMC, atlas)
    inserted where they belong."""
    names = [f.__name__ for f in reproduce.SECTIONS]
    assert names == ["chaos_one_robot", "chaos_bifurcation", "chaos_benettin",
                     "chaos_continuous", "results_start", "master_slave", "results_and_ablation",
                     "controller_comparison",
                     "delay_robustness", "adaptive_fdsmc", "robustness_atlas", "title_maps",
                     "chaos_summary"]


def test_an_appended_section_lands_in_report_and_metrics(tmp_path, monkeypatch):
    """A feature's section (here the only one) writes into summary, ours, sections and
    figures; run() renders exactly those into report.md and metrics.json."""
    seen: list[ReportContext] = []

    def extra(ctx: ReportContext) -> None:
        seen.append(ctx)
        ctx.summary["extra"] = {"value": 1.5}
        ctx.ours["rmse_nominal"] = "1.23e-4 rad (test)"
        ctx.sections.append(("Extra section", "body text"))
        ctx.figures.append(("extra figure", "extra.png"))

    monkeypatch.setattr(reproduce, "SECTIONS", [extra])
    args = argparse.Namespace(out=str(tmp_path), demo=True, no_graph=True)
    assert reproduce.run(args) == 0
    assert len(seen) == 1 and seen[0].demo and not seen[0].use_graph
    report = (tmp_path / "report.md").read_text()
    assert "## Extra section\n\nbody text" in report
    assert "![extra figure](extra.png)" in report
    assert "| 1.23e-4 rad (test) |" in report
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["extra"] == {"value": 1.5} and metrics["demo"] is True
