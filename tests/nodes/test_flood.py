"""A flood on a graph topic mid-run neither stalls the run nor changes what it computes.

Reference: the reference simulation ``ros_fdsmc.sim.simulate`` of the same scenario (the graph
equals it bit for bit, ``docs/graph.md``); the injector's own counts (2,000 malformed and 500
forged messages on ``/slave/tau_cmd`` once ``/clock`` passed 3 s, ``flood_injector.py``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_fdsmc.analysis.run_data import load_run  # noqa: E402
from ros_fdsmc.bag.verify import verify  # noqa: E402
from ros_fdsmc.sim import build_scenario, simulate  # noqa: E402

pytestmark = pytest.mark.graph
DURATION = 10.0
MALFORMED, FORGED = 2000, 500
INJECTOR = Path(__file__).with_name("flood_injector.py")


@pytest.fixture(scope="module")
def flooded(tmp_path_factory, module_domain):
    """A 10 s FDSMC run, recorded, with the flood injected on /slave/tau_cmd at t = 3 s."""
    tmp = tmp_path_factory.mktemp("flood")
    bag, logs = tmp / "bag", tmp / "logs"
    env = {**os.environ, "ROS_DOMAIN_ID": str(module_domain),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    flood = subprocess.Popen(
        [sys.executable, str(INJECTOR), "--after", "3", "--malformed", str(MALFORMED),
         "--forged", str(FORGED)], env=env, stderr=subprocess.PIPE, text=True)
    try:
        run = subprocess.run(
            [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", str(DURATION),
             "--controller", "fdsmc", "--bag", str(bag), "--log-dir", str(logs),
             "--domain-id", str(module_domain)],
            capture_output=True, text=True, timeout=300, cwd=tmp, env=env)
        _, flood_err = flood.communicate(timeout=60)
    finally:
        if flood.poll() is None:
            flood.kill()
    return run, flood.returncode, flood_err, bag


def test_flood_leaves_the_run_equal_to_the_reference(flooded):
    """The run ends (exit 0), and its bag equals simulate() bit for bit on every stream."""
    run, flood_rc, flood_err, bag = flooded
    assert flood_rc == 0, flood_err
    assert run.returncode == 0, run.stderr
    ref = simulate(build_scenario("sync-nominal", duration=DURATION,
                                  controller={"type": "fdsmc",
                                              "delay_placement": "through-relay"}))
    res = load_run(bag)
    for robot in ("master", "slave"):
        got, want = getattr(res, robot), getattr(ref, robot)
        for field in ("theta", "dtheta", "tau_cmd", "tau_app"):
            assert np.array_equal(getattr(got, field), getattr(want, field)), (robot, field)


def test_flood_is_summarised_per_node_and_kept_out_of_the_bag(flooded):
    """The launcher names what the relay and the recorder rejected on /slave/tau_cmd (every
    one of the 2,500 injected messages) and the foreign publisher (node ``flood``); the bag
    holds no forged command and passes the protocol check of ``verify``."""
    run, _, _, bag = flooded
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    relay = [ln for ln in lines if ln.startswith("  relay_slave")]
    assert relay, run.stdout
    assert f"{MALFORMED + FORGED} on /slave/tau_cmd" in relay[0], relay
    assert f"{MALFORMED} malformed" in relay[0] and f"{FORGED} out of sequence" in relay[0]
    # A foreign publisher is named; its node name can still be unknown to the relay when it
    # takes the snapshot (node names are discovered after the endpoint): /flood or rmw's
    # placeholder.
    assert "foreign publishers: " in relay[0] and (
        "/flood" in relay[0] or "_NODE_NAME_UNKNOWN_" in relay[0]), relay
    # The recorder counts the flood only if it had matched the injector's publisher before the
    # burst (discovery is per subscriber; seen both ways in full sessions). Either way the bag
    # holds no forged command: the protocol check below.
    recorder = [ln for ln in lines if ln.startswith("  recorder")]
    assert not recorder or f"{MALFORMED + FORGED} on /slave/tau_cmd" in recorder[0], run.stdout
    report = verify(bag)
    assert report.ok, report
