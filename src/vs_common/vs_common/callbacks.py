"""Callbacks that never take a node down (GuardedCallbacks), and the commands a lockstep sim's
resent frame is answered with (CommandAnswer)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.timer import Timer

from .stamps import from_stamp

if TYPE_CHECKING:
    _NodeMixin = Node  # what the mixin's super() calls reach: the node class beside it
else:
    _NodeMixin = object


class GuardedCallbacks(_NodeMixin):
    """Mixin for nodes: every subscription, timer and service callback is guarded.

    An exception in a callback is logged in one line (at most once a second per text) and the
    node keeps running. Without this, rclpy's EventsExecutor (7.1) hangs the process at full CPU
    on a callback exception, deaf even to SIGTERM.
    """

    def _guard(
        self, callback: Callable[..., Any], what: str, service: bool = False
    ) -> Callable[..., Any]:
        """`callback` (its result passed on) logging what it raises instead of raising."""

        def guarded(*args: object) -> object:
            try:
                return callback(*args)
            except Exception as exc:  # noqa: BLE001 - the boundary where errors become logs
                self.report("error", f"{what} failed: {type(exc).__name__}: {exc}")
                return args[-1] if service else None  # a service answers its default response

        return guarded

    def create_subscription(
        self, msg_type: Any, topic: str, callback: Callable[..., object], *args: Any, **kw: Any
    ) -> Subscription:
        return super().create_subscription(
            msg_type, topic, self._guard(callback, f"callback on {topic}"), *args, **kw
        )

    def create_timer(
        self, timer_period_sec: float, callback: Callable[..., object], *args: Any, **kw: Any
    ) -> Timer:
        return super().create_timer(timer_period_sec, self._guard(callback, "timer"), *args, **kw)

    def create_service(
        self, srv_type: Any, srv_name: str, callback: Callable[..., object], *args: Any, **kw: Any
    ) -> Service:
        return super().create_service(
            srv_type, srv_name, self._guard(callback, f"service {srv_name}"), *args, **kw
        )

    def report(self, level: str, text: str, period: float = 1.0, key: str | None = None) -> None:
        """Log `text` at `level` (a logger method's name) at most once per `period` s for
        each distinct `key` (default: the text; period 0: every time)."""
        import time

        last = self.__dict__.setdefault("_reported", {})
        now = time.monotonic()
        key = text if key is None else key
        if now - last.get(key, -math.inf) >= period:
            last[key] = now
            # one call site per level: rclpy's logger fixes the severity of each call site
            log = self.get_logger()
            if level == "error":
                log.error(text)
            elif level in ("warn", "warning"):
                log.warn(text)
            elif level == "info":
                log.info(text)
            else:
                getattr(log, level)(text)


class Stamped(Protocol):
    """A message with a std_msgs/Header (rclpy's messages are untyped: any of them fits)."""

    @property
    def header(self) -> Any: ...


class CommandAnswer:
    """Publishes commands stamped with their frame, and answers a frame the lockstep sim
    resends (same stamp: its command was lost) with the command already sent for it."""

    def __init__(self, publisher: Publisher) -> None:
        self.publisher = publisher
        self.last: Stamped | None = None

    def send(self, msg: Stamped) -> None:
        """Publish `msg` (header.stamp = its frame's) and remember it."""
        self.publisher.publish(msg)
        self.last = msg

    def repeated(self, stamp: float) -> bool:
        """True, and the command sent again, when `stamp` is the last command's frame."""
        if self.last is None or from_stamp(self.last.header.stamp) != stamp:
            return False
        self.publisher.publish(self.last)
        return True
