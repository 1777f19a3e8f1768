"""The graph driven by an external controller process (docs/protocol.md).

``ros-fdsmc run --only clock,master,relay-master,master-pd,slave,relay-slave,recorder`` starts
the graph without its controller; ``launch_scripts/external_pd_controller.py`` (plain rclpy, no
``ros_fdsmc``) is started as a process of its own on the same ROS domain.

References: the reference simulation ``ros_fdsmc.sim.simulate`` with the built-in ``pd``
controller, which the built-in graph equals bit for bit (``tests/nodes``, ``docs/graph.md``).
The example does the built-in PD's arithmetic in the same order on the same doubles, so the
expected difference is exactly 0.0, not merely small: trajectories, commands and applied
torques are compared with ``array_equal``, and the link-2 RMSE with a relative tolerance of
1e-12 (the required figure; it holds with 0 difference too). For the misbehaving controller the
reference is the same simulation, cut where the controller went wrong: every recorded sample
must equal it, every recorded applied torque must be a valid command (or a zero of the dead
time's history), and the two bad commands must be counted as rejected by the slave's relay.
"""

from __future__ import annotations

import fcntl
import os
import re
import signal
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_fdsmc.analysis.metrics import rmse  # noqa: E402
from ros_fdsmc.analysis.run_data import load_run  # noqa: E402
from ros_fdsmc.bag.reader import info, read_messages  # noqa: E402
from ros_fdsmc.sim import build_scenario, simulate  # noqa: E402

pytestmark = [pytest.mark.graph, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "launch_scripts" / "external_pd_controller.py"
MISBEHAVING = Path(__file__).with_name("misbehaving_controller.py")
WITHOUT_CONTROLLER = "clock,master,relay-master,master-pd,slave,relay-slave,recorder"
DURATION = 2.0
PD = {"type": "pd", "delay_placement": "through-relay"}
#: Index of the first bad command of the misbehaving controller.
BAD_AT = 300
#: --stall-timeout of the misbehaving run (s): the launcher's stall clock includes start-up,
#: which takes several seconds on a loaded machine, so it cannot be much shorter.
STALL_S = 15.0


class FreeDomain:
    """A ROS domain id no other ros-fdsmc run holds: the launcher's lock-file convention
    (``<tmp>/ros_fdsmc-domain-<id>.lock``, ``flock``, docs/graph.md), held for the test; the
    launcher, given the id explicitly, runs on it."""

    def __enter__(self) -> int:
        start = int(os.environ.get("ROS_DOMAIN_ID", "5"))
        for i in range(101):
            dom = 1 + (start + 40 + i) % 101
            fh = open(Path(tempfile.gettempdir()) / f"ros_fdsmc-domain-{dom}.lock", "a+")
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            self.fh = fh
            return dom
        raise RuntimeError("no free ROS domain id")

    def __exit__(self, *exc) -> None:
        self.fh.close()


def _env(domain: int) -> dict[str, str]:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(domain), RMW_IMPLEMENTATION="rmw_fastrtps_cpp")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return env


def run_with_external(tmp: Path, scenario: str, node: Path, *extra: str,
                      duration: float = DURATION, stall: float = 60.0,
                      node_args: tuple[str, ...] = ()) -> dict:
    """Start the graph without its controller (CLI) and ``node`` beside it; wait for both."""
    bag, logs = tmp / "bag", tmp / "logs"
    with FreeDomain() as dom:
        env = _env(dom)
        graph = subprocess.Popen(
            [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--scenario", scenario,
             "--controller", "pd", "--duration", str(duration), "--only", WITHOUT_CONTROLLER,
             "--domain-id", str(dom), "--bag", str(bag), "--log-dir", str(logs),
             "--stall-timeout", str(stall), *extra],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp)
        ext = subprocess.Popen(
            [sys.executable, str(node), "--ros-args", "-p", f"duration:={duration}",
             *node_args], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            out, err = graph.communicate(timeout=240)
            if ext.poll() is None and graph.returncode != 0:
                ext.send_signal(signal.SIGINT)  # the graph gave up: stop the external node
            ext_out, _ = ext.communicate(timeout=30)
        finally:
            for p in (graph, ext):
                if p.poll() is None:
                    p.kill()
                    p.wait()
    return {"rc": graph.returncode, "stdout": out, "stderr": err, "ext_rc": ext.returncode,
            "ext_out": ext_out, "bag": bag, "logs": logs}


def stream(bag: Path, topic: str) -> list[tuple[float, ...]]:
    """``data`` of every recorded message of a Float64MultiArray topic, in stamp order."""
    return [tuple(m.data) for _t, _ty, _s, m in read_messages(bag, [topic])]


#: (scenario, slave delay placement, duration s). The PD slave through the 15 ms dead time
#: diverges on the uncertain slave (|theta| ~ 28 rad at 0.2 s, non-finite from sample 231 in
#: the reference simulation; the graph then rejects the NaN and stalls): that case runs only
#: 0.2 s, and the uncertain slave runs 2 s with the torque delay at the actuator (d = 0).
CASES = [("sync-nominal", "through-relay", DURATION), ("sync-uncertain", "through-relay", 0.2),
         ("sync-uncertain", "at-actuator", DURATION)]


@pytest.mark.parametrize(("scenario", "placement", "duration"), CASES)
def test_external_pd_equals_builtin_pd(tmp_path, scenario, placement, duration):
    """The recorded run with the external PD equals ``simulate --controller pd`` bit for bit
    (both robots: theta, dtheta, commanded and applied torques); link-2 RMSE from 0.1 s equal
    to 1e-12 relative; every command recorded once, none rejected; protocol_version 2 stored."""
    run = run_with_external(tmp_path, scenario, EXAMPLE, "--delay-placement", placement,
                            duration=duration)
    assert run["rc"] == 0, run["stderr"]
    assert run["ext_rc"] == 0, run["ext_out"]
    assert " 0 rejected" in run["stdout"] and "(all published)" in run["stdout"]
    pd = {"type": "pd", "delay_placement": placement}
    sc = build_scenario(scenario, duration=duration, controller=pd)
    ref, got = simulate(sc), load_run(run["bag"])
    assert np.array_equal(got.t, ref.t)
    for robot in ("master", "slave"):
        for field in ("theta", "dtheta", "tau_cmd", "tau_app"):
            a, b = getattr(getattr(got, robot), field), getattr(getattr(ref, robot), field)
            assert np.array_equal(a, b), (robot, field, np.nanmax(np.abs(a - b)))
    window = (0.1, duration)
    r_got = float(np.atleast_1d(rmse(got.t, got.error, window))[1])
    r_ref = float(np.atleast_1d(rmse(ref.t, ref.error, window))[1])
    assert r_got == pytest.approx(r_ref, rel=1e-12, abs=0.0)
    print(f"{scenario} {placement}: link-2 RMSE {window} external {r_got!r}, built-in {r_ref!r}, "
          f"max |theta diff| {np.max(np.abs(got.slave.theta - ref.slave.theta))!r}")
    ks = [row[0] for row in stream(run["bag"], "/slave/tau_cmd")]
    assert ks == [float(k) for k in range(sc.n_steps + 1)]
    summary = info(run["bag"])
    assert summary.run_config["protocol_version"] == 2
    assert summary.run_config["scenario"] == scenario


def test_misbehaving_external_node_stalls_the_graph_uncorrupted(tmp_path):
    """An external controller that skips index BAD_AT, then sends a NaN torque for it, then
    goes silent: the slave's relay rejects and counts both (2), the graph waits, and the
    launcher stops it with an error after --stall-timeout. Everything recorded is valid: the
    applied torques are the zeros of the dead time and the valid commands 0..BAD_AT-1, shifted
    by d; the slave's efforts are those applied torques; the recorded samples of both robots
    equal the reference simulation (built-in pd) sample for sample."""
    run = run_with_external(tmp_path, "sync-nominal", MISBEHAVING, stall=STALL_S,
                            node_args=("-p", f"bad_at:={BAD_AT}"))
    assert run["rc"] == 1, run["stdout"] + run["stderr"]
    msg = re.search(r"no progress for (\S+) s \(at sample (\d+) of (\d+)\)", run["stderr"])
    assert msg, run["stderr"]
    sc = build_scenario("sync-nominal", duration=DURATION, controller=PD)
    d = sc.slave.delay_steps
    assert float(msg[1]) == STALL_S and int(msg[2]) <= BAD_AT + d and int(msg[3]) == sc.n_steps
    relay_log = (run["logs"] / "relay_slave.log").read_text()
    assert "rejected messages: {'slave/tau_cmd': 2}" in relay_log, relay_log[-2000:]
    assert f"command of sample {BAD_AT + 1}, expected {BAD_AT}" in relay_log

    with warnings.catch_warnings():  # the recorder may have been killed: a recovered bag
        warnings.simplefilter("ignore")
        cmds = stream(run["bag"], "/slave/tau_cmd")
        applied = stream(run["bag"], "/slave/tau_applied")
        efforts = [(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, tuple(m.effort))
                   for _t, _ty, _s, m in read_messages(run["bag"], ["/slave/joint_states"])]
        got = load_run(run["bag"])
    valid = [c for c in cmds if c[0] < BAD_AT]
    assert [c[0] for c in valid] == [float(k) for k in range(BAD_AT)]
    # the recorder writes only each stream's next sample, and only what the graph's
    # consumers accept (strict stamps, validate): the command that skipped ahead to
    # BAD_AT + 1 and the NaN one for BAD_AT are both dropped and counted, as by the relay
    assert [c for c in cmds if c[0] >= BAD_AT] == []
    assert np.isfinite(np.asarray(valid)).all() and np.isfinite(np.asarray(applied)).all()
    assert [a[0] for a in applied] == [float(k) for k in range(len(applied))]
    assert d <= len(applied) <= BAD_AT + d
    for k, a in enumerate(applied):
        assert a[1:3] == ((0.0, 0.0) if k < d else valid[k - d][1:]), k
    h_ns = round(sc.control_period * 1e9)
    assert [s for s, _ in efforts] == [k * h_ns for k in range(len(efforts))]
    assert len(efforts) <= len(applied) + 1
    for k, (_s, e) in enumerate(efforts[1:]):
        assert e == applied[k][1:3], k
    ref = simulate(sc)
    for robot in ("master", "slave"):
        theta = getattr(got, robot).theta
        seen = np.isfinite(theta).all(axis=1)
        m = int(seen.sum())
        assert seen[:m].all() and m >= (len(efforts) if robot == "slave" else BAD_AT), robot
        assert np.array_equal(theta[:m], getattr(ref, robot).theta[:m]), robot
