"""Read a parameter of other nodes through their parameter services (the peer probe's part).

Used by ``python -m ros_fdsmc.nodes.probe --query-param NAME`` to label a run with an
external node's ``controller_name`` (:mod:`ros_fdsmc.launch.external`).
"""

from __future__ import annotations

import time
from typing import Any

#: Wall seconds to wait for a node's parameter service and its answer.
QUERY_TIMEOUT_S = 5.0


def query_parameter(node, executor, peer: str, name: str,
                    timeout: float = QUERY_TIMEOUT_S) -> Any:
    """Parameter ``name`` of node ``/peer`` (its Python value), ``None`` if the node does not
    declare it or does not answer within ``timeout`` s.

    ``node`` and ``executor`` are the caller's rclpy node and the executor spinning it.
    """
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    client = node.create_client(GetParameters, f"/{peer}/get_parameters")
    try:
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                return None
            executor.spin_once(timeout_sec=0.05)
        future = client.call_async(GetParameters.Request(names=[name]))
        executor.spin_until_future_complete(future, max(0.0, deadline - time.monotonic()))
        if not future.done() or future.result() is None:
            return None
        values = future.result().values
        if not values or values[0].type == ParameterType.PARAMETER_NOT_SET:
            return None
        return parameter_value_to_python(values[0])
    finally:
        node.destroy_client(client)


def query_peers(node, executor, peers: list[str], name: str) -> dict[str, dict[str, Any]]:
    """``{peer: {name: value or None}}`` for every peer (:func:`query_parameter`)."""
    return {p: {name: query_parameter(node, executor, p, name)} for p in peers}
