"""Loading a bag in the graph's message layout gives back the run sample for sample."""

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from ros_fdsmc.analysis.run_data import load_run
from ros_fdsmc.bag import BagWriter
from ros_fdsmc.errors import DataError
from ros_fdsmc.sim import build_scenario, simulate
from ros_fdsmc.sim.controllers import controller_config

TS = get_typestore(Stores.ROS2_JAZZY)
JS, FMA = "sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray"


def _js(ns, theta, dtheta):
    T = TS.types
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    msg = T[JS](header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
                name=["joint1", "joint2"], position=theta.copy(), velocity=dtheta.copy(),
                effort=np.zeros(2))
    return TS.serialize_cdr(msg, JS)


def _fma(label, values):
    T = TS.types
    dim = T["std_msgs/msg/MultiArrayDimension"](label=label, size=len(values),
                                                stride=len(values))
    msg = T[FMA](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0),
                 data=np.asarray(values, dtype=float))
    return TS.serialize_cdr(msg, FMA)


def write_run_bag(path, res, robots=("master", "slave")):
    """A bag in the graph's layout (docs/graph.md), written from a reference run."""
    with BagWriter(path) as w:
        h = {}
        for r in robots:
            h[r] = (w.add_topic(f"/{r}/joint_states", JS, qos="default"),
                    w.add_topic(f"/{r}/tau_cmd", FMA, qos="default"),
                    w.add_topic(f"/{r}/tau_applied", FMA, qos="default"))
        dg = w.add_topic("/controller/diagnostics", FMA, qos="default")
        labels = "k," + ",".join(res.diagnostic_labels)
        for k in range(len(res.t)):
            ns = k * 1_000_000
            for r in robots:
                tr = getattr(res, r)
                w.write(h[r][0], ns, _js(ns, tr.theta[k], tr.dtheta[k]))
                w.write(h[r][1], ns, _fma("k,tau1,tau2", [k, *tr.tau_cmd[k]]))
                w.write(h[r][2], ns, _fma("k,tau1,tau2", [k, *tr.tau_app[k]]))
            w.write(dg, ns, _fma(labels, [k, *res.diagnostics[k]]))


def test_bag_round_trip_is_exact(tmp_path):
    """Every sample is placed by its index k: the loaded arrays equal the run's bit for bit."""
    res = simulate(build_scenario("sync-nominal", duration=0.3,
                                  controller=controller_config("fdsmc")))
    write_run_bag(tmp_path / "bag", res)
    for workers in (1, 2):
        got = load_run(tmp_path / "bag", workers=workers)
        np.testing.assert_array_equal(got.t, res.t)
        for r in ("master", "slave"):
            for f in ("theta", "dtheta", "tau_cmd", "tau_app"):
                np.testing.assert_array_equal(getattr(getattr(got, r), f),
                                              getattr(getattr(res, r), f))
        np.testing.assert_array_equal(got.diagnostics, res.diagnostics)
        assert got.diagnostic_labels == res.diagnostic_labels


def test_bag_without_master_states_is_a_clear_error(tmp_path):
    """A bag that is not a master-slave recording: DataError naming the missing topic."""
    with BagWriter(tmp_path / "bag") as w:
        w.write(w.add_topic("/other", FMA, qos="default"), 0, _fma("k", [0.0]))
    with pytest.raises(DataError, match="has no /master/joint_states topic"):
        load_run(tmp_path / "bag")


def test_analyze_command_writes_report(tmp_path):
    """`ros-fdsmc analyze BAG`: metrics.json equal to the reference's metrics, report.md with
    the paper's numbers and ours (the reference's, as printed to 4 digits), every listed
    figure a PNG; a directory that is not a bag exits 2 with one line."""
    import json
    import subprocess
    import sys

    res = simulate(build_scenario("sync-nominal", duration=6.0,
                                  controller=controller_config("fdsmc")))
    write_run_bag(tmp_path / "bag", res)
    r = subprocess.run([sys.executable, "-m", "ros_fdsmc", "analyze", str(tmp_path / "bag")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "bag" / "analysis"
    m = json.loads((out / "metrics.json").read_text())
    ref = simulate(build_scenario("sync-nominal", duration=6.0,
                                  controller=controller_config("fdsmc")))
    from ros_fdsmc.analysis.sync_metrics import sync_metrics

    want = sync_metrics(ref)
    assert m["rmse"] == want["rmse"]
    assert m["chattering"] == want["chattering"]
    assert m["max_abs_error"] == want["max_abs_error"]
    assert m["samples"] == 6001 and m["duration_s"] == 6.0
    report = (out / "report.md").read_text()
    for printed in ("0.041", "0.0032", "7.089e-5", "1.675e-2"):
        assert printed in report
    # the report's numbers are the reference's metrics (4 significant digits), row by row
    for window, links in want["rmse"].items():
        row = f"| {window} | {links['link1']:.4g} | {links['link2']:.4g} |"
        assert row in report, row
    paper_row = next(line for line in report.splitlines() if "nominal slave" in line)
    assert f"{want['rmse']['5-6']['link2']:.4g} rad over 5-6 s" in paper_row
    ch = want["chattering"]
    assert f"total variation {ch['tv_per_s']:.4g} N·m/s, {ch['hf_fraction']:.4g}" in report
    assert "6001 samples" in report
    for fig in m["figures"]:
        assert f"]({fig})" in report
        assert (out / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "tracking_error.png").stat().st_size > 10_000
    (tmp_path / "empty").mkdir()
    r = subprocess.run([sys.executable, "-m", "ros_fdsmc", "analyze", str(tmp_path / "empty")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
