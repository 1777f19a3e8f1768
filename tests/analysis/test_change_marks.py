"""Live gain changes on the figures: one mark per sample, at t_k, labelled with its changes."""

from ros_fdsmc.analysis.run_figures import change_marks
from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.sim.schedule import Change, Schedule


def test_marks_group_changes_by_sample(tmp_path):
    """Reference: the schedule itself (k h with h = 1 ms); the figure is written with them."""
    from ros_fdsmc.analysis import figures as fig

    sc = build_scenario("sync-nominal", duration=0.4,
                        controller={"type": "fdsmc", "delay_placement": "through-relay"})
    res = simulate(sc, schedule=Schedule((Change(100, "lam", 0.5), Change(100, "K_p", 20.0),
                                          Change(300, "phi", 0.02))))
    marks = change_marks(res)
    assert marks == [(100 * 0.001, "lam=0.5, K_p=20"), (300 * 0.001, "phi=0.02")]
    assert fig.tracking_error(res.t, res.error[:, 1], tmp_path / "e.png",
                              marks=marks).stat().st_size > 0
