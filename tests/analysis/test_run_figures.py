"""The figures of one run say what they show (scenario, controller, placement, L, loop)."""

import pytest

from ros_fdsmc.analysis.run_figures import run_context, run_figures
from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.sim.controllers import controller_config


@pytest.fixture(scope="module")
def sync_run():
    return simulate(build_scenario("sync-uncertain", duration=2.0,
                                   controller=controller_config("fdsmc", "at-actuator")))


def test_context_names_the_run(sync_run):
    """Reference: the scenarios' parameter files (slave L = 15 ms, chaos default 15 ms)."""
    assert run_context(sync_run) == "sync-uncertain, fdsmc at-actuator, slave L = 15 ms"
    chaos = simulate(build_scenario("chaos", duration=0.1, L=0.005))
    assert run_context(chaos) == "chaos, L = 5 ms, digital loop"


def test_sync_run_draws_the_overlay_and_surfaces(sync_run, tmp_path):
    """A master-slave run gets the end-effector overlay (paper Figs. 2a/5a analogue) and the
    two-panel sliding-surface figure; captions keep the paper's figure numbers."""
    figs = dict((name, cap) for cap, name in run_figures(sync_run, tmp_path))
    assert "workspace_overlay.png" in figs and "sliding_surfaces.png" in figs
    assert "Figs. 2a, 5a" in figs["workspace_overlay.png"]
    assert "Figs. 6, 9" in figs["sliding_surfaces.png"]
    for name in figs:
        assert (tmp_path / name).stat().st_size > 5_000, name


def test_poincare_caption_drops_the_transient(sync_run, tmp_path):
    """The section starts after 10 % of the run (at most 20 s), so the start-up point of a
    run from rest is not drawn; the caption says from when."""
    figs = {name: cap for cap, name in run_figures(sync_run, tmp_path)}
    assert "from t = 0.2 s" in figs["master_poincare.png"]
