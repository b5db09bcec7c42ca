"""Intra-process delivery for nodes composed in one process (rclcpp's intra-process
communication, for rclpy, which has none).

When a container turns it on (`enable`), a message published on a topic that a node of the
same process subscribes to is handed to that subscription's callback as the very object
published: no serialisation, no DDS, no executor wake-up per hop. While a publisher of its
topic is in the process, such a subscription has no DDS reader (DDS would deliver the message
a second time; rclpy 7.1 tells no sender to filter by), so it counts in this process's
`count_subscribers` and `get_subscription_count` but is not seen from other processes, and it
does not hear publishers of the topic in other processes (the actuator still counts them as
`command_publishers`). Readers in other processes (the recorder) get the message through DDS
as before; a volatile topic with none matched sends nothing.

As with DDS, `publish` returns before any callback runs, and the callbacks run in the
executor's thread: messages are queued for each reader (keep-last, to its history depth) and
handed to the executor as a task, which runs them in order with what its callbacks publish,
a few hops deep (a chain of nodes runs in one task, with no wake-up between). A latched topic's
last message reaches a latched subscription made after it, when the executor runs. Raw
subscriptions, the parameter events and /rosout always go through DDS.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile
from rclpy.subscription import Subscription

if TYPE_CHECKING:
    _NodeMixin = Node  # what the mixin's super() calls reach: the node class beside it
else:
    _NodeMixin = object

ALWAYS_DDS = ("/parameter_events", "/rosout")


class LocalSubscription:
    """A subscription of a composed node: its callback, and its DDS reader while no
    publisher of its topic is in this process (then it is destroyed, and made again when the
    last such publisher goes)."""

    def __init__(
        self,
        node: Node,
        topic: str,
        callback: Callable[[Any], object],
        make_dds: Callable[[], Subscription],
        qos: QoSProfile | int = 1,
    ) -> None:
        self.node = node
        self.topic_name = topic
        self.callback = callback
        self.make_dds = make_dds
        self.depth = history_depth(qos)  # how many queued messages it keeps
        self.latched = (
            isinstance(qos, QoSProfile) and qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        )
        self.alive = True  # not destroyed
        self.dds: Subscription | None = None

    @property
    def local(self) -> bool:
        """Delivered in this process only (its DDS reader gone)."""
        return self.dds is None

    def get_publisher_count(self) -> int:
        return self.node.count_publishers(self.topic_name)

    def drop_dds(self) -> None:
        if self.dds is not None:
            self.node.destroy_subscription(self.dds)
            self.dds = None

    def restore_dds(self) -> None:
        if self.dds is None and self.alive:
            self.dds = self.make_dds()


class LocalPublisher:
    """A publisher of a composed node: `publish` hands the message to this process's
    subscriptions of the topic and, when readers elsewhere are matched (or the topic is
    latched), publishes it on DDS."""

    def __init__(self, bus: IntraProcess, dds: Publisher) -> None:
        self.bus = bus
        self.dds = dds
        self.topic_name = dds.topic_name
        self.latched = dds.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        self.last: Any = None  # a latched topic's last message, for a later subscription

    def publish(self, msg: Any) -> None:
        if not getattr(self.dds, "is_activated", True):  # a lifecycle publisher, inactive
            self.dds.publish(msg)  # which drops it, as without the bus
            return
        if self.latched:
            self.last = msg
            self.dds.publish(msg)
        elif self.dds.get_subscription_count():
            self.dds.publish(msg)
        self.bus.deliver(self.topic_name, msg)

    def get_subscription_count(self) -> int:
        return self.dds.get_subscription_count() + self.bus.local_count(self.topic_name)

    def __getattr__(self, name: str) -> Any:  # qos_profile, handle, topic, ...
        return getattr(self.dds, name)


class IntraProcess:
    """The process's intra-process bus: local publishers and subscriptions by resolved topic."""

    def __init__(self) -> None:
        self.publishers: dict[str, list[LocalPublisher]] = {}
        self.subscriptions: dict[str, list[LocalSubscription]] = {}
        self.queue: deque[tuple[LocalSubscription, Any, int]] = deque()  # reader, message, hops
        self.lock = threading.Lock()  # the queue and `pending`
        self.draining: int | None = None  # the thread of the drain running
        self.hop = 0  # the hops of the message whose callbacks run
        self.executor: Executor | None = None
        self.pending = False  # a drain is asked of the executor
        self.delivered = 0  # messages handed to a local callback
        self.queued = 0  # messages queued for one
        self.dropped = 0  # queued, then dropped unread for a newer one (history depth)

    # Registration (VsNode's create_* and destroy_* call these).
    def add_publisher(self, dds: Publisher) -> LocalPublisher:
        pub = LocalPublisher(self, dds)
        self.publishers.setdefault(pub.topic_name, []).append(pub)
        for sub in self.subscriptions.get(pub.topic_name, []):
            sub.drop_dds()  # a publisher here: DDS would deliver twice
        return pub

    def add_subscription(self, sub: LocalSubscription) -> LocalSubscription:
        """`sub` on the bus, with a DDS reader while no publisher of its topic is here."""
        topic = sub.topic_name
        if not self.publishers.get(topic):
            sub.restore_dds()
        self.subscriptions.setdefault(topic, []).append(sub)
        if sub.latched:  # what a latched topic keeps for a late reader, when the executor runs
            for pub in self.publishers.get(topic, []):
                if pub.last is not None:
                    self._queue(sub, pub.last, 0)
        return sub

    def remove(self, entity: LocalPublisher | LocalSubscription) -> None:
        if isinstance(entity, LocalSubscription):
            entity.alive = False
            if entity in self.subscriptions.get(entity.topic_name, []):
                self.subscriptions[entity.topic_name].remove(entity)
            return
        pubs = self.publishers.get(entity.topic_name, [])
        if entity in pubs:
            pubs.remove(entity)
        self._restore(entity.topic_name)

    def forget(self, node: Node) -> None:
        """A node is being destroyed: nothing is delivered to it any more, and a topic it
        was this process's only publisher of goes back to DDS for the others."""
        for subs in self.subscriptions.values():
            for sub in subs:
                sub.alive = sub.alive and sub.node is not node
            subs[:] = [s for s in subs if s.alive]
        mine = set(map(id, node.publishers))
        for topic, pubs in self.publishers.items():
            if any(id(p.dds) in mine for p in pubs):
                pubs[:] = [p for p in pubs if id(p.dds) not in mine]
                self._restore(topic)

    def _restore(self, topic: str) -> None:
        if not self.publishers.get(topic):
            for sub in self.subscriptions.get(topic, []):
                sub.restore_dds()

    def local_count(self, topic: str) -> int:
        """This process's subscriptions of `topic` delivered here only."""
        return sum(1 for s in self.subscriptions.get(topic, []) if s.local)

    def describe(self) -> str:
        """The topics delivered within the process, one phrase."""
        local = sorted(t for t in self.subscriptions if self.local_count(t))
        return ", ".join(local) if local else "no topic"

    # Delivery.
    def attach(self, executor: Executor) -> None:
        """Deliver through `executor` (rclpy 7.1's EventsExecutor supports no guard
        condition: the queue is handed to it as a task)."""
        self.executor = executor
        with self.lock:
            ask = bool(self.queue) and not self.pending
            self.pending = self.pending or ask
        if ask:
            executor.create_task(self.drain)

    def deliver(self, topic: str, msg: Any) -> None:
        """Queue `msg` for each of this process's subscriptions of `topic`: as with DDS,
        `publish` returns before any callback runs, and the callbacks run in the executor's
        thread."""
        subs = [s for s in self.subscriptions.get(topic, ()) if s.local]
        if not subs:
            return
        inside = self.draining == threading.get_ident()  # published by a callback of a drain
        for sub in subs:
            self._queue(sub, msg, self.hop + 1 if inside else 0, inside)

    def _queue(self, sub: LocalSubscription, msg: Any, hop: int, inside: bool = False) -> None:
        with self.lock:  # the frame clock's thread and the executor's both queue
            self.queued += 1
            self.queue.append((sub, msg, hop))
            self._bound(sub)
            # a drain running here takes what its callbacks queue, or asks for the rest
            ask = not inside and not self.pending and self.executor is not None
            self.pending = self.pending or ask
        if ask:
            cast(Executor, self.executor).create_task(self.drain)

    def _bound(self, sub: LocalSubscription) -> None:
        """At most `sub.depth` messages wait for `sub` (keep-last, as a DDS reader's history
        keeps them): a held executor catches up on the newest frame, not on every stale one."""
        waiting = [i for i, (s, _, _) in enumerate(self.queue) if s is sub]
        for i in reversed(waiting[: -sub.depth]):
            del self.queue[i]
            self.dropped += 1

    def drain(self) -> None:
        """The executor's thread: deliver the queue in order, with what the callbacks queue
        meanwhile up to CHAIN_HOPS hops from what was queued outside (a loop's image ->
        centroid -> command -> drive runs in one task); beyond, the rest goes to the next
        task, so the executor's timers and events run (a lockstep loop would never leave)."""
        with self.lock:
            self.pending = False  # from here a message queued elsewhere asks for a task
        self.draining = threading.get_ident()
        try:
            while (item := self._next()) is not None:
                sub, msg, self.hop = item
                if sub.alive and sub.local:
                    self.delivered += 1
                    sub.callback(msg)
        finally:
            self.draining, self.hop = None, 0
        with self.lock:
            ask = bool(self.queue) and not self.pending and self.executor is not None
            if ask:  # the rest afresh in the next task
                self.queue = deque((s, m, 0) for s, m, _ in self.queue)
                self.pending = True
        if ask:
            cast(Executor, self.executor).create_task(self.drain)

    def _next(self) -> tuple[LocalSubscription, Any, int] | None:
        """The queue's head, taken, if this drain follows it (at most CHAIN_HOPS hops)."""
        with self.lock:
            if self.queue and self.queue[0][2] <= CHAIN_HOPS:
                return self.queue.popleft()
            return None


KEEP_ALL_DEPTH = 1000  # a keep-all subscription's bound here
CHAIN_HOPS = 6  # a drain follows what its callbacks publish this many hops


def history_depth(qos: QoSProfile | int) -> int:
    """How many messages a subscription with `qos` keeps waiting (a bare int: a depth)."""
    if isinstance(qos, int):
        return max(qos, 1)
    if qos.history == HistoryPolicy.KEEP_ALL:
        return KEEP_ALL_DEPTH
    return max(qos.depth, 1)


BUS: IntraProcess | None = None


def enable() -> IntraProcess:
    """Turn intra-process delivery on for the nodes this process creates from now."""
    global BUS
    BUS = IntraProcess()
    return BUS


def disable() -> None:
    global BUS
    BUS = None


def bus_for(topic: str) -> IntraProcess | None:
    """The bus, when it is on and `topic` may use it."""
    return BUS if BUS is not None and topic not in ALWAYS_DDS else None


class IntraProcessNode(_NodeMixin):
    """Mixin for nodes: publishers and subscriptions on the process's bus when it is on
    (before rclpy's Node in the bases; GuardedCallbacks before it guards the callbacks)."""

    def create_publisher(self, msg_type: Any, topic: str, *args: Any, **kw: Any) -> Publisher:
        return _on_bus(super().create_publisher(msg_type, topic, *args, **kw))

    def create_lifecycle_publisher(self, *args: Any, **kw: Any) -> Publisher:
        # rclpy's LifecycleNode makes it with Node.create_publisher, past the override above
        return _on_bus(super().create_lifecycle_publisher(*args, **kw))  # type: ignore[misc]

    def create_subscription(
        self, msg_type: Any, topic: str, callback: Callable[..., Any], *args: Any, **kw: Any
    ) -> Subscription:
        name = self.resolve_topic_name(topic) if BUS is not None else topic
        bus = bus_for(name)
        if bus is None or kw.get("raw"):
            return super().create_subscription(msg_type, topic, callback, *args, **kw)

        def make() -> Subscription:
            return super(IntraProcessNode, self).create_subscription(
                msg_type, topic, callback, *args, **kw
            )

        qos = args[0] if args else kw.get("qos_profile", 1)
        sub = LocalSubscription(self, name, callback, make, qos)
        return cast(Subscription, bus.add_subscription(sub))

    def destroy_subscription(self, subscription: Subscription) -> bool:
        if isinstance(subscription, LocalSubscription):
            if BUS is not None:
                BUS.remove(subscription)
            subscription.drop_dds()
            return True
        return super().destroy_subscription(subscription)

    def destroy_lifecycle_publisher(self, publisher: Publisher) -> bool:
        if isinstance(publisher, LocalPublisher):
            if BUS is not None:
                BUS.remove(publisher)
            publisher = publisher.dds
        return super().destroy_lifecycle_publisher(publisher)  # type: ignore[misc]

    def destroy_publisher(self, publisher: Publisher) -> bool:
        if isinstance(publisher, LocalPublisher):
            if BUS is not None:
                BUS.remove(publisher)
            return super().destroy_publisher(publisher.dds)
        return super().destroy_publisher(publisher)

    def count_subscribers(self, topic_name: str) -> int:
        n = super().count_subscribers(topic_name)
        return n if BUS is None else n + BUS.local_count(self.resolve_topic_name(topic_name))

    def destroy_node(self) -> None:
        if BUS is not None:
            BUS.forget(self)
        super().destroy_node()


def _on_bus(pub: Publisher) -> Publisher:
    bus = bus_for(pub.topic_name)
    return pub if bus is None else cast(Publisher, bus.add_publisher(pub))
