"""Live tuning: a plain rclpy client changes the controller's gains through the standard
SetParameters service while the graph runs; the reference with the same changes as a schedule
reproduces the run bit for bit."""

import threading

import numpy as np
import pytest

from ros_fdsmc.sim import build_scenario, simulate

pytestmark = pytest.mark.graph

# sim seconds of the recorded multi-process run: long enough that the client, which joins a
# free-running graph, sees sample 300 before the run ends on a loaded machine (3 s was not, CI)
RECORDED_S = 8.0


class _Client:
    """A plain rclpy node (no ros_fdsmc import) in its own context: it follows
    ``/slave/tau_cmd`` and, past given samples, calls ``/controller/set_parameters``."""

    def __init__(self, domain_id, plan):
        import rclpy
        from rclpy.context import Context

        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.plan, self.replies, self.error = plan, [], None
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.task import Future
        from std_msgs.msg import Float64MultiArray

        node = __import__("rclpy").create_node("tuner_client", context=self.ctx)
        ex = SingleThreadedExecutor(context=self.ctx)
        ex.add_node(node)
        seen = [-1]
        waiting: list = []

        def on_cmd(msg):
            seen[0] = int(msg.data[0])
            for k, fut in list(waiting):
                if seen[0] >= k and not fut.done():
                    fut.set_result(True)

        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        node.create_subscription(Float64MultiArray, "/slave/tau_cmd", on_cmd, qos)
        cli = node.create_client(SetParameters, "/controller/set_parameters")
        try:
            for k, changes in self.plan:
                fut = Future()
                waiting.append((k, fut))
                while not fut.done():  # until the graph passes sample k, or the run has ended
                    if self.stop.is_set():
                        raise RuntimeError(f"the run ended before the client saw sample {k} "
                                           f"(newest sample seen: {seen[0]})")
                    ex.spin_once(timeout_sec=0.05)
                req = SetParameters.Request(parameters=[
                    Parameter(name=n, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                           double_value=v))
                    for n, v in changes.items()])
                assert cli.wait_for_service(timeout_sec=10.0)
                call = cli.call_async(req)
                ex.spin_until_future_complete(call, timeout_sec=10.0)
                self.replies.append((seen[0], call.result().results))
        except Exception as exc:  # noqa: BLE001 - reported by the test
            self.error = exc
        finally:
            ex.shutdown()
            node.destroy_node()

    def close(self):
        import rclpy

        self.stop.set()  # the graph has finished: nothing more will arrive
        self.thread.join(timeout=30.0)
        rclpy.try_shutdown(context=self.ctx)


def test_live_change_equals_reference_with_schedule(context, domain_id):
    """A bad value (lam = 1.5) is refused with the reason and changes nothing; lam and K_p
    changed mid-run apply from the next stepped sample, which the node logs; the reference
    given those (k, param, value) as a schedule is equal to the graph, == 0.0 (the same
    retune on the same floats at the same sample), and differs from the untuned reference
    (the change had an effect)."""
    from ros_fdsmc.control.tuning import parameter_name
    from ros_fdsmc.nodes.in_process import run_in_process
    from ros_fdsmc.sim.schedule import Change, Schedule

    params = {"scenario": "sync-nominal", "duration": 3.0, "controller": "fdsmc"}
    client = _Client(domain_id, [(200, {"lam": 1.5}), (200, {"lam": 0.3, "K_p": 40.0}),
                                 (900, {"phi": 0.05})])
    client.thread.start()
    try:
        graph, nodes = run_in_process(params, context, timeout_s=120.0)
    finally:
        client.close()
    assert client.error is None, client.error
    bad, good, late = (r for _, r in client.replies)
    assert not bad[0].successful and "`lam` = 1.5" in bad[0].reason
    assert good[0].successful and late[0].successful
    rec = nodes["controller"].record()["param_changes"]
    rows = [(int(k), parameter_name(p), float(v)) for k, p, v in rec]
    assert [r[1:] for r in rows] == [("lam", 0.3), ("K_p", 40.0), ("phi", 0.05)]
    n = graph.t.shape[0] - 1
    assert 200 < rows[0][0] == rows[1][0] < rows[2][0] < n  # mid-run, after the client saw k
    sc = build_scenario("sync-nominal", duration=3.0,
                        controller={"type": "fdsmc", "delay_placement": "through-relay"})
    ref = simulate(sc, schedule=Schedule(tuple(Change(*r) for r in rows)))
    for f in ("theta", "dtheta", "tau_cmd", "tau_app"):
        assert np.abs(getattr(graph.slave, f) - getattr(ref.slave, f)).max() == 0.0
    assert np.array_equal(graph.diagnostics, ref.diagnostics)
    plain = simulate(sc)
    assert np.abs(plain.slave.theta - ref.slave.theta).max() > 1e-6


def test_recorded_live_change_replays_from_the_bag(tmp_path, domain_id):
    """Multi-process recorded run (``ros-fdsmc run --bag``) tuned mid-run by the client: the
    run finishes with the recorder's no-loss check (the change topic counted apart), the bag
    holds the change; ``bag schedule`` + ``simulate --schedule`` reproduce the bag == 0.0
    (reference: the reference simulation with that schedule); ``analyze`` marks it. The run
    is done a second time only if the client saw no sample of the first at all (its
    subscription was never matched: discovery slower than the whole run on a loaded host)."""
    import subprocess
    import sys

    from ros_fdsmc.analysis.run_analysis import analyze_result
    from ros_fdsmc.analysis.run_data import load_run
    from ros_fdsmc.sim.schedule import load_schedule

    for attempt in (1, 2):  # a second run only if the client never discovered the first
        bag = tmp_path / f"bag{attempt}"
        client = _Client(domain_id, [(300, {"lam": 0.25, "K_d": 1.5})])
        client.thread.start()
        try:
            proc = subprocess.run(
                [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration",
                 str(RECORDED_S), "--controller", "fdsmc", "--bag", str(bag), "--domain-id",
                 str(domain_id)], capture_output=True, text=True, timeout=240, cwd=tmp_path)
        finally:
            client.close()
        assert proc.returncode == 0, proc.stderr
        if not (attempt == 1 and "newest sample seen: -1" in str(client.error)):
            break
    assert client.error is None, client.error
    assert client.replies and client.replies[0][1][0].successful
    sched = tmp_path / "schedule.csv"
    out = subprocess.run([sys.executable, "-m", "ros_fdsmc", "bag", "schedule", str(bag),
                          "--out", str(sched)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    sc = build_scenario("sync-nominal", duration=RECORDED_S,
                        controller={"type": "fdsmc", "delay_placement": "through-relay"})
    schedule = load_schedule(sched, sc)
    assert [(c.param, c.value) for c in schedule.changes] == [("lam", 0.25), ("K_d", 1.5)]
    assert 300 < schedule.changes[0].k < sc.n_steps
    graph, ref = load_run(bag), simulate(sc, schedule=schedule)
    for f in ("theta", "dtheta", "tau_cmd", "tau_app"):
        assert np.abs(getattr(graph.slave, f) - getattr(ref.slave, f)).max() == 0.0
    assert graph.param_changes == ref.param_changes
    m = analyze_result(graph, tmp_path / "report")
    assert m["param_changes"] == [list(c) for c in ref.param_changes]
    assert (tmp_path / "report" / "tracking_error.png").stat().st_size > 0
