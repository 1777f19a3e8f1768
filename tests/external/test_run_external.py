"""``ros-fdsmc run --external NODE``: the launcher waits for the user's node, then runs as usual.

References: the reference simulation with the built-in ``pd`` (the example external PD does the
same arithmetic on the same doubles, ``test_external_pd.py``), so the expected trajectory
difference is exactly 0.0 (``array_equal``); the labels are the example node's name and its
declared ``controller_name`` parameter (``external_pd``), read through its parameter service.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from test_external_pd import (  # noqa: E402
    BAD_AT,
    EXAMPLE,
    MISBEHAVING,
    PD,
    STALL_S,
    FreeDomain,
    _env,
)

from ros_fdsmc.analysis.run_data import load_run  # noqa: E402
from ros_fdsmc.bag.reader import info  # noqa: E402
from ros_fdsmc.sim import build_scenario, simulate  # noqa: E402

DURATION = 1.0


def run_external(tmp: Path, node: Path | None, *extra: str, node_args: tuple[str, ...] = (),
                 stall: float = 60.0) -> dict:
    """``ros-fdsmc run --external controller`` and (unless None) ``node`` beside it."""
    bag = tmp / "bag"
    with FreeDomain() as dom:
        env = _env(dom)
        graph = subprocess.Popen(
            [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--controller", "pd",
             "--duration", str(DURATION), "--external", "controller", "--domain-id", str(dom),
             "--bag", str(bag), "--stall-timeout", str(stall), *extra],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp)
        ext = None if node is None else subprocess.Popen(
            [sys.executable, str(node), "--ros-args", "-p", f"duration:={DURATION}",
             *node_args], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            out, err = graph.communicate(timeout=240)
        finally:
            for p in (graph, ext):
                if p is not None and p.poll() is None:
                    p.kill()
                    p.wait()
    return {"rc": graph.returncode, "stdout": out, "stderr": err, "bag": bag}


def test_external_controller_run_equals_simulate_pd(tmp_path):
    """``--external controller`` with the example PD: the recorded run equals ``simulate
    --controller pd`` (max |theta diff| == 0.0), nothing rejected, everything recorded; the
    run config and ``analyze``'s metrics label the controller as external with its
    node name and ``controller_name``."""
    run = run_external(tmp_path, EXAMPLE)
    assert run["rc"] == 0, run["stderr"]
    assert "(external: controller)" in run["stdout"] and " 0 rejected" in run["stdout"]
    assert "(all published)" in run["stdout"]
    ref = simulate(build_scenario("sync-nominal", duration=DURATION, controller=PD))
    got = load_run(run["bag"])
    for robot in ("master", "slave"):
        for field in ("theta", "dtheta", "tau_cmd", "tau_app"):
            a, b = getattr(getattr(got, robot), field), getattr(getattr(ref, robot), field)
            assert np.array_equal(a, b), (robot, field)
    print("max |theta diff|", float(np.max(np.abs(got.slave.theta - ref.slave.theta))))
    cfg = info(run["bag"]).run_config
    label = {"type": "external", "node": "controller", "controller_name": "external_pd",
             "delay_placement": "through-relay"}
    assert cfg["controller"] == label
    assert cfg["external"] == [{"node": "controller", "controller_name": "external_pd"}]
    out = tmp_path / "analysis"
    subprocess.run([sys.executable, "-m", "ros_fdsmc", "analyze", str(run["bag"]), "--out",
                    str(out), "--no-figures"], check=True, env=_env(0), capture_output=True)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["controller"] == label
    assert "external_pd" in (out / "report.md").read_text()


def test_stall_names_the_external_node(tmp_path):
    """The misbehaving controller stops answering after BAD_AT: the launcher stops the run
    after --stall-timeout with an error that names the external node ``controller``."""
    run = run_external(tmp_path, MISBEHAVING, node_args=("-p", f"bad_at:={BAD_AT}"),
                       stall=STALL_S)
    assert run["rc"] == 1, run["stdout"] + run["stderr"]
    line = [x for x in run["stderr"].splitlines() if "no progress" in x]
    assert line and "external node(s) not started here, possibly not answering: " \
        "'controller'" in line[0], run["stderr"]


def test_missing_external_node_is_named(tmp_path):
    """No external node: exit 3 after --peer-timeout with one line naming ``controller`` and
    the domain; nothing else was started (no bag)."""
    run = run_external(tmp_path, None, "--peer-timeout", "4")
    assert run["rc"] == 3, run["stderr"]
    errors = [x for x in run["stderr"].splitlines() if "error:" in x]
    assert len(errors) == 1 and "external node(s) controller never appeared within 4 s" \
        in errors[0], run["stderr"]
    assert not run["bag"].exists()


@pytest.mark.parametrize(("args", "needle"), [
    (["--external", "planner"], "`--external` names unknown node(s) 'planner'"),
    (["--external", "controller", "--only", "clock"], "cannot be combined"),
    (["--scenario", "chaos", "--external", "controller"], "has no node(s) 'controller'"),
])
def test_bad_external_is_a_usage_error(tmp_path, args, needle):
    """Bad ``--external``: one-line error naming the option, exit 2, before anything starts."""
    p = subprocess.run([sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--no-bag", *args],
                       env=_env(0), capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert p.returncode == 2, p.stderr
    assert needle in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
