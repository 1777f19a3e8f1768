"""Fixtures of the node-graph tests: a private ROS domain and Context per test."""

import itertools
import os

import pytest

_ids = itertools.count()


def _domain() -> int:
    # 0..101 are valid for Fast DDS on Linux; spread by session pid and test order.
    return (int(os.environ.get("ROS_DOMAIN_ID", "20")) + 7 + next(_ids)) % 100 + 1


@pytest.fixture
def domain_id(monkeypatch) -> int:
    """This test's own ROS_DOMAIN_ID (set in the environment); DDS stays on loopback."""
    dom = _domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(dom))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return dom


@pytest.fixture
def context(domain_id):
    """An initialised private rclpy Context on this test's domain."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)
