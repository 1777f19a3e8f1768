"""``ros-fdsmc run --clock wall``: the graph on the wall clock, and its bag replayed exactly.

References: :func:`ros_fdsmc.sim.wall_replay.replay` (pinned to ``simulate`` by
tests/sim/test_wall_replay.py) re-run from the bag's schedules must give the recorded joint
states bit for bit, whatever the timing was; the schedules of different nodes, taken on one
host's clock, must tell one causal story (a command is received after it was computed, held
at least the configured dead time, applied after it was released); a controller that sleeps
past its period must cost at least the ticks it overslept, as counted misses, not the run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_fdsmc.bag.schedules import read_schedules  # noqa: E402

pytestmark = pytest.mark.graph
ROOT = Path(__file__).resolve().parents[2]
DURATION = 2.0
H_NS = 1_000_000
#: The slave's configured dead time in default.yaml (15 ms), in samples.
D_SLAVE = 15
#: A tick reads its newest input right after its start time is taken (ns).
TAKE_SLACK_NS = 200_000


def _cli(*args: str, cwd: Path, timeout: float = 180) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, "-m", "ros_fdsmc", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd, env=env)


def _wall_run(tmp: Path, domain: int, *extra: str) -> Path:
    bag = tmp / "bag"
    out = _cli("run", "--clock", "wall", "--quiet", "--duration", str(DURATION),
               "--bag", str(bag), "--log-dir", str(tmp / "logs"), "--domain-id", str(domain),
               *extra, cwd=tmp)
    assert out.returncode == 0, out.stderr[-3000:]
    return bag


@pytest.fixture(scope="module")
def wall_bag(tmp_path_factory, module_domain):
    """A 2 s wall-clock run of the default PD slave, recorded."""
    return _wall_run(tmp_path_factory.mktemp("wall"), module_domain, "--controller", "pd")


def _replay(bag: Path) -> dict:
    out = _cli("simulate", "--replay", str(bag), "--json", cwd=bag.parent)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    return json.loads(out.stdout)


def test_replay_reproduces_the_wall_clock_run_bit_for_bit(wall_bag):
    """simulate --replay: both robots' 2001 recorded samples, bit for bit."""
    got = _replay(wall_bag)
    assert got["bit_for_bit"]
    assert got["comparison"]["master"] == {"samples": 2001, "bit_for_bit": True}
    assert got["comparison"]["slave"] == {"samples": 2001, "bit_for_bit": True}


def test_schedules_tell_one_causal_story(wall_bag):
    """Per slave command j applied at sample k: computed (controller tick start) <= received
    by the relay <= released (>= received + 15 ms) <= received by the slave <= the slave's
    tick k start; and every node took each tick 0 .. n once."""
    sched = {node: rows for node, (_cols, rows) in read_schedules(wall_bag).items()}
    n = round(DURATION * 1000)
    for node in ("clock", "master", "slave", "master_pd", "controller"):
        assert np.array_equal(np.sort(sched[node][:, 0]), np.arange(n + 1)), node
    ctrl = sched["controller"][np.argsort(sched["controller"][:, 0])]
    computed = (ctrl[:, 0] + 0.5) * H_NS + ctrl[:, 1]  # tick start, ns after the epoch
    relay = {int(r[0]): r for r in sched["relay_slave"]}  # j -> (j, late, recv, sent)
    slave = sched["slave"]
    used = slave[slave[:, 2] >= 0]
    assert len(used) > n // 2
    for k, late, j, j_recv in used:
        j = int(j)
        _, _, recv, sent = relay[j]
        assert computed[j] <= recv and recv + D_SLAVE * H_NS <= sent, j  # held >= 15 ms
        # taken at the tick's start (its newest input is read a few µs after the start is
        # stamped: TAKE_SLACK_NS)
        assert sent <= j_recv <= k * H_NS + late + TAKE_SLACK_NS, (k, j)


def test_a_late_controller_is_counted_and_the_run_still_replays(tmp_path, domain_id):
    """A controller sleeping 6 ms every 400 steps (4 times in 2 s): the run completes, the
    controller's ticks after each sleep start late (>= 5 misses per sleep: the 6 ms cover at
    least 5 due ticks), and the replay is still bit for bit."""
    module = f"{ROOT / 'tests' / 'nodes' / 'late_controller.py'}:LatePD"
    bag = _wall_run(tmp_path, domain_id, "--controller-module", module)
    sched = {node: rows for node, (_cols, rows) in read_schedules(bag).items()}
    late = sched["controller"][:, 1]
    assert (late >= H_NS).sum() >= 4 * 5
    with np.load(tmp_path / "logs" / "controller.npz") as z:
        assert int(z["misses"]) == int((late >= H_NS).sum())
    assert _replay(bag)["bit_for_bit"]


def test_analyze_reports_the_timing_of_a_wall_clock_bag(wall_bag):
    """analyze of the wall-clock bag: metrics.json's wall_clock has every tick of the five
    ticking nodes (5 × 2001) and the realised slave delay of at least the configured 15 ms + one
    period (16 ms at the median: computed at t_j + h/2, held from the slave's next tick after
    release); report.md has the section and the figure exists."""
    out = wall_bag.parent / "analysis"
    got = _cli("analyze", str(wall_bag), "--out", str(out), cwd=wall_bag.parent)
    assert got.returncode == 0, got.stderr[-2000:]
    w = json.loads((out / "metrics.json").read_text())["wall_clock"]
    assert w["ticks"] == 5 * 2001
    assert w["robots"]["slave"]["delay_ms"]["p50"] >= D_SLAVE + 1
    assert "## Wall-clock timing" in (out / "report.md").read_text()
    assert (out / "wall_timing.png").stat().st_size > 10_000
