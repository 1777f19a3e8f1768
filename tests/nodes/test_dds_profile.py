"""The project's Fast DDS profile (``msgs_config/fastdds.xml``): valid, given to every process,
never over a user's own.

Fast DDS reports every element of a profile it cannot parse as ``[XMLPARSER Error]`` (on
stdout when that is not a terminal) and goes on with its defaults, so a broken profile would
only show as a slower graph. The parse test therefore runs a real participant, writer and
reader with the profile and looks for that message; its control run with a misspelt element
shows the message appears.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from ros_fdsmc.launch import GraphOptions, dds_env
from ros_fdsmc.protocol.dds_profile import PROFILE_ENV, dds_defaults, profile_path

#: A participant, a reliable writer with a subscriber, one message: what reads the profile.
_PROBE = """
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("profile_probe")
pub = node.create_publisher(String, "/profile_probe", 10)
node.create_subscription(String, "/profile_probe", lambda m: None, 10)
pub.publish(String(data="x"))
node.destroy_node()
rclpy.shutdown()
print("ok")
"""


def _probe(profile: str, domain_id: int) -> subprocess.CompletedProcess:
    env = dds_defaults({**dds_env(GraphOptions(), domain_id), PROFILE_ENV: profile})
    return subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                          text=True, timeout=60)


@pytest.mark.parametrize("localhost", [False, True])
def test_profile_parses_without_errors(domain_id, localhost):
    """Fast DDS reads both shipped profiles without a single XMLPARSER error."""
    out = _probe(str(profile_path(localhost)), domain_id)
    assert out.returncode == 0 and out.stdout.splitlines()[-1:] == ["ok"], out.stderr
    assert "XMLPARSER" not in out.stdout + out.stderr, out.stdout


def test_a_broken_profile_is_reported(tmp_path, domain_id):
    """Control: the same probe with a misspelt element prints an XMLPARSER error."""
    bad = tmp_path / "bad.xml"
    bad.write_text(profile_path().read_text().replace("disable_heartbeat_piggyback",
                                                      "disable_heartbeat_piggybak"))
    out = _probe(str(bad), domain_id)
    assert "XMLPARSER" in out.stdout + out.stderr


def test_every_child_process_gets_the_profile():
    """The launcher's environment (every node, container, recorder) names the profile and
    publishes synchronously."""
    env = dds_env(GraphOptions(), 7, base={"PATH": "/usr/bin"})
    assert env[PROFILE_ENV] == str(profile_path(localhost=True))
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"  # the profile decides
    assert env["RMW_FASTRTPS_PUBLICATION_MODE"] == "SYNCHRONOUS"
    assert profile_path().is_file()
    subnet = dds_env(GraphOptions(discovery="subnet"), 7, base=env)  # not carried over
    assert subnet[PROFILE_ENV] == str(profile_path())
    assert subnet["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert dds_defaults(dict(env)) == env  # idempotent


def test_localhost_profile_has_the_same_writer_settings():
    """The loopback-only profile differs from fastdds.xml only by its transports and
    discovery: the writer profile is the same, element for element."""
    import xml.etree.ElementTree as ET

    def writer(path):
        root = ET.parse(path).getroot()
        found = [e for e in root if e.tag.endswith("data_writer")]
        for e in found:
            e.tail = None
        return [ET.tostring(e) for e in found]

    assert writer(profile_path(True)) == writer(profile_path(False)) != []


@pytest.mark.parametrize("key, value", [(PROFILE_ENV, "/home/me/my_profile.xml"),
                                        ("RMW_FASTRTPS_PUBLICATION_MODE", "ASYNCHRONOUS")])
def test_a_users_own_setting_wins(key, value):
    """A profile or publication mode the user exported is kept, in the launcher's children
    and in-process alike."""
    assert dds_defaults({key: value})[key] == value
    assert dds_env(GraphOptions(), 7, base={key: value})[key] == value
