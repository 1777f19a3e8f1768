"""The multi-process graph through the launcher: exactness, failures, shutdown.

The failure and shutdown tests record (``--bag``): the recorder is one more process and its
bag must be closed properly (``metadata.yaml`` written, nothing to recover) however the run
ends. The recording itself is tested in ``test_run_bag.py``.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ros_fdsmc.bag.reader import info
from ros_fdsmc.sim import build_scenario, simulate

pytestmark = pytest.mark.graph


def _run_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", *args]


def _wait_for(cond, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while True:
        value = cond()
        if value:
            return value
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)  # polling period under a deadline


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is not alive
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_launcher_run_equals_reference(tmp_path, domain_id):
    """Reference: `simulate` of the same scenario. Seven processes, 2 s at h = 1 ms: every
    column of --out equals the reference's bit for bit (was <= 1e-12, measured 0.0)."""
    out = tmp_path / "graph.npz"
    proc = subprocess.run(_run_cmd("--duration", "2", "--controller", "pd", "--out", str(out),
                                   "--domain-id", str(domain_id), "--no-bag"),
                          capture_output=True, text=True, timeout=90, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    ref = simulate(build_scenario("sync-nominal", duration=2.0,
                                  controller={"type": "pd", "delay_placement": "through-relay"}))
    cols = ref.columns()
    with np.load(out) as z:
        assert set(cols) <= set(z.files)
        worst = max(float(np.abs(z[c] - cols[c]).max()) for c in cols)
    assert worst == 0.0
    assert "0 rejected" in proc.stdout
    assert not (tmp_path / "bags").exists()  # --no-bag: no recorder, no bag


def test_killed_node_stops_the_graph(tmp_path, domain_id):
    """SIGKILL the slave simulator mid-run: the launcher stops every other node (the
    recorder too, which closes its bag) and exits non-zero naming `slave`."""
    logs, bag = tmp_path / "logs", tmp_path / "bag"
    proc = subprocess.Popen(_run_cmd("--duration", "60", "--controller", "pd", "--log-dir",
                                     str(logs), "--domain-id", str(domain_id),
                                     "--bag", str(bag)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pids = _wait_for(lambda: (logs / "pids.json").is_file()
                         and json.loads((logs / "pids.json").read_text()), 30, "pids.json")
        _wait_for(lambda: (logs / "progress").is_file()
                  and int((logs / "progress").read_text() or 0) > 50, 60, "the graph to step")
        os.kill(pids["slave"], signal.SIGKILL)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode not in (0, None)
    assert "'slave'" in err and "signal 9" in err
    _wait_for(lambda: not any(_alive(p) for p in pids.values()), 10, "every node to exit")
    assert "recorder" in pids
    summary = info(bag)
    assert not summary.recovered and summary.message_count > 50


@pytest.mark.parametrize("extra", [(), ("--recorder-in-container",)],
                         ids=["own-process", "in-container"])
def test_sigterm_stops_all_nodes_within_5_s(tmp_path, domain_id, extra):
    """SIGTERM to the launcher: every node, the recorder included, is gone within 5 s, and
    the bag is closed properly, by the recorder's own process or (``--recorder-in-container``)
    by the graph's container.

    The 5 s are measured from the moment the signal is sent (``t0`` is taken right before
    ``send_signal``), not from the start of the run, so a slow start-up on a loaded machine does
    not count against the promise. The launcher SIGINTs every node at once and SIGKILLs one
    not gone after its grace of 3 s (``STOP_GRACE_S``), so 5 s is that grace plus 2 s for
    scheduling on a busy 2-core machine."""
    logs, bag = tmp_path / "logs", tmp_path / "bag"
    proc = subprocess.Popen(_run_cmd("--duration", "60", "--controller", "pd", "--log-dir",
                                     str(logs), "--domain-id", str(domain_id),
                                     "--bag", str(bag), *extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pids = _wait_for(lambda: (logs / "pids.json").is_file()
                         and json.loads((logs / "pids.json").read_text()), 30, "pids.json")
        _wait_for(lambda: (logs / "progress").is_file(), 60, "the graph to start")
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
        _wait_for(lambda: not any(_alive(p) for p in pids.values()),
                  5.0 - (time.monotonic() - t0), "every node to exit")
        assert time.monotonic() - t0 < 5.0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert "recorder" in pids
    assert not info(bag).recovered


def test_domain_id_out_of_range(tmp_path):
    """--domain-id outside 0..101: exit 2 with one line naming the option (run in tmp_path, so
    nothing it might create lands in the working directory)."""
    proc = subprocess.run(_run_cmd("--domain-id", "150", "--duration", "0.1"),
                          capture_output=True, text=True, timeout=30, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--domain-id" in lines[0] and "[0, 101]" in lines[0]
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(("ros_args", "needle"), [
    (["-r", "__node:=relay_master", "-p", "window:=0"], "`window`"),
    (["-r", "__node:=master", "-p", "duration:=0.0015"], "`duration`"),
])
def test_invalid_parameter_exits_nonzero(domain_id, ros_args, needle):
    """A node refuses an invalid parameter at start-up: non-zero exit, one line naming it."""
    module = "relay" if "relay" in ros_args[1] else "robot_sim"
    proc = subprocess.run([sys.executable, "-m", f"ros_fdsmc.nodes.{module}", "--ros-args",
                           *ros_args], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("invalid parameter: ") and needle in lines[0]
    assert "must be a whole number >= 1" in lines[0]  # the allowed range


def test_invalid_file_parameter_names_it(tmp_path, domain_id):
    """A negative link length in a user parameter file: the simulator exits 2 naming `l1`."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("slave:\n  ros__parameters:\n    l1: -0.1\n")
    proc = subprocess.run([sys.executable, "-m", "ros_fdsmc.nodes.robot_sim", "--ros-args",
                           "-r", "__node:=slave", "-p", f"param_files:=['{bad}']"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("invalid parameter: ") and "`l1`" in lines[0]
    assert "-0.1" in lines[0]
