"""Intra-process transport for rclpy nodes composed in one process (rclcpp's idea, in Python).

rclpy has no intra-process communication: two nodes of one process still exchange every
message through the rmw/DDS layer, which costs ~50 us of CPU per received message here
(bench/bench_e2e_callback_cost.py). A 1 kHz SlipGuard bag carries ~16,000 raw sensor messages
per second, so the DDS hops alone take most of a core at real time and make a fast replay
impossible on a small wearable computer. :class:`IntraProcessBus` connects the publishers
and subscriptions of nodes created in the same process directly:

* a subscription whose topic has a publisher in the process (or that the in-process bag
  player feeds) is taken out of DDS (``destroy_subscription``) and its callback is called by
  the bus with what the publisher published, converted to what the subscription expects
  (serialized bytes for ``raw=True`` subscriptions, a message object otherwise);
* a publisher of such a topic delivers to the in-process callbacks and still publishes to
  DDS when outside subscribers are matched (a Foxglove bridge, a recorder in another
  process), so the graph stays observable;
* taps (:meth:`IntraProcessBus.add_tap`) see every message published in the process as
  CDR bytes: the in-process recorder of ``slip_pipeline replay``.

Delivery is FIFO through one queue, in the thread that owns the bus (the executor's): a
publish from inside a callback queues the message and returns; the outermost publish drains
the queue. So callbacks never nest, run one at a time as under the EventsExecutor, and
nothing is dropped (no QoS depth: a queue only grows while a single publish fans out).
A publish from another thread (a python-can Notifier, a device-simulation loop) is handed
over through a thread-safe queue and delivered at the next :meth:`IntraProcessBus.drain`
in the owner thread, so node callbacks keep their single-threaded execution.
"""

from __future__ import annotations

import collections
import queue
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.serialization import deserialize_message, serialize_message

#: a tap: (topic, type of the publisher, CDR bytes) for every message published in-process
Tap = Callable[[str, type, bytes], None]

#: how long a publisher's count of outside (DDS) subscribers is trusted [s]
EXTERNAL_COUNT_TTL_S = 0.5


class IntraProcessError(RuntimeError):
    """The nodes cannot be composed (a topic with two message types, a bus used twice)."""


@dataclass
class _Endpoint:
    """One in-process subscription: its callback and the representation it takes."""

    node: str
    callback: Callable[[Any], Any]
    msg_type: type
    raw: bool
    cpu_s: float = 0.0  # thread CPU time in the callback (with IntraProcessBus.timing)
    calls: int = 0


@dataclass
class _Topic:
    """A composed topic: its in-process subscriptions and its message type."""

    name: str
    msg_type: type
    endpoints: list[_Endpoint] = field(default_factory=list)
    delivered: int = 0


class _Outgoing:
    """The publish() that replaces a composed publisher's: bus first, then DDS if watched."""

    def __init__(self, bus: IntraProcessBus, topic: str, publisher: Publisher,
                 dds_publish: Callable[[Any], None]) -> None:
        self.bus, self.topic, self.publisher = bus, topic, publisher
        self.dds_publish = dds_publish
        self._external = 0
        self._checked = -1e9

    def external_subscribers(self) -> int:
        """Matched DDS subscribers (none of them in this process), refreshed every 0.5 s."""
        now = time.monotonic()
        if now - self._checked > EXTERNAL_COUNT_TTL_S:
            self._external = self.publisher.get_subscription_count()
            self._checked = now
        return self._external

    def __call__(self, msg: Any) -> None:
        msg_type: Any = self.publisher.msg_type
        if not isinstance(msg, (bytes, msg_type)):
            raise TypeError(f"{self.topic}: expected {msg_type.__name__} or bytes, got "
                            f"{type(msg).__name__}")
        if self.external_subscribers():
            self.dds_publish(msg)
        self.bus.publish(self.topic, msg_type, msg)


class IntraProcessBus:
    """Direct message delivery between the nodes of one process (see the module docstring)."""

    def __init__(self) -> None:
        self._topics: dict[str, _Topic] = {}
        self._queue: collections.deque[tuple[str, type, Any]] = collections.deque()
        self._foreign: queue.SimpleQueue[tuple[str, type, Any]] = queue.SimpleQueue()
        self._draining = False
        self._owner = threading.get_ident()
        self._taps: list[Tap] = []
        self._outgoing: dict[str, list[_Outgoing]] = {}
        self.published: collections.Counter[str] = collections.Counter()
        #: measure the thread CPU time of every subscriber callback (cost_table)
        self.timing = False

    # -- composition --------------------------------------------------------------------------
    def compose(self, nodes: Sequence[Node], inputs: Iterable[tuple[str, type]] = (),
                tap_all: bool = False) -> None:
        """Connect the nodes' publishers and subscriptions in this process.

        Call it after the nodes are created and before they are added to an executor, in the
        thread that will spin them (the owner of the bus).

        Args:
            nodes: the composed nodes.
            inputs: (topic, message type) that something in this process publishes through
                :meth:`publish` (the in-process bag player); their subscriptions are composed
                too.
            tap_all: compose every publisher, also those with no in-process subscriber, so
                that the taps see every message (the in-process recorder).
        """
        if self._topics or self._outgoing:
            raise IntraProcessError("an IntraProcessBus composes one set of nodes, once")
        self._owner = threading.get_ident()
        types: dict[str, type] = dict(inputs)
        for node in nodes:
            for pub in node.publishers:
                self._check_type(types, pub.topic_name, _type_of(pub))
        for node in nodes:
            for sub in list(node.subscriptions):
                name = sub.topic_name
                if name not in types:
                    continue  # fed from outside the process: stays on DDS
                self._check_type(types, name, _type_of(sub))
                topic = self._topics.setdefault(name, _Topic(name, types[name]))
                topic.endpoints.append(_Endpoint(node.get_fully_qualified_name(),
                                                 sub.callback, _type_of(sub), bool(sub.raw)))
                node.destroy_subscription(sub)
        for node in nodes:
            for pub in node.publishers:
                name = pub.topic_name
                if name not in self._topics and not tap_all:
                    continue
                self._topics.setdefault(name, _Topic(name, _type_of(pub)))
                out = _Outgoing(self, name, pub, pub.publish)
                # an instance attribute shadows Publisher.publish for this publisher only
                pub.publish = out  # type: ignore[method-assign]
                self._outgoing.setdefault(name, []).append(out)

    @staticmethod
    def _check_type(types: dict[str, type], name: str, msg_type: type) -> None:
        known = types.setdefault(name, msg_type)
        if known is not msg_type:
            raise IntraProcessError(
                f"topic {name} is used with two message types ({known.__module__}."
                f"{known.__name__} and {msg_type.__module__}.{msg_type.__name__}): fix the "
                "remapping of one of the nodes")

    def add_tap(self, tap: Tap) -> None:
        """Call ``tap(topic, msg_type, cdr_bytes)`` for every message published in-process."""
        self._taps.append(tap)

    def topics(self) -> dict[str, list[str]]:
        """Composed topic -> fully qualified names of its in-process subscribers."""
        return {t.name: [e.node for e in t.endpoints] for t in self._topics.values()}

    def external_subscribers(self, topics: Iterable[str]) -> dict[str, int]:
        """Topic -> DDS subscribers (outside this process) matched by its composed publishers."""
        out: dict[str, int] = {}
        for t in topics:
            pubs = self._outgoing.get(t, [])
            out[t] = max((o.publisher.get_subscription_count() for o in pubs), default=0)
        return out

    def delivered(self) -> dict[str, int]:
        """Composed topic -> messages delivered to its in-process subscribers (per message)."""
        return {t.name: t.delivered for t in self._topics.values()}

    # -- delivery -----------------------------------------------------------------------------
    def publish(self, topic: str, msg_type: type, msg: Any) -> None:
        """Deliver ``msg`` (a message object or its CDR bytes) to the topic's subscribers.

        From the owner thread the message is delivered before the outermost publish returns;
        from any other thread it waits for the next :meth:`drain` of the owner. A message
        object that cannot be delivered at once (a publish from inside a callback, or from
        another thread) is serialized first, so the publisher may reuse the object.
        """
        if threading.get_ident() != self._owner:
            self._foreign.put((topic, msg_type, _frozen(msg)))
            return
        if self._draining:
            self._queue.append((topic, msg_type, _frozen(msg)))
            return
        self._queue.append((topic, msg_type, msg))
        self.drain()

    def drain(self) -> int:
        """Deliver everything queued (also what other threads handed over); the count."""
        if self._draining or threading.get_ident() != self._owner:
            return 0
        self._draining = True
        n = 0
        try:
            while True:
                while not self._foreign.empty():
                    self._queue.append(self._foreign.get_nowait())
                if not self._queue:
                    return n
                topic, msg_type, msg = self._queue.popleft()
                self._deliver(topic, msg_type, msg)
                n += 1
        finally:
            self._draining = False

    def _deliver(self, name: str, msg_type: type, msg: Any) -> None:
        self.published[name] += 1
        topic = self._topics.get(name)
        data: bytes | None = msg if isinstance(msg, bytes) else None
        obj: Any = None if data is not None else msg
        if self._taps:
            if data is None:
                data = serialize_message(obj)
            for tap in self._taps:
                tap(name, msg_type, data)
        if topic is None:
            return
        for ep in topic.endpoints:
            if ep.raw:
                if data is None:
                    data = serialize_message(obj)
                arg = data
            else:
                if obj is None:
                    assert data is not None
                    obj = deserialize_message(data, ep.msg_type)
                arg = obj
            if self.timing:
                t0 = time.thread_time()
                ep.callback(arg)
                ep.cpu_s += time.thread_time() - t0  # includes what it published
                ep.calls += 1
            else:
                ep.callback(arg)
        topic.delivered += 1

    def cost_table(self) -> list[tuple[str, str, int, float]]:
        """(topic, subscriber, calls, CPU s) per endpoint, most expensive first (timing on).

        A callback's time includes the deliveries of what it published only when they ran
        nested, which the bus never does: each row is the callback's own work.
        """
        rows = [(t.name, e.node, e.calls, e.cpu_s) for t in self._topics.values()
                for e in t.endpoints]
        return sorted(rows, key=lambda r: -r[3])


def _type_of(endpoint: Any) -> type:
    """The message class of a publisher or subscription."""
    msg_type: type = endpoint.msg_type
    return msg_type


def _frozen(msg: Any) -> bytes:
    """The CDR bytes of a message (bytes stay as they are)."""
    return msg if isinstance(msg, bytes) else bytes(serialize_message(msg))
