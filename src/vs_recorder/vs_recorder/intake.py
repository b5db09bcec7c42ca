"""The recorder's subscriptions, taken from by its writer thread instead of an executor.

An executor calls back into Python once per message: measured (`python -m bench.recorder`), 24
to 36 us of interpreter time per message on this 2-core host, against about 6 us for a loop
that takes each subscription's messages itself (serialized, as received) until none is left.
The subscriptions belong to a hidden node of their own (`_<recorder>_intake`) that no executor
spins, on the absolute names the recorder resolved (its remappings included), so the queue
of each is the DDS reader's history (its QoS depth) and nothing else.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

# (topic key, receive time ns, serialized message, publication sequence number or None)
Taken = tuple[str, int, bytes, "int | None"]


class Intake:
    """Raw subscriptions read by `take`, from any one thread."""

    def __init__(self, owner: Node) -> None:
        self.node = Node(
            f"_{owner.get_name()}_intake",
            namespace=owner.get_namespace(),
            context=owner.context,
            use_global_arguments=False,  # names come resolved by the owner
            enable_rosout=False,
            start_parameter_services=False,
        )
        self.subscriptions: dict[str, Subscription] = {}
        self._taps: tuple[tuple[str, Any, Any], ...] = ()  # replaced whole: read lock-free

    def add(self, key: str, resolved: str, msg_class: type, qos: QoSProfile) -> Subscription:
        """Subscribe to topic `resolved` (absolute), its messages taken as `key`'s."""
        sub = self.node.create_subscription(msg_class, resolved, _never, qos, raw=True)
        self.subscriptions[key] = sub
        self._taps = (*self._taps, (key, sub.handle, sub.msg_type))
        return sub

    def take(self, limit: int) -> list[Taken]:
        """Up to `limit` messages of every subscription, in receive order: each receive time
        is the middleware's (when DDS received it, wall clock), or now if it gives none."""
        out: list[Taken] = []
        for key, handle, msg_type in self._taps:
            out.extend(_take_all(key, handle, msg_type, limit - len(out)))
            if len(out) >= limit:
                break
        out.sort(key=_received)
        return out

    def destroy(self) -> None:
        """Destroy the intake node and its subscriptions."""
        self.node.destroy_node()


def _take_all(key: str, handle: Any, msg_type: Any, limit: int) -> Iterator[Taken]:
    with handle:
        for _ in range(limit):
            got = handle.take_message(msg_type, True)
            if got is None:
                return
            data, info = got
            yield (
                key,
                info.get("received_timestamp") or time.time_ns(),
                data,
                info.get("publication_sequence_number"),
            )


def _received(t: Taken) -> int:
    return t[1]


def _never(_msg: object) -> None:  # no executor calls it
    raise AssertionError("the intake's subscriptions are taken from, never called back")
