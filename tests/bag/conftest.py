"""Fixtures of the bag tests."""

import pytest
from rosbags.typesys import Stores, get_typestore


@pytest.fixture(scope="session")
def store():
    """rosbags' Jazzy typestore."""
    return get_typestore(Stores.ROS2_JAZZY)
