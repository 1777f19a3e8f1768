"""Fixtures of the node-graph tests: a private rclpy Context per test on its own locked domain
(``domain_id`` and ``module_domain`` come from ``tests/conftest.py``)."""

import pytest


@pytest.fixture
def context(domain_id):
    """An initialised private rclpy Context on this test's domain."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)
