"""``reproduce --loop continuous``'s two-loop chaos section, on tiny runs (the section's wiring;
the numbers themselves are pinned in tests/analysis/test_chaos_study.py)."""

import numpy as np
import pytest

from ros_fdsmc.cli import reproduce_chaos as rc


@pytest.mark.slow
def test_section_wiring(tmp_path, monkeypatch):
    """Every table cell is filled from its own run, the 0.041 row quotes the continuous loop's
    L = 15 ms exponent, and the continuous figures are written where the markdown points."""
    tiny = {"dde_step": 1e-3, "traj_T": 2.0, "bif_L": np.array([5e-3, 15e-3]), "bif_T": 2.0,
            "bif_dt": 1e-3,
            "lyap": {"duration": 0.4, "transient": 0.1, "align": 0.1, "seeds": 2, "blocks": 2},
            "sweep": {"duration": 0.2, "transient": 0.1, "align": 0.0, "seeds": 2,
                      "blocks": 1}}
    monkeypatch.setattr(rc, "_settings", lambda demo: tiny)
    monkeypatch.setattr(rc, "SWEEP_H", (1e-3, 0.5e-3))
    logs = []
    cc = rc.chaos_continuous_section(tmp_path, True, logs.append)
    exps = cc["summary"]["exponents"]
    assert set(exps) == {f"{lp}_L{k}ms" for lp in ("continuous", "digital")
                         for k in (5, 10, 15, 20)}
    assert exps["continuous_L15ms"]["loop"] == "continuous"
    assert exps["digital_L15ms"]["loop"] == "digital"
    c15 = exps["continuous_L15ms"]["exponent_per_s"]
    assert f"{c15:+.3f}" in cc["ours"]["lyapunov_chaotic"]
    assert set(cc["summary"]["h_sweep"]) == {f"L{k}ms_h{h}ms" for k in (10, 15)
                                            for h in ("1", "0.5")}
    md = cc["sections"][0][1]
    assert md.count("\n| 1") >= 2 and "+0.540 ± 0.030" in md  # jitcdde's 15 ms quoted
    assert (tmp_path / "bifurcation_continuous.png").read_bytes()[:4] == b"\x89PNG"
    for L in (15, 5):
        assert (tmp_path / f"chaos-continuous-L{L}ms" / "master_workspace.png").exists()
        assert f"chaos-continuous-L{L}ms/master_workspace.png" in md
    assert len(logs) == 2 + 1 + 8 + 4
