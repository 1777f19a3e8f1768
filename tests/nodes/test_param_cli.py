"""``ros-fdsmc param``: the standard parameter services of a running node, any node.

References: a plain rclpy node of this test (not one of the project's) declares the
parameters and a set callback that rejects negative ``lam``; what the command prints is
compared with the node's own ``get_parameter`` after the call (the node is the truth), and
with ``ros2 param``'s wording ("Double value is: 0.7", "Set parameter successful",
"Setting parameter failed: <reason>").
"""

from __future__ import annotations

import subprocess
import sys
import threading

import pytest
import yaml

pytestmark = pytest.mark.graph

rclpy = pytest.importorskip("rclpy")
from rcl_interfaces.msg import SetParametersResult  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

NODE = "param_probe"


@pytest.fixture
def probe(domain_id):
    """A plain rclpy node ``/param_probe`` (lam 0.7, n 3, mode 'a') spinning in a thread."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node(NODE, context=context)
    node.declare_parameter("lam", 0.7)
    node.declare_parameter("n", 3)
    node.declare_parameter("mode", "a")

    def check(params):
        for p in params:
            if p.name == "lam" and p.value < 0:
                return SetParametersResult(successful=False, reason="lam must be >= 0")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(check)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield node
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)
    thread.join(timeout=5)


def _param(domain_id: int, *words: str, timeout: str = "20"):
    return subprocess.run([sys.executable, "-m", "ros_fdsmc", "param", *words,
                           "--domain-id", str(domain_id), "--timeout", timeout],
                          capture_output=True, text=True, timeout=120)


def test_list_get_set_dump(probe, domain_id):
    """list names the node's parameters; get prints the value; set changes the node's value
    (as a double); dump is a parameter file of the node's values."""
    out = _param(domain_id, "list", f"/{NODE}")
    assert out.returncode == 0, out.stderr
    assert {"lam", "n", "mode", "use_sim_time"} <= {w.strip() for w in out.stdout.splitlines()}
    out = _param(domain_id, "get", f"/{NODE}", "lam")
    assert out.stdout.strip() == "Double value is: 0.7", out.stderr
    out = _param(domain_id, "set", f"/{NODE}", "lam", "0.3")
    assert (out.returncode, out.stdout.strip()) == (0, "Set parameter successful"), out.stderr
    assert probe.get_parameter("lam").value == 0.3
    out = _param(domain_id, "dump", NODE)
    doc = yaml.safe_load(out.stdout)[f"/{NODE}"]["ros__parameters"]
    assert (doc["lam"], doc["n"], doc["mode"]) == (0.3, 3, "a")


def test_a_rejected_set_names_the_reason(probe, domain_id):
    """The node's callback rejects lam = -1: exit 1, its reason on stderr, value unchanged."""
    out = _param(domain_id, "set", f"/{NODE}", "lam", "-1.0")
    assert out.returncode == 1
    assert out.stderr.strip() == "Setting parameter failed: lam must be >= 0"
    assert probe.get_parameter("lam").value == 0.7


def test_a_missing_node_is_one_line(domain_id):
    """No such node on the domain: exit 2, one line naming it."""
    out = _param(domain_id, "list", "/nobody_here", timeout="1")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "ros-fdsmc param: error: node '/nobody_here': no parameter services within 1 s "
        "(is it running, on this ROS_DOMAIN_ID?)"]


@pytest.mark.slow
def test_param_set_changes_a_running_graph(domain_id, tmp_path):
    """``ros-fdsmc param set /controller lam 0.3`` on a running recorded graph: the controller
    reports the new value, and the bag's schedule (``bag schedule``) holds the change at a
    sample inside the run. That the reference with this schedule equals the run bit for bit
    is ``tests/nodes/test_live_tuning.py``'s reference check."""
    bag, csv = tmp_path / "bag", tmp_path / "changes.csv"
    # The client joins a free-running graph (RTF ~3 on a quiet machine): 30 s of sim time
    # leave it seconds of wall time to discover the controller and be answered before the
    # graph ends (8 s did not always, in a full test session).
    duration = 30.0
    run = subprocess.Popen([sys.executable, "-m", "ros_fdsmc", "run", "--duration",
                            str(duration), "--quiet", "--domain-id", str(domain_id), "--bag",
                            str(bag)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    try:
        out = _param(domain_id, "set", "/controller", "lam", "0.3", timeout="60")
        assert (out.returncode, out.stdout.strip()) == (0, "Set parameter successful"), \
            out.stderr
        assert _param(domain_id, "get", "/controller", "lam").stdout.strip() == \
            "Double value is: 0.3"
    finally:
        _, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    sched = subprocess.run([sys.executable, "-m", "ros_fdsmc", "bag", "schedule", str(bag),
                            "--out", str(csv)], capture_output=True, text=True, timeout=120)
    assert sched.returncode == 0, sched.stderr
    header, *rows = csv.read_text().split()
    assert header == "k,param,value" and len(rows) == 1
    k, name, value = rows[0].split(",")
    # k = 0: the client was answered before the first step (the controller serves its
    # parameters from start-up on); the change then applies from sample 0.
    assert (name, float(value)) == ("lam", 0.3) and 0 <= int(k) < duration * 1000
