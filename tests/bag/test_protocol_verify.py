"""``verify`` checks the graph's protocol invariants and names the first violation.

Reference: ``docs/protocol.md`` (one message per index per stream, indices contiguous, stamps
``k h``, ``/slave/tau_applied`` ``[k, tau1, tau2, j]`` equal to command ``j``). The bags are
written with the project's own :class:`~ros_fdsmc.bag.writer.BagWriter` from the reference
simulation of a 50-sample run, which keeps every invariant by construction; then one sample
is duplicated, forged or altered.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ros_fdsmc.bag.typestore import jazzy_typestore
from ros_fdsmc.bag.verify import verify
from ros_fdsmc.bag.writer import BagWriter, write_run_config
from ros_fdsmc.sim import build_scenario, simulate

JS, FMA = "sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray"
H_NS = 1_000_000


def _array(store, values) -> bytes:
    L = store.types["std_msgs/msg/MultiArrayLayout"]
    msg = store.types[FMA](layout=L(dim=[], data_offset=0), data=np.asarray(values, float))
    return store.serialize_cdr(msg, FMA).tobytes()


def _state(store, k, theta, dtheta, effort) -> bytes:
    T, Hd = store.types["builtin_interfaces/msg/Time"], store.types["std_msgs/msg/Header"]
    sec, ns = divmod(k * H_NS, 1_000_000_000)
    msg = store.types[JS](header=Hd(stamp=T(sec=sec, nanosec=ns), frame_id=""),
                          name=["joint1", "joint2"], position=np.asarray(theta, float),
                          velocity=np.asarray(dtheta, float), effort=np.asarray(effort, float))
    return store.serialize_cdr(msg, JS).tobytes()


def graph_rows() -> tuple[dict, dict[str, list[tuple[int, bytes]]]]:
    """Run config and per-topic ``(stamp, raw)`` of a 0.05 s sync-nominal reference run."""
    store = jazzy_typestore()
    sc = build_scenario("sync-nominal", duration=0.05)
    res = simulate(sc)
    d = sc.slave.delay_steps
    rows: dict[str, list[tuple[int, bytes]]] = {}
    for robot in ("master", "slave"):
        r = getattr(res, robot)
        rows[f"/{robot}/joint_states"] = [
            (k * H_NS, _state(store, k, r.theta[k], r.dtheta[k],
                              r.tau_app[k - 1] if k else (0.0, 0.0)))
            for k in range(sc.n_steps + 1)]
        rows[f"/{robot}/tau_cmd"] = [(k * H_NS, _array(store, (k, *r.tau_cmd[k])))
                                     for k in range(sc.n_steps + 1)]
        rows[f"/{robot}/tau_applied"] = [
            (k * H_NS, _array(store, (k, *r.tau_app[k], *([k - d if k >= d else -1]
                                                           if robot == "slave" else []))))
            for k in range(sc.n_steps + 1)]
    config = {**sc.to_dict(), "protocol_version": 2}
    return config, rows


def write(path: Path, config: dict, rows: dict[str, list[tuple[int, bytes]]]) -> Path:
    with BagWriter(path) as w:
        if config is not None:
            write_run_config(w, config)
        handles = {t: w.add_topic(t, JS if t.endswith("joint_states") else FMA) for t in rows}
        merged = sorted((s, i, t, raw) for t, rs in rows.items()
                        for i, (s, raw) in enumerate(rs))
        for stamp, _i, topic, raw in merged:
            w.write(handles[topic], stamp, raw)
    return path


@pytest.fixture(scope="module")
def reference():
    return graph_rows()


def test_reference_run_bag_keeps_the_protocol(reference, tmp_path):
    """The reference run written as a graph bag verifies OK (protocol included)."""
    config, rows = reference
    report = verify(write(tmp_path / "ok", config, rows))
    assert report.ok, report.problems


def test_duplicated_command_is_named(reference, tmp_path):
    """Sample 20 of /slave/tau_cmd recorded twice: verify fails naming the stream, the
    position and the repeated index."""
    config, rows = reference
    rows = {**rows, "/slave/tau_cmd": [*rows["/slave/tau_cmd"][:21],
                                       *rows["/slave/tau_cmd"][20:]]}
    report = verify(write(tmp_path / "dup", config, rows))
    assert not report.ok
    assert any("/slave/tau_cmd message #21 repeats sample 20" in p for p in report.problems), \
        report.problems


def test_forged_future_command_is_named(reference, tmp_path):
    """A well-formed command of sample 40 with other torques, stamped 40 h as well: two
    messages of index 40 on /slave/tau_cmd, the second one is named."""
    config, rows = reference
    store = jazzy_typestore()
    forged = (40 * H_NS, _array(store, (40.0, 1e3, -1e3)))
    cmd = rows["/slave/tau_cmd"]
    rows = {**rows, "/slave/tau_cmd": [*cmd[:41], forged, *cmd[41:]]}
    report = verify(write(tmp_path / "forged", config, rows))
    assert not report.ok
    assert any("/slave/tau_cmd message #41 repeats sample 40" in p for p in report.problems)


def test_applied_torque_not_of_its_command_is_named(reference, tmp_path):
    """/slave/tau_applied sample 30 claims command 15 but carries other torques."""
    config, rows = reference
    store = jazzy_typestore()
    applied = list(rows["/slave/tau_applied"])
    applied[30] = (30 * H_NS, _array(store, (30.0, 1.0, 2.0, 15.0)))
    report = verify(write(tmp_path / "applied", config, {**rows, "/slave/tau_applied": applied}))
    assert not report.ok
    assert any("/slave/tau_applied sample 30 applies (1.0, 2.0) as command 15" in p
               for p in report.problems), report.problems


def test_gap_and_off_grid_stamp_are_named(reference, tmp_path):
    """A missing joint state (sample 10) and a command stamped off the k h grid."""
    config, rows = reference
    js = rows["/master/joint_states"]
    cmd = list(rows["/master/tau_cmd"])
    cmd[5] = (5 * H_NS + 1, cmd[5][1])
    report = verify(write(tmp_path / "gap", config, {**rows, "/master/joint_states":
                                                     [*js[:10], *js[11:]],
                                                     "/master/tau_cmd": cmd}))
    assert not report.ok
    text = "\n".join(report.problems)
    assert "/master/joint_states message #10 is sample 11" in text
    assert "/master/tau_cmd message #5 is sample 5 (bag stamp 5000001 ns)" in text


def test_bag_without_protocol_version_is_not_checked(reference, tmp_path):
    """The same duplicate in a bag that is not a graph bag (no protocol_version): OK."""
    config, rows = reference
    config = {k: v for k, v in config.items() if k != "protocol_version"}
    rows = {**rows, "/slave/tau_cmd": [*rows["/slave/tau_cmd"][:21],
                                       *rows["/slave/tau_cmd"][20:]]}
    assert verify(write(tmp_path / "plain", config, rows)).ok
