"""``ros-fdsmc bench --json`` prints exactly one JSON object (figures are not asserted here:
speed targets live in the bench, not in tests)."""

import json
import subprocess
import sys


def test_bench_json_is_one_object_with_the_asked_keys():
    """--only two cheap figures: stdout parses as one JSON object holding both, > 0."""
    r = subprocess.run([sys.executable, "-m", "ros_fdsmc", "bench", "--json", "--repeats", "1",
                        "--only", "reference_steps_per_s", "fdsmc_run_20s_s"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["reference_steps_per_s"] > 0 and out["fdsmc_run_20s_s"] > 0


def test_bench_lists_every_documented_key():
    """Every speed figure listed below is collected by the bench."""
    from ros_fdsmc.cli.bench import collect

    keys = set(collect())
    for k in ("reference_steps_per_s", "batch_robot_steps_per_s", "fractional_update_us_1e3",
              "fractional_update_us_1e6", "fdsmc_run_20s_s", "graph_rtf", "graph_msgs_per_s",
              "record_msgs_per_s", "play_msgs_per_s", "analyze_100s_bag_s",
              "rosenstein_1e5_s", "bifurcation_200x100s_s", "graph_rtf_two_hosts",
              "soak_rss_growth_mb", "lyapunov_tangent_200s_s", "simulate_rss_mb_per_sim_s",
              "afdsmc_batch_steps_per_s", "afdsmc_loop_steps_per_s",
              "wallclock_jitter_p99_us", "wallclock_miss_fraction"):
        assert k in keys, k


def test_unknown_figure_is_a_one_line_error():
    """--only with an unknown key: exit 2, one line listing the known figures."""
    r = subprocess.run([sys.executable, "-m", "ros_fdsmc", "bench", "--only", "nope"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_failed_figure_is_null_and_the_rest_is_printed(monkeypatch, capsys):
    """A figure that raises is reported as null with its error; the other figures are kept;
    exit 0 by default and 1 with --strict."""
    import argparse

    from ros_fdsmc.cli import bench

    def boom(repeats):
        raise TimeoutError("recorder reports 5739 of 6000 messages")

    monkeypatch.setattr(bench, "collect", lambda: {"ok": lambda r: 2.5, "bad": boom})
    for strict, rc in ((False, 0), (True, 1)):
        ns = argparse.Namespace(only=None, repeats=1, json=True, strict=strict)
        assert bench.run(ns) == rc
        out = json.loads(capsys.readouterr().out)
        assert out["ok"] == 2.5 and out["bad"] is None
        assert out["errors"] == {"bad": "TimeoutError: recorder reports 5739 of 6000 messages"}
