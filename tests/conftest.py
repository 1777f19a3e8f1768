"""Test-wide settings: DDS stays on loopback with the project's Fast DDS profile, and every
test gets a ROS domain of its own.

Domain ids come from the project's one allocator (:func:`ros_fdsmc.launch.allocate_domain`),
which holds the id's lock file: two test sessions, a bench or a ``ros-fdsmc run`` beside them
never share an id. An exported ``ROS_DOMAIN_ID`` is overridden by the session's own id, so it
cannot make every test of every session share one.
"""

import os

import pytest

from ros_fdsmc.launch.domain import allocate_domain
from ros_fdsmc.protocol.dds_profile import dds_defaults

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_FDSMC_DOMAIN_ID", None)  # a user's demo id: every test gets its own
dds_defaults()  # the project's Fast DDS profile, in-process rclpy and child processes alike
#: The session's id (held until the session ends), for tests that start DDS without a fixture.
SESSION_DOMAIN = allocate_domain()
os.environ["ROS_DOMAIN_ID"] = str(SESSION_DOMAIN.domain_id)


@pytest.fixture
def domain_id(monkeypatch) -> int:
    """This test's own ROS_DOMAIN_ID (locked, set in the environment); DDS stays on loopback."""
    with allocate_domain() as lock:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(lock.domain_id))
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        yield lock.domain_id


@pytest.fixture(scope="module")
def module_domain() -> int:
    """A locked ROS domain id shared by the tests of one module (module-scoped fixtures)."""
    with allocate_domain() as lock:
        yield lock.domain_id
