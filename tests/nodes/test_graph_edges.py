"""The mission's edges through the launcher (`ros-fdsmc run`): every scenario option in the
multi-process graph bit for bit, and SIGINT mid-run.

References: ``ros_fdsmc.sim.simulate`` of the same scenario (the graph calls the same cores on
the same floats in the same order, ``docs/graph.md``: max |θ_graph − θ_ref| == 0.0).
"""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ros_fdsmc.bag import info
from ros_fdsmc.sim import build_scenario, simulate

pytestmark = pytest.mark.graph

#: Short runs keep CI time in check (each run: ~2–5 s of start-up, 0.3 s simulated).
DURATION = 0.3
CONTROLLERS = ("fdsmc", "paper", "pd", "smc", "smc-bl", "dsmc")


def _run_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", *args]


def _reference(scenario: str, controller: str, placement: str, L: float | None):
    return simulate(build_scenario(scenario, duration=DURATION, L=L,
                                   controller={"type": controller,
                                               "delay_placement": placement}))


#: pd and paper do not hold the 60 % uncertain slave: its state is non-finite after ~0.22 s,
#: the nodes reject it and the graph stalls (the reference has NaN there), so they run on the
#: nominal slave; every other controller on the uncertain one.
UNSTABLE_ON_UNCERTAIN = ("pd", "paper")
CASES = [("sync-nominal" if c in UNSTABLE_ON_UNCERTAIN else "sync-uncertain", c,
          "through-relay", None) for c in CONTROLLERS] + [
    ("sync-uncertain", "fdsmc", "at-actuator", None),
    ("sync-nominal", "smc", "at-actuator", None),
    ("chaos", "pd", "through-relay", None),
    ("chaos", "pd", "through-relay", 0.005),
    ("sync-nominal", "pd", "through-relay", 0.010),
]


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "controller", "placement", "L"), CASES)
def test_multiprocess_graph_equals_reference(tmp_path, domain_id, scenario, controller,
                                             placement, L):
    """Every column of ``run --out`` equals the reference's, bit for bit (== 0.0), for every
    controller (sync-uncertain, or sync-nominal for the two that diverge on it), at-actuator,
    chaos (default and given L) and a master dead time given by --L (the last three caught
    the launcher's relay_master ``dead_time`` override losing to the parameter file's node
    block)."""
    out = tmp_path / "graph.npz"
    extra = [] if L is None else ["--L", repr(L)]
    proc = subprocess.run(
        _run_cmd("--scenario", scenario, "--controller", controller, "--delay-placement",
                 placement, "--duration", str(DURATION), "--out", str(out), "--domain-id",
                 str(domain_id), "--no-bag", *extra),
        capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    ref = _reference(scenario, controller, placement, L)
    cols = ref.columns()
    with np.load(out) as z:
        assert set(cols) <= set(z.files)
        worst = max(float(np.abs(z[c] - cols[c]).max()) for c in cols)
        moved = float(np.abs(z["master_theta1"]).max())
    assert worst == 0.0
    assert moved > 0.01  # the arm moved: the comparison is not vacuous
    assert "0 rejected" in proc.stdout


def _wait_progress(logs, at_least: int, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        p = logs / "progress"
        try:
            if p.is_file() and int(p.read_text() or 0) >= at_least:
                return
        except ValueError:  # caught mid-write
            pass
        assert time.monotonic() < deadline, "the graph never got going"
        time.sleep(0.05)  # polling period under a deadline


def test_sigint_mid_run_closes_a_consistent_bag(tmp_path, domain_id):
    """SIGINT (Ctrl-C) to the launcher while the graph steps: the launcher exits non-zero,
    the recorder closes the bag (metadata.yaml, not recovered), `ros-fdsmc bag info` reads
    it without recovery, and what it holds is a prefix of the run: on every stream topic the
    stamps are 0, h, 2h, … without a gap, and /master/joint_states and /slave/joint_states,
    decoded by rosbags' AnyReader (not the project's reader), equal the reference's first
    samples bit for bit."""
    from rosbags.highlevel import AnyReader

    logs, bag = tmp_path / "logs", tmp_path / "bag"
    proc = subprocess.Popen(_run_cmd("--duration", "60", "--controller", "pd", "--log-dir",
                                     str(logs), "--domain-id", str(domain_id),
                                     "--bag", str(bag)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)
    try:
        _wait_progress(logs, 300, 90)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert proc.returncode != 0, err
    summary = info(bag)
    assert not summary.recovered and not summary.warnings
    assert (bag / "metadata.yaml").is_file()
    cli = subprocess.run([sys.executable, "-m", "ros_fdsmc", "bag", "info", str(bag)],
                         capture_output=True, text=True, timeout=60)
    assert cli.returncode == 0, cli.stderr
    assert "Recovered:         no" in cli.stdout

    h_ns = 1_000_000
    rows: dict[str, list] = {}
    stamps: dict[str, list[int]] = {}
    with AnyReader([bag]) as reader:
        for conn, stamp, raw in reader.messages():
            stamps.setdefault(conn.topic, []).append(stamp)
            if conn.topic.endswith("joint_states"):
                rows.setdefault(conn.topic, []).append(
                    (stamp, reader.deserialize(raw, conn.msgtype)))
    for topic, got in stamps.items():
        if topic not in ("/clock", "/run_config"):
            assert got == [k * h_ns for k in range(len(got))], topic
    n = min(len(v) for v in rows.values())
    assert n > 100, {k: len(v) for k, v in rows.items()}  # a real prefix, past start-up
    ref = simulate(build_scenario("sync-nominal", duration=(n + 1) * 1e-3,
                                  controller={"type": "pd", "delay_placement": "through-relay"}))
    for robot in ("master", "slave"):
        got = rows[f"/{robot}/joint_states"]
        theta = np.array([m.position for _, m in got[:n]])
        dtheta = np.array([m.velocity for _, m in got[:n]])
        trace = getattr(ref, robot)
        assert np.array_equal(theta, trace.theta[:n]), robot
        assert np.array_equal(dtheta, trace.dtheta[:n]), robot
    config = summary.run_config
    assert json.loads(json.dumps(config))["scenario"] == "sync-nominal"
