"""IntraProcessBus: composed nodes exchange messages without DDS, in order, none lost."""

import threading
import time

import pytest
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from slip_bringup.intra_process import IntraProcessBus, IntraProcessError
from std_msgs.msg import Int32, String

pytestmark = pytest.mark.ros


def make(ctx, name):
    return Node(name, context=ctx)


def test_raw_and_typed_subscribers_get_every_message_in_order(ros_context):
    src, relay, sink = (make(ros_context, n) for n in ("src", "relay", "sink"))
    pub = src.create_publisher(Int32, "/ipb/a", 10)
    relay_pub = relay.create_publisher(Int32, "/ipb/b", 10)
    got_typed, got_raw, got_b, order = [], [], [], []

    def on_a(msg):
        got_typed.append(msg.data)
        order.append(("a", msg.data))
        relay_pub.publish(Int32(data=msg.data * 10))  # nested publish: queued, not recursive
        order.append(("a-done", msg.data))

    relay.create_subscription(Int32, "/ipb/a", on_a, 10)
    sink.create_subscription(Int32, "/ipb/a", got_raw.append, 10, raw=True)

    def on_b(msg):
        got_b.append(msg.data)
        order.append(("b", msg.data))

    sink.create_subscription(Int32, "/ipb/b", on_b, 10)
    bus = IntraProcessBus()
    bus.compose([src, relay, sink])
    # the composed subscriptions left DDS
    assert not list(relay.subscriptions) and not list(sink.subscriptions)
    assert sorted(bus.topics()) == ["/ipb/a", "/ipb/b"]
    n = 2000  # deeper than any QoS history above: nothing may be dropped
    for i in range(n):
        pub.publish(Int32(data=i) if i % 2 else serialize_message(Int32(data=i)))
    assert got_typed == list(range(n))
    assert [deserialize_message(b, Int32).data for b in got_raw] == list(range(n))
    assert got_b == [10 * i for i in range(n)]
    # a callback finishes before the message it published is delivered (no nesting)
    assert order[:3] == [("a", 0), ("a-done", 0), ("b", 0)]
    assert bus.delivered() == {"/ipb/a": n, "/ipb/b": n}
    for node in (src, relay, sink):
        node.destroy_node()


def test_publish_from_another_thread_waits_for_the_owner(ros_context):
    src, sink = make(ros_context, "src2"), make(ros_context, "sink2")
    pub = src.create_publisher(Int32, "/ipb/c", 10)
    threads = []
    sink.create_subscription(Int32, "/ipb/c",
                             lambda m: threads.append((m.data, threading.get_ident())), 10)
    bus = IntraProcessBus()
    bus.compose([src, sink])
    msg = Int32(data=7)
    worker = threading.Thread(target=pub.publish, args=(msg,))
    worker.start()
    worker.join()
    msg.data = 8  # the publisher may reuse its message: the bus took a copy
    assert threads == []  # not delivered in the foreign thread
    assert bus.drain() == 1
    assert threads == [(7, threading.get_ident())]
    src.destroy_node()
    sink.destroy_node()


def test_outside_subscribers_still_get_the_topic_over_dds(ros_context):
    src, sink = make(ros_context, "src3"), make(ros_context, "sink3")
    pub = src.create_publisher(String, "/ipb/d", 10)
    inside = []
    sink.create_subscription(String, "/ipb/d", lambda m: inside.append(m.data), 10)
    bus = IntraProcessBus()
    bus.compose([src, sink])
    outside_node = make(ros_context, "outside3")  # not composed: a DDS subscriber
    outside = []
    outside_node.create_subscription(String, "/ipb/d", lambda m: outside.append(m.data), 10)
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(outside_node)
    deadline = time.monotonic() + 20
    while bus.external_subscribers(["/ipb/d"])["/ipb/d"] < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.6)  # the publisher's cached count of outside subscribers is refreshed
    for i in range(5):
        pub.publish(String(data=f"m{i}"))
    deadline = time.monotonic() + 20
    while len(outside) < 5 and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.1)
    assert inside == [f"m{i}" for i in range(5)]
    assert outside == [f"m{i}" for i in range(5)]
    ex.shutdown()
    for node in (src, sink, outside_node):
        node.destroy_node()


def test_one_topic_with_two_types_is_refused(ros_context):
    # DDS refuses two types on a topic inside one process; the player's inputs are not DDS
    a = make(ros_context, "a4")
    a.create_publisher(Int32, "/ipb/e", 10)
    with pytest.raises(IntraProcessError, match="two message types"):
        IntraProcessBus().compose([a], inputs=[("/ipb/e", String)])
    a.destroy_node()
