"""Bad input to a split run: one clear line and a non-zero exit (no root needed).

References: the CLI contract of ``ros-fdsmc run`` (``docs/multihost.md``): usage errors exit 2
before any process starts; peers that never appear exit 3 after ``--peer-timeout``.
"""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from ros_fdsmc.errors import ParameterError
from ros_fdsmc.launch import GraphOptions, dds_env, plan_part


def _run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ros_fdsmc", "run", "--quiet", *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(("args", "needle"), [
    (["--only", "master,slaev"], "'slaev'"),
    (["--only", "slave", "--scenario", "chaos"], "'slave'"),
    (["--only", "master,,clock"], "--only"),
    (["--only", "master", "--domain-id", "102"], "--domain-id"),
    (["--only", "master", "--peers", "not a host"], "--peers"),
    (["--only", "master", "--out", "x.npz", "--no-bag"], "--out"),
    (["--only", "master", "--bag", "somewhere"], "--bag"),
])
def test_usage_errors_exit_2_with_one_line(args, needle, tmp_path):
    """Unknown or misplaced node names, a domain id out of range, a malformed peer: exit 2,
    one line on stderr naming the option or the node."""
    proc = subprocess.run([sys.executable, "-m", "ros_fdsmc", "run", "--quiet",
                           "--duration", "0.1", *args], capture_output=True, text=True,
                          timeout=60, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[-1], proc.stderr
    assert not (tmp_path / "bags").exists()


@pytest.mark.graph
def test_peers_that_never_appear_exit_3(tmp_path, domain_id):
    """The slave side alone on loopback, --peer-timeout 3: exit 3 with one line naming the
    missing nodes, every process stopped. It waits the full 3 s (measured from the start,
    the earliest the wait can begin, so the lower bound holds however slow the start-up) and
    exits within 3 s + 30 s of start-up and stop margin for a loaded 2-core machine."""
    t0 = time.monotonic()
    proc = _run("--only", "slave,relay-slave,controller", "--no-bag", "--duration", "1",
                "--peer-timeout", "3", "--domain-id", str(domain_id),
                "--log-dir", str(tmp_path))
    elapsed = time.monotonic() - t0
    assert proc.returncode == 3, proc.stderr
    assert 3.0 <= elapsed < 33.0, elapsed
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "peers never appeared within 3 s" in lines[0]
    for node in ("clock", "master", "relay-master", "master-pd"):
        assert node in lines[0]


def test_plan_part_and_environment():
    """Reference: the documented example split (docs/multihost.md). The slave side without
    `recorder` expects the master side and a recorder as peers; LOCALHOST and no static peers
    stay the default."""
    opts = GraphOptions(only=("slave", "relay-slave", "controller"), remote_recorder=True,
                        discovery="subnet", peers=("10.0.0.2", "hostb"))
    part = plan_part(opts, opts.build_scenario())
    assert part.local == ("slave", "relay_slave", "controller")
    assert part.remote == ("clock", "master", "relay_master", "master_pd", "recorder")
    assert not part.has_clock and not part.recorder
    env = dds_env(opts, 31, base={"ROS_STATIC_PEERS": "stale"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert env["ROS_STATIC_PEERS"] == "10.0.0.2;hostb" and env["ROS_DOMAIN_ID"] == "31"
    default = dds_env(GraphOptions(), 5, base={"ROS_STATIC_PEERS": "10.0.0.9"})
    # LOCALHOST without static peers: the loopback-only profile, under SYSTEM_DEFAULT
    assert default["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert default["FASTRTPS_DEFAULT_PROFILES_FILE"].endswith("fastdds_localhost.xml")
    assert "ROS_STATIC_PEERS" not in default
    whole = plan_part(GraphOptions(bag="b"), GraphOptions().build_scenario())
    assert not whole.split and whole.recorder and len(whole.local) == 7
    with pytest.raises(ParameterError, match="remote_recorder"):
        GraphOptions(remote_recorder=True)
