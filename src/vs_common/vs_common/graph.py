"""What a node learns about the graph around it."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .topics import in_namespace

if TYPE_CHECKING:
    from rclpy.node import Node


def service_clients(node: Node, service: str) -> str:
    """The other nodes that have a client of `node`'s service `service` (fully qualified,
    sorted, comma-separated): the possible callers, since a std_srvs/Trigger request does not
    name its sender. 'unknown' when there is none or the query fails (best effort)."""
    resolved = node.resolve_service_name(service)
    me = node.get_fully_qualified_name()
    found = []
    try:
        for name, ns in node.get_node_names_and_namespaces():
            fq = in_namespace(name, ns)
            if fq == me:
                continue
            clients = node.get_client_names_and_types_by_node(name, ns)
            if any(c == resolved for c, _ in clients):
                found.append(fq)
    except Exception as exc:  # noqa: BLE001 - the graph query is best effort
        return f"unknown ({type(exc).__name__})"
    return ", ".join(sorted(found)) or "unknown"
