"""Test-wide settings: DDS stays on loopback, and every test session has its own domain."""

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# A domain id of our own (0..101 are valid for Fast DDS on Linux); tests that start graphs
# derive further ids from it so that concurrent sessions on one machine never cross.
os.environ.setdefault("ROS_DOMAIN_ID", str(20 + os.getpid() % 60))
