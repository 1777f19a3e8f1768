"""``msgs_config/topics.yaml`` documents exactly the topology the code uses.

Reference: :mod:`ros_fdsmc.protocol.topology` (the source of truth). Every data topic, its type,
QoS kind and publisher, and the shared defaults must be the same in both; the stream depth the
file states (64 + 2*15 + 9 = 103) must be what :func:`history_depth` gives.
"""

from __future__ import annotations

import yaml

from ros_fdsmc.core.params_file import config_dir
from ros_fdsmc.protocol.lockstep import history_depth
from ros_fdsmc.protocol.topology import (
    DEFAULT_CLOCK_STRIDE,
    DEFAULT_WINDOW,
    TOPICS,
    nodes_for,
    published_topics,
)
from ros_fdsmc.sim.scenario import build_scenario


def _doc() -> dict:
    return yaml.safe_load((config_dir() / "topics.yaml").read_text())


def test_topics_yaml_equals_topology():
    """Same topic names, types, QoS kinds and publishers; same defaults."""
    doc = _doc()
    data = {name: (t["type"], t["qos"], t["publisher"]) for name, t in doc["topics"].items()
            if name != "/<node>/rejected"}
    assert data == TOPICS
    assert doc["defaults"] == {"window": DEFAULT_WINDOW, "clock_stride": DEFAULT_CLOCK_STRIDE}
    assert set(doc["qos"]) == {q for _t, q, _p in TOPICS.values()}
    assert history_depth(DEFAULT_WINDOW, 15) == 103
    assert "-> 103" in (config_dir() / "topics.yaml").read_text()


def test_published_topics_cover_every_node_once():
    """sync-nominal with FDSMC publishes every topic of the table once, chaos only the master's
    side and /clock; every publisher is one of the scenario's nodes."""
    sync = build_scenario("sync-nominal", duration=0.1,
                          controller={"type": "fdsmc", "delay_placement": "through-relay"})
    names = [n for ts in published_topics(sync).values() for n, _ in ts]
    assert sorted(names) == sorted(TOPICS)
    assert set(published_topics(sync)) == {s.name for s in nodes_for(sync)}
    chaos = build_scenario("chaos", duration=0.1)
    names = sorted(n for ts in published_topics(chaos).values() for n, _ in ts)
    assert names == ["/clock", "/master/joint_states", "/master/tau_applied", "/master/tau_cmd"]


def test_protocol_and_launcher_import_without_rclpy():
    """The lockstep protocol, the topology, the status files, the recorder's parameters, the
    stamp parser and the whole launch package import with rclpy made unimportable."""
    import subprocess
    import sys

    mods = ["ros_fdsmc.protocol.lockstep", "ros_fdsmc.protocol.topology",
            "ros_fdsmc.protocol.status", "ros_fdsmc.protocol.recorder_params",
            "ros_fdsmc.protocol.assemble",
            "ros_fdsmc.bag.stamps", "ros_fdsmc.launch", "ros_fdsmc.launch.launcher"]
    code = ("import sys, importlib; sys.modules['rclpy'] = None\n"
            f"for m in {mods!r}: importlib.import_module(m)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
