"""A parameter client of any ROS 2 node, over the standard ``rcl_interfaces`` services.

The services every rclpy/rclcpp node offers (``<node>/list_parameters``, ``get_parameters``,
``set_parameters``), called with rclpy's :class:`~rclpy.parameter_client.AsyncParameterClient`:
the contract ``ros2 param`` uses, so it works on the project's nodes and on anyone else's.
Values given as text are typed as ``ros2 param set`` types them (YAML:
:func:`rclpy.parameter.get_parameter_value`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rclpy.parameter import get_parameter_value, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from ros_fdsmc.errors import GraphError, ParameterError

#: ``ParameterType`` constant -> the word ``ros2 param get`` prints ("Double value is: ...").
TYPE_WORDS = {
    ParameterType.PARAMETER_BOOL: "Boolean", ParameterType.PARAMETER_INTEGER: "Integer",
    ParameterType.PARAMETER_DOUBLE: "Double", ParameterType.PARAMETER_STRING: "String",
    ParameterType.PARAMETER_BYTE_ARRAY: "Byte values",
    ParameterType.PARAMETER_BOOL_ARRAY: "Boolean values",
    ParameterType.PARAMETER_INTEGER_ARRAY: "Integer values",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "Double values",
    ParameterType.PARAMETER_STRING_ARRAY: "String values",
}


@dataclass(frozen=True)
class SetResult:
    """Outcome of one ``set``: the node's ``SetParametersResult``."""

    successful: bool
    reason: str


class ParamClient:
    """Parameters of the node ``target`` (e.g. ``/controller``), from a short-lived node.

    Parameters
    ----------
    target : str
        The node's fully qualified name; a relative name gets a leading ``/``.
    timeout : float
        Seconds to wait for the node's parameter services and for each answer.

    Raises
    ------
    GraphError
        The node's parameter services do not appear within ``timeout``.
    """

    def __init__(self, target: str, timeout: float = 5.0) -> None:
        self.target = target if target.startswith("/") else "/" + target
        self.timeout = float(timeout)
        self._node = Node("ros_fdsmc_param_client", start_parameter_services=False)
        self._client = AsyncParameterClient(self._node, self.target)
        if not self._wait_for_services():
            self.close()
            raise GraphError(f"node {self.target!r}: no parameter services within "
                             f"{self.timeout:g} s (is it running, on this ROS_DOMAIN_ID?)")

    def _wait_for_services(self) -> bool:
        # AsyncParameterClient.wait_for_services waits for each service in turn; spin the
        # node meanwhile so that discovery is processed
        end = time.monotonic() + self.timeout
        while time.monotonic() < end:
            if self._client.services_are_ready():
                return True
            rclpy.spin_once(self._node, timeout_sec=0.05)
        return self._client.services_are_ready()

    def _call(self, future: Any) -> Any:
        rclpy.spin_until_future_complete(self._node, future, timeout_sec=self.timeout)
        if not future.done():
            raise GraphError(f"node {self.target!r}: no answer within {self.timeout:g} s")
        return future.result()

    def list(self) -> list[str]:
        """Every parameter name, sorted."""
        return sorted(self._call(self._client.list_parameters()).result.names)

    def get(self, names: list[str]) -> dict[str, tuple[int, Any]]:
        """``{name: (ParameterType, value)}``; an undeclared name raises ParameterError."""
        values = self._call(self._client.get_parameters(names)).values
        out = {}
        for name, value in zip(names, values, strict=True):
            if value.type == ParameterType.PARAMETER_NOT_SET:
                raise ParameterError(f"parameter {name!r} is not set on {self.target}")
            out[name] = (value.type, parameter_value_to_python(value))
        return out

    def set(self, name: str, text: str) -> SetResult:
        """Set ``name`` to ``text`` typed as YAML (``0.3`` double, ``3`` integer, ...)."""
        msg = ParameterMsg(name=name, value=get_parameter_value(text))
        (result,) = self._call(self._client.set_parameters([msg])).results
        return SetResult(bool(result.successful), str(result.reason))

    def dump(self) -> dict[str, dict[str, dict[str, Any]]]:
        """Every parameter as a ROS 2 parameter file: ``{node: {"ros__parameters": ...}}``."""
        names = self.list()
        values = self.get(names) if names else {}
        return {self.target: {"ros__parameters": {n: v for n, (_, v) in values.items()}}}

    def close(self) -> None:
        """Destroy the client node."""
        self._node.destroy_node()


def with_param_client(node: str, timeout: float, act: Any) -> Any:
    """``act(client)`` with a :class:`ParamClient` of ``node`` in its own rclpy session
    (initialised without rclpy's signal handlers, shut down afterwards); its result."""
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    client = None
    try:
        client = ParamClient(node, timeout=timeout)
        return act(client)
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown()
