"""The project's middleware settings for every process it starts (no rclpy import).

:func:`dds_defaults` puts two variables into an environment unless they are set already (a
user's own choice wins):

``FASTRTPS_DEFAULT_PROFILES_FILE``
    ``msgs_config/fastdds.xml``: reliable writers without a heartbeat on every sample and
    with an armed nack-suppression timer (the file says why; docs/graph.md, *DDS profile*,
    has the measurements). While ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is ``LOCALHOST`` it is
    ``msgs_config/fastdds_localhost.xml`` instead: the same writer settings and only
    loopback transports (UDPv4 allow-listed to 127.0.0.1, and shared memory), so no socket
    is bound to another interface. rmw_fastrtps 8.4 configures LOCALHOST itself by appending
    a UDPv4 transport on every interface to the profile's, so the range is then set to
    ``SYSTEM_DEFAULT`` (rmw leaves discovery to the profile), and the profile does what
    LOCALHOST does: unicast discovery on 127.0.0.1, initial peers 127.0.0.1 (participants
    0 .. 31), no multicast; processes with plain LOCALHOST discover these and are
    discovered. Not with ``ROS_STATIC_PEERS`` (other hosts: rmw's own LOCALHOST). Fast DDS
    reads the profile when a process creates its first participant, i.e. at ``rclpy.init``,
    so a process calls this before that. Either of the project's two files in ``env`` is
    replaced by the one that fits the range (a launcher's own choice must not carry over to
    a ``--discovery subnet`` child).
``RMW_FASTRTPS_PUBLICATION_MODE=SYNCHRONOUS``
    Publish from the caller's thread (no hand-off to an asynchronous writer thread): ~25 %
    faster here; the lockstep protocol bounds what is in flight, so nothing needs the queue.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

from ros_fdsmc.core.params_file import config_dir

#: The variable Fast DDS 2.x reads its XML profiles from.
PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
#: The discovery range ROS reads.
RANGE_ENV = "ROS_AUTOMATIC_DISCOVERY_RANGE"
#: The range under which rmw_fastrtps leaves discovery and transports to the profile.
MIDDLEWARE_RANGE = "SYSTEM_DEFAULT"


def profile_path(localhost: bool = False) -> Path:
    """``msgs_config/fastdds.xml``, or ``fastdds_localhost.xml`` for LOCALHOST discovery
    (``$ROS_FDSMC_CONFIG_DIR`` overrides the directory)."""
    return config_dir() / ("fastdds_localhost.xml" if localhost else "fastdds.xml")


def dds_defaults(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Set the profile and the publication mode in ``env`` (default ``os.environ``) where
    unset; returns ``env``."""
    env = os.environ if env is None else env
    ours = {str(profile_path(False)), str(profile_path(True))}
    if PROFILE_ENV not in env or env[PROFILE_ENV] in ours:
        scope = env.get(RANGE_ENV, "").upper()
        localhost = (scope == "LOCALHOST" or scope == MIDDLEWARE_RANGE and
                     env.get(PROFILE_ENV) == str(profile_path(True)))
        localhost = localhost and not env.get("ROS_STATIC_PEERS")  # peers: other hosts
        path = profile_path(localhost)
        if path.is_file():
            env[PROFILE_ENV] = str(path)
            if localhost:  # rmw would add its own transport on every interface
                env[RANGE_ENV] = MIDDLEWARE_RANGE
    env.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    return env
