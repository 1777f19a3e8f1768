"""The reproduction report says which estimator made each exponent, and one thing about 0.041."""

from ros_fdsmc.analysis.paper_report import WHY, WHY_ROSENSTEIN, comparison_table, estimator_label


def test_estimator_label_names_method_and_run_length():
    """Reference: the record ``max_lyapunov_delay(...).to_dict()`` writes (settings keys)."""
    twin = {"duration": 60.0, "transient": 20.0, "seeds": 2, "d0": 1e-8}
    assert estimator_label(twin) == "twin Benettin (d0 = 1e-08), 60 s after a 20 s transient, " \
                                    "2 seeds"
    tangent = {"method": "tangent", "duration": 200.0, "transient": 20.0, "seeds": 4,
               "blocks": 5}
    assert estimator_label(tangent) == ("tangent Benettin, 200 s after a 20 s transient, "
                                        "4 seeds × 5 blocks")


def test_rosenstein_value_never_sits_under_benettin_text():
    """A run report's chaotic row computed by Rosenstein's method gets the Rosenstein
    reason; a Benettin value keeps the Benettin one. Both state the 0.041 the same way."""
    ros = comparison_table({"lyapunov_chaotic": "0.3786 1/s (Rosenstein on θ2, data-based)"})
    ben = comparison_table({"lyapunov_chaotic": "0.7 ± 0.1 1/s (tangent Benettin, 200 s)"})
    assert WHY_ROSENSTEIN in ros and WHY["lyapunov_chaotic"] not in ros
    assert WHY["lyapunov_chaotic"] in ben and WHY_ROSENSTEIN not in ben
    for text in (WHY_ROSENSTEIN, WHY["lyapunov_chaotic"]):
        assert "per-sample value at Δt = 0.05 s is λ·0.05" in text
        assert "matches a per-sample" not in text
