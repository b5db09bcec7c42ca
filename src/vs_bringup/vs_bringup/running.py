"""A running graph's services and parameters, from the command line (`vs call`, `vs set`):
what `ros2 service call` and `ros2 param set` do, for a machine without ros2cli."""

from __future__ import annotations

import time
from typing import Any

import yaml

from vs_common.topics import in_namespace

ROS_DOMAIN_HINT = "same ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE as the graph?"


def parameter_value(text: str) -> Any:
    """A parameter's value from its YAML text, as `ros2 param set` reads it: 0.5, true,
    "['exposure:fraction=0.5']" (ValueError for an empty list or a mixed one)."""
    value = yaml.safe_load(text)
    if isinstance(value, list):
        kinds = {type(v) for v in value}
        if not value or len(kinds) > 1:
            raise ValueError(f"a list parameter needs items of one type, got {text!r}")
    return value


class GraphClient:
    """An rclpy node of its own on a private context, for one request."""

    def __init__(self) -> None:
        import rclpy

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("vs_cli", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def wait(self, future: Any, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        return bool(future.done())

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> GraphClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def call_trigger(service: str, namespace: str = "", timeout: float = 5.0) -> tuple[bool, str]:
    """Call a std_srvs/Trigger service (relative names in `namespace`): (success, message);
    RuntimeError when no such service answers within `timeout` s."""
    from std_srvs.srv import Trigger

    name = in_namespace(service, namespace)
    with GraphClient() as g:
        client = g.node.create_client(Trigger, name)
        if not client.wait_for_service(timeout_sec=timeout):
            raise RuntimeError(f"no service {name} within {timeout:g} s ({ROS_DOMAIN_HINT})")
        future = client.call_async(Trigger.Request())
        if not g.wait(future, timeout):
            raise RuntimeError(f"{name} did not answer within {timeout:g} s")
        answer = future.result()
        return bool(answer.success), str(answer.message)


def set_parameter(
    node: str, name: str, text: str, namespace: str = "", timeout: float = 5.0
) -> tuple[bool, str]:
    """Set a running node's parameter from its YAML text: (successful, the node's reason);
    RuntimeError when the node does not answer within `timeout` s."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    value = parameter_value(text)
    target = in_namespace(node, namespace)
    with GraphClient() as g:
        client = AsyncParameterClient(g.node, target)
        if not client.wait_for_services(timeout_sec=timeout):
            raise RuntimeError(f"no node {target} within {timeout:g} s ({ROS_DOMAIN_HINT})")
        future = client.set_parameters([Parameter(name, value=value)])
        if not g.wait(future, timeout):
            raise RuntimeError(f"{target} did not answer within {timeout:g} s")
        result = future.result().results[0]
        return bool(result.successful), str(result.reason)
