"""The project's middleware settings for every process it starts (no rclpy import).

:func:`dds_defaults` puts two variables into an environment unless they are set already (a
user's own choice wins):

``FASTRTPS_DEFAULT_PROFILES_FILE``
    ``msgs_config/fastdds.xml``: reliable writers without a heartbeat on every sample and
    with an armed nack-suppression timer (the file says why; docs/graph.md, *DDS profile*,
    has the measurements). Fast DDS reads it when a process creates its first participant,
    i.e. at ``rclpy.init``, so a process calls this before that.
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


def profile_path() -> Path:
    """``msgs_config/fastdds.xml`` (``$ROS_FDSMC_CONFIG_DIR`` overrides the directory)."""
    return config_dir() / "fastdds.xml"


def dds_defaults(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Set the profile and the publication mode in ``env`` (default ``os.environ``) where
    unset; returns ``env``."""
    env = os.environ if env is None else env
    if PROFILE_ENV not in env and profile_path().is_file():
        env[PROFILE_ENV] = str(profile_path())
    env.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    return env
