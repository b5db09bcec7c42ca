"""vs_common.intra_process: nodes of one process deliver to one another without DDS."""

import threading
import time

import pytest
import rclpy
from geometry_msgs.msg import PointStamped
from std_msgs.msg import String

from vs_common import intra_process
from vs_common.node import VsNode
from vs_common.qos import profile


@pytest.fixture
def context():
    bus = intra_process.enable()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=231)
    try:
        yield ctx, bus
    finally:
        intra_process.disable()
        rclpy.try_shutdown(context=ctx)


def _node(name, ctx):
    return VsNode(name, context=ctx)


def _executor(ctx, bus, *nodes):
    executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
    bus.attach(executor)
    for n in nodes:
        executor.add_node(n)
    return executor


def test_a_message_reaches_the_subscriber_in_the_process_as_the_object_published(context):
    ctx, bus = context
    sub_node, pub_node = _node("reader", ctx), _node("writer", ctx)
    got = []
    # the subscription first: its DDS reader goes when the publisher appears
    sub = sub_node.create_subscription(PointStamped, "tracker/centroid", got.append, 1)
    assert sub_node.count_publishers("/tracker/centroid") == 0
    pub = pub_node.create_publisher(PointStamped, "tracker/centroid", 1)
    assert sub.local
    # counted in this process (the sim waits for it), not as a DDS reader
    assert pub.get_subscription_count() == 1
    assert pub_node.count_subscribers("tracker/centroid") == 1
    assert rclpy.node.Node.count_subscribers(pub_node, "tracker/centroid") == 0
    executor = _executor(ctx, bus, sub_node, pub_node)
    msg = PointStamped()
    pub.publish(msg)
    assert got == []  # as with DDS: publish returns before the callback runs
    executor.spin_once(timeout_sec=1.0)
    assert got == [msg] and got[0] is msg
    # a subscription made later is local from the start
    later = []
    sub_node.create_subscription(PointStamped, "/tracker/centroid", later.append, 1)
    pub.publish(msg)
    executor.spin_once(timeout_sec=1.0)
    assert len(got) == 2 and later == [msg]
    executor.shutdown()


def test_a_chain_of_nodes_runs_in_one_task_in_the_order_published(context):
    """image -> tracker -> centroid -> controller: what a callback publishes is delivered
    after the callback returned, in the same task."""
    ctx, bus = context
    cam, trk, ctl = _node("sim", ctx), _node("tracker", ctx), _node("controller", ctx)
    order = []
    image = cam.create_publisher(PointStamped, "camera/image_raw", 1)
    centroid = trk.create_publisher(PointStamped, "tracker/centroid", 1)

    def on_image(msg):
        centroid.publish(msg)
        order.append("tracker")  # before the controller's: publish did not run it

    trk.create_subscription(PointStamped, "camera/image_raw", on_image, 1)
    ctl.create_subscription(PointStamped, "tracker/centroid", lambda m: order.append("ctl"), 1)
    executor = _executor(ctx, bus, cam, trk, ctl)
    image.publish(PointStamped())
    executor.spin_once(timeout_sec=1.0)
    assert order == ["tracker", "ctl"]
    executor.shutdown()


@pytest.mark.parametrize("events", [True, False])
def test_a_message_published_in_another_thread_waits_for_the_executor(context, events):
    from rclpy.experimental import EventsExecutor

    ctx, bus = context
    a, b = _node("a", ctx), _node("b", ctx)
    got = []
    pub = a.create_publisher(PointStamped, "camera/x", 1)
    b.create_subscription(PointStamped, "camera/x", lambda m: got.append(threading.get_ident()), 1)
    single = rclpy.executors.SingleThreadedExecutor
    executor = EventsExecutor(context=ctx) if events else single(context=ctx)
    bus.attach(executor)
    executor.add_node(a)
    executor.add_node(b)
    thread = threading.Thread(target=pub.publish, args=(PointStamped(),))
    thread.start()
    thread.join()
    assert got == [] and bus.queued == 1
    executor.spin_once(timeout_sec=1.0)
    assert got == [threading.get_ident()]  # in the executor's thread, not the publisher's
    executor.shutdown()


def test_readers_in_other_processes_still_get_it_through_dds(context):
    """A raw subscription (the recorder's) is always a DDS reader: the publisher sends."""
    ctx, bus = context
    a, rec = _node("a", ctx), _node("recorder", ctx)
    pub = a.create_publisher(String, "vs/topic", 10)
    raw = []
    rec.create_subscription(String, "vs/topic", raw.append, 10, raw=True)
    executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
    executor.add_node(a)
    executor.add_node(rec)
    for _ in range(50):  # matching is asynchronous
        if pub.get_subscription_count():
            break
        executor.spin_once(timeout_sec=0.02)
    pub.publish(String(data="hello"))
    for _ in range(50):
        if raw:
            break
        executor.spin_once(timeout_sec=0.02)
    assert len(raw) == 1 and isinstance(raw[0], bytes)
    executor.shutdown()


def test_a_volatile_topic_nobody_reads_elsewhere_is_not_sent_and_a_latched_one_is(context):
    ctx, bus = context
    a = _node("a", ctx)
    volatile = a.create_publisher(String, "vs/v", 1)
    latched = a.create_publisher(String, "vs/l", profile("latched"))
    sent = []
    volatile.dds.publish = sent.append
    latched.dds.publish = sent.append
    volatile.publish(String(data="v"))
    latched.publish(String(data="l"))
    assert [m.data for m in sent] == ["l"]


def test_a_destroyed_node_gets_nothing_and_a_failing_callback_is_guarded(context):
    ctx, bus = context
    a, b, c = _node("a", ctx), _node("b", ctx), _node("c", ctx)
    pub = a.create_publisher(PointStamped, "t", 1)
    got = []
    b.create_subscription(PointStamped, "t", got.append, 1)
    c.create_subscription(PointStamped, "t", lambda m: 1 / 0, 1)
    executor = _executor(ctx, bus, a, b, c)
    pub.publish(PointStamped())  # c's error is logged, b still gets it
    executor.spin_once(timeout_sec=1.0)
    assert len(got) == 1
    executor.remove_node(b)
    b.destroy_node()
    pub.publish(PointStamped())
    executor.spin_once(timeout_sec=0.2)
    assert len(got) == 1
    executor.shutdown()


def test_off_the_bus_nothing_changes():
    intra_process.disable()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=231)
    try:
        node = _node("plain", ctx)
        pub = node.create_publisher(PointStamped, "t", 1)
        sub = node.create_subscription(PointStamped, "t", lambda m: None, 1)
        assert type(pub) is rclpy.publisher.Publisher
        assert type(sub) is rclpy.subscription.Subscription
    finally:
        rclpy.try_shutdown(context=ctx)


def test_an_inactive_lifecycle_publisher_delivers_nothing(context):
    """The actuator's drive is a lifecycle publisher: inactive, it sends nothing, as on DDS."""
    from rclpy.lifecycle import LifecycleNode

    from vs_common.intra_process import IntraProcessNode

    class Managed(IntraProcessNode, LifecycleNode):
        pass

    ctx, bus = context
    act, sim = Managed("actuator", context=ctx), _node("sim", ctx)
    got = []
    sim.create_subscription(PointStamped, "sim/drive", got.append, 5)
    pub = act.create_lifecycle_publisher(PointStamped, "sim/drive", 1)
    executor = _executor(ctx, bus, act, sim)
    pub.publish(PointStamped())
    executor.spin_once(timeout_sec=0.2)
    assert got == [] and bus.queued == 0
    act.trigger_configure()
    act.trigger_activate()
    pub.publish(PointStamped())
    executor.spin_once(timeout_sec=1.0)
    assert len(got) == 1
    executor.shutdown()


def test_a_subscription_made_after_a_latched_message_gets_it_when_the_executor_runs(context):
    ctx, bus = context
    act, ctl = _node("actuator", ctx), _node("controller", ctx)
    pub = act.create_publisher(String, "actuator/state", profile("latched"))
    pub.publish(String(data="active"))
    got = []
    ctl.create_subscription(String, "actuator/state", got.append, profile("latched"))
    assert got == []  # not inside the node's constructor
    executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
    bus.attach(executor)
    executor.add_node(act)
    executor.spin_once(timeout_sec=1.0)
    assert [m.data for m in got] == ["active"]
    executor.shutdown()


def test_a_held_executor_finds_only_the_newest_messages_its_history_keeps(context):
    """Keep-last, as DDS: depth 2 keeps the last two of five queued while the executor was
    held; the rest are counted as dropped."""
    ctx, bus = context
    a, b = _node("a", ctx), _node("b", ctx)
    pub = a.create_publisher(PointStamped, "camera/x", 1)
    got = []
    b.create_subscription(PointStamped, "camera/x", lambda m: got.append(m.point.x), 2)
    executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
    bus.attach(executor)
    executor.add_node(a)

    def burst():
        for k in range(5):
            msg = PointStamped()
            msg.point.x = float(k)
            pub.publish(msg)

    thread = threading.Thread(target=burst)
    thread.start()
    thread.join()
    executor.spin_once(timeout_sec=1.0)
    assert got == [3.0, 4.0] and bus.dropped == 3
    executor.shutdown()


def test_an_endless_chain_leaves_the_executor_to_its_timers(context):
    """A lockstep loop publishes its next frame from its drive's callback: the task ends
    after CHAIN_HOPS hops and the executor runs a due timer before the next one."""
    from vs_common.intra_process import CHAIN_HOPS

    ctx, bus = context
    a = _node("a", ctx)
    pub = a.create_publisher(PointStamped, "t", 1)
    hops = []
    a.create_subscription(PointStamped, "t", lambda m: (hops.append(1), pub.publish(m)), 1)
    ticks = []
    a.create_timer(0.001, lambda: ticks.append(len(hops)))
    executor = _executor(ctx, bus, a)
    pub.publish(PointStamped())
    executor.spin_once(timeout_sec=0.1)
    assert len(hops) == CHAIN_HOPS + 1  # the task ended, the chain waits in the queue
    deadline = time.monotonic() + 2.0
    while not ticks and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    assert ticks and ticks[0] > CHAIN_HOPS  # the timer ran while the chain went on
    executor.shutdown()


@pytest.mark.parametrize("events", [True, False])
def test_a_thread_publishing_while_the_executor_drains_loses_nothing_uncounted(context, events):
    """Every message is delivered in order or counted as dropped for a newer one."""
    from rclpy.experimental import EventsExecutor

    ctx, bus = context
    a, b = _node("a", ctx), _node("b", ctx)
    pub = a.create_publisher(PointStamped, "camera/x", 1)
    got = []
    b.create_subscription(PointStamped, "camera/x", lambda m: got.append(m.point.x), 5)
    if events:
        executor = EventsExecutor(context=ctx)
        bus.attach(executor)
        executor.add_node(a)
        executor.add_node(b)
    else:
        executor = _executor(ctx, bus, a, b)
    sent = 3000

    def produce():
        for k in range(sent):
            msg = PointStamped()
            msg.point.x = float(k)
            pub.publish(msg)

    thread = threading.Thread(target=produce)
    thread.start()
    deadline = time.monotonic() + 20.0
    while (thread.is_alive() or bus.queue) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    thread.join()
    assert got == sorted(got) and got[-1] == sent - 1
    assert len(got) + bus.dropped == sent
    executor.shutdown()


def test_each_reader_keeps_its_own_history(context):
    """Depth 1 and depth 3 on one topic: a held executor finds the newest one for the first
    and the newest three for the second (DDS keeps a history per reader)."""
    ctx, bus = context
    a, b, c = _node("a", ctx), _node("b", ctx), _node("c", ctx)
    pub = a.create_publisher(PointStamped, "actuator/encoder", 1)
    one, three = [], []
    b.create_subscription(PointStamped, "actuator/encoder", lambda m: one.append(m.point.x), 1)
    c.create_subscription(PointStamped, "actuator/encoder", lambda m: three.append(m.point.x), 3)
    for k in range(5):  # before the executor runs
        msg = PointStamped()
        msg.point.x = float(k)
        pub.publish(msg)
    executor = _executor(ctx, bus, a, b, c)
    executor.spin_once(timeout_sec=1.0)
    assert one == [4.0] and three == [2.0, 3.0, 4.0] and bus.dropped == 4 + 2
    executor.shutdown()


def test_a_late_latched_reader_gets_the_last_message_once_and_a_volatile_one_not(context):
    ctx, bus = context
    act, ctl, mon, plain = (_node(n, ctx) for n in ("actuator", "controller", "monitor", "p"))
    pub = act.create_publisher(String, "actuator/state", profile("latched"))
    early = []
    ctl.create_subscription(String, "actuator/state", early.append, profile("latched"))
    pub.publish(String(data="active"))  # queued for the controller
    late, volatile = [], []
    mon.create_subscription(String, "actuator/state", late.append, profile("latched"))
    plain.create_subscription(String, "actuator/state", volatile.append, 1)
    executor = _executor(ctx, bus, act, ctl, mon, plain)
    for _ in range(3):
        executor.spin_once(timeout_sec=0.1)
    assert [m.data for m in early] == ["active"] and [m.data for m in late] == ["active"]
    assert volatile == []
    executor.shutdown()


def test_a_topic_whose_last_publisher_here_goes_is_heard_through_dds_again(context):
    ctx, bus = context
    a, b = _node("a", ctx), _node("b", ctx)
    pub = a.create_publisher(PointStamped, "control/command", 1)
    sub = b.create_subscription(PointStamped, "control/command", lambda m: None, 1)
    assert sub.local
    a.destroy_publisher(pub)
    assert not sub.local and sub.dds is not None
