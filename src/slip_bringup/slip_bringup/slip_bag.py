"""``slip_bag``: info, record and play ROS 2 MCAP bags (rosbag2-compatible) without ``ros2 bag``.

Usage::

    slip_bag info BAG
    slip_bag record -o OUT.mcap (--all | TOPIC ...) [--duration S]
    slip_bag play BAG [--rate R] [--loop [--loop-gap S | --no-shift]] [--start-offset S]
                      [--topics T ...] [--clock [HZ]]
                      [--fast] [--follow TOPIC ... [--window S]]
                      [--wait-for-subscribers N | --wait-for TOPIC=N ...]

ROS arguments go after ``--ros-args`` as for any node (``--ros-args -p use_sim_time:=true``).

QoS (documented contract):

* ``play`` publishes every topic with **reliable, volatile, keep-last depth 1000** by default
  (``--keep-all`` for keep-all history, ``--qos sensor-data`` for best-effort depth 5 like a
  raw sensor driver). ``--fast`` publishes with keep-all history as fast as it can and
  waits at the end until the subscribers have acknowledged everything
  (``Publisher.wait_for_all_acked``): a reliable subscriber with keep-all history, or one
  that keeps up, loses nothing.
  A keep-last subscriber acknowledges on *reception*, not when its callback has run, so a
  flood still overflows the history of a node that falls behind: ``--follow TOPIC`` closes
  the loop on the graph's outputs instead (at most ``--window`` of bag time in flight ahead
  of the newest output stamp), the lossless way to replay "as fast as the graph goes".
  /clock is published with the same QoS.
* ``record`` subscribes with **reliable, keep-all** history (best-effort if any publisher of
  the topic only offers best-effort, transient-local if all publishers offer it, as rosbag2
  adapts its request), takes the serialized bytes (``raw=True``) and writes them unchanged.

Loop: ``--loop`` plays the bag again and again; every pass is shifted in time by the played
span plus ``--loop-gap`` (default 1 ms): log times, /clock and the header stamps of every
message whose first field is a std_msgs/Header, so time never jumps back (nodes see one
long recording, not a restart). Stamps nested deeper (e.g. LegImu's per-sample stamps) are
not rewritten: a warning names such topics. ``--no-shift`` replays the same stamps every
pass (rosbag2's loop; the ingest aligners treat the jump back as a time reset).

Timing: ``play`` publishes from a dedicated thread (the main thread) that sleeps until each
message is due (``log_time`` scaled by ``--rate``), while an EventsExecutor spins the
node in the background; ``record`` spins an executor (``--executor``) whose subscription callbacks
share one mutually exclusive group (so writes keep arrival order). Both stop cleanly on
SIGINT/SIGTERM; ``record`` then closes the file (summary written) and prints what it wrote. A
``record`` that is killed outright still leaves a readable file: chunks are flushed to disk
every ``--flush-period`` seconds.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import re
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from slip_bringup.bag_io import BagReader, BagWriter, message_class
from slip_bringup.core.bag_errors import BagError
from slip_bringup.core.playback import (
    NS_PER_S,
    PlaybackTimeline,
    Progress,
    format_info,
    lateness_summary,
    loop_pass_ns,
    missing_subscribers,
    parse_wait_for,
    record_topic_wanted,
    shift_header_stamp,
    validate_clock_hz,
    validate_rate,
    wanted_subscribers,
)
from slip_bringup.core.qos import QosProfile
from slip_bringup.core.realtime import collect_before_threads, freeze_startup_heap
from slip_bringup.core.stop_flag import StopFlag

PLAY_DEPTH = 1000


def _log(msg: str) -> None:
    print(f"[slip_bag] {msg}", file=sys.stderr, flush=True)


_FASTDDS_WRITER_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="slip_bag_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>{nanosec}</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""


def _fast_heartbeats(period_s: float) -> None:
    """Shorten Fast DDS writer heartbeats (default 3 s) for this process only.

    Reliable readers acknowledge on heartbeats, so ``wait_for_all_acked`` (end of play)
    otherwise takes up to 3 s. Skipped when the user set a Fast DDS profiles file or another
    RMW implementation.
    """
    import os
    import tempfile

    if os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") not in (
        "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp"
    ):
        return
    if os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or os.environ.get(
        "FASTDDS_DEFAULT_PROFILES_FILE"
    ):
        return
    fd, name = tempfile.mkstemp(prefix="slip_bag_fastdds_", suffix=".xml")
    with os.fdopen(fd, "w") as f:
        f.write(_FASTDDS_WRITER_PROFILE.format(nanosec=int(period_s * NS_PER_S)))
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = name
    import atexit
    import contextlib

    def remove() -> None:
        with contextlib.suppress(OSError):
            os.unlink(name)

    atexit.register(remove)


def _init_rclpy(ros_args: list[str]) -> Any:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.context.Context()
    rclpy.init(args=ros_args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    return context


# ---------------------------------------------------------------------------------------------
# info
# ---------------------------------------------------------------------------------------------


def cmd_info(args: argparse.Namespace) -> int:
    """``slip_bag info``: topics, types, counts, duration, rates, metadata, damage."""
    try:
        reader = BagReader(args.bag)
    except (BagError, OSError) as err:
        _log(f"error: {err}")
        return 2
    per_topic: dict[str, tuple[int, int, int]] | None = None
    if not args.summary_only:
        progress = Progress("info (reading every chunk)", reader.message_count,
                            enabled=not args.quiet)
        per_topic = {}
        for n, m in enumerate(reader.raw.iter_raw(), start=1):
            c = per_topic.get(m.topic)
            per_topic[m.topic] = (
                (1, m.log_time_ns, m.log_time_ns)
                if c is None
                else (c[0] + 1, min(c[1], m.log_time_ns), max(c[2], m.log_time_ns))
            )
            if n % 5000 == 0:
                progress.update(n)
    print(
        format_info(
            str(reader.path),
            reader.path.stat().st_size,
            reader.header,
            reader.topics(),
            per_topic,
            reader.start_ns,
            reader.end_ns,
            reader.metadata(),
            reader.damage,
            reader.raw.indexed,
        )
    )
    return 1 if reader.damage else 0


# ---------------------------------------------------------------------------------------------
# record
# ---------------------------------------------------------------------------------------------


def _qos_from_endpoint(profile: Any) -> QosProfile:
    def dur(d: Any) -> tuple[int, int]:
        ns = int(d.nanoseconds)
        return ns // NS_PER_S, ns % NS_PER_S

    return QosProfile(
        history=profile.history.name.lower(),
        depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline=dur(profile.deadline),
        lifespan=dur(profile.lifespan),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration=dur(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def _make_recorder(
    writer: BagWriter,
    explicit: list[str] | None,
    exclude: re.Pattern[str] | None,
    include_hidden: bool,
    context: Any,
    flush_period_s: float,
) -> Any:
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    class Recorder(Node):  # type: ignore[misc]
        """Subscribes topics (raw bytes) as they appear and writes them to the bag."""

        def __init__(self) -> None:
            super().__init__("slip_bag", context=context)
            self.writes_group = MutuallyExclusiveCallbackGroup()
            self.graph_group = MutuallyExclusiveCallbackGroup()
            self.subscribed: dict[str, Any] = {}
            self.warned: set[str] = set()
            self.lock = threading.Lock()
            self.errors: list[str] = []
            self.last_write = time.monotonic()
            # steady clock: with use_sim_time these must run before /clock starts
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(0.1, self.discover, callback_group=self.graph_group, clock=steady)
            self.create_timer(
                flush_period_s, writer.flush, callback_group=self.graph_group, clock=steady
            )
            self.discover()

        def discover(self) -> None:
            for topic, types in self.get_topic_names_and_types():
                if topic in self.subscribed or not record_topic_wanted(
                    topic, explicit, exclude, include_hidden
                ):
                    continue
                if len(types) != 1:
                    self.warn_once(topic, f"{topic} has several types {types}: not recorded")
                    continue
                self.subscribe(topic, types[0])

        def warn_once(self, key: str, text: str) -> None:
            if key not in self.warned:
                self.warned.add(key)
                _log(f"warning: {text}")

        def subscribe(self, topic: str, type_name: str) -> None:
            cls = message_class(type_name)
            if cls is None:
                self.warn_once(topic, f"{topic}: type {type_name} is not installed here, "
                                      "cannot subscribe (source its package)")
                return
            infos = self.get_publishers_info_by_topic(topic)
            offered = [_qos_from_endpoint(i.qos_profile) for i in infos]
            reliable = all(q.reliability == "reliable" for q in offered)
            latched = bool(offered) and all(q.durability == "transient_local" for q in offered)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_ALL,
                reliability=ReliabilityPolicy.RELIABLE if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                else DurabilityPolicy.VOLATILE,
            )
            try:
                writer.add_topic(topic, type_name, qos=offered)
            except BagError as err:
                self.warn_once(topic, f"{topic}: {err}")
                return

            def callback(data: Any, info: dict[str, Any] | None = None) -> None:
                if info is None:  # the EventsExecutor passes the message only (Jazzy)
                    data, info = (data if isinstance(data, tuple) else (data, {}))
                now = self.get_clock().now().nanoseconds
                self.last_write = time.monotonic()
                pub = int(info.get("source_timestamp", 0) or 0)
                try:
                    writer.write_serialized(topic, type_name, data, now, pub if pub > 0 else now)
                except BagError as err:
                    self.errors.append(str(err))

            untyped_callback: Any = callback  # rclpy passes (bytes, message_info) to 2-arg ones
            self.subscribed[topic] = self.create_subscription(
                cls, topic, untyped_callback, qos, raw=True, callback_group=self.writes_group
            )
            _log(f"subscribed {topic} [{type_name}] "
                 f"({'reliable' if reliable else 'best_effort'}, keep_all)")

    return Recorder()


def _record_output_path(out: str) -> Path:
    p = Path(out)
    if p.suffix == ".mcap":
        return p
    return p / f"{p.name}_0.mcap"


def cmd_record(args: argparse.Namespace, ros_args: list[str]) -> int:
    """``slip_bag record``: subscribe topics and write an MCAP bag until stopped."""
    if not args.all and not args.topics:
        _log("error: give topics to record, or --all")
        return 2
    if args.all and args.topics:
        _log("error: give either --all or a topic list, not both")
        return 2
    if args.duration is not None and not args.duration > 0:
        _log(f"error: --duration must be > 0 s, got {args.duration}")
        return 2
    out = _record_output_path(args.output)
    if out.exists() and not args.overwrite:
        _log(f"error: {out} exists (use --overwrite)")
        return 2
    exclude = re.compile(args.exclude) if args.exclude else None
    stop = StopFlag()
    stop.install()
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

    from slip_bringup.node_utils import make_executor

    collect_before_threads()  # the one full GC pass, before any thread starts
    context = _init_rclpy(ros_args)
    writer = BagWriter(out)
    node = None
    executor = None
    spin = None
    try:
        node = _make_recorder(
            writer, list(args.topics) if args.topics else None, exclude, args.include_hidden,
            context, args.flush_period,
        )
        executor = (
            MultiThreadedExecutor(num_threads=2, context=context)
            if args.executor == "multi"
            else make_executor(args.executor, context=context)
        )
        executor.add_node(node)
        freeze_startup_heap()  # no 100 ms full GC passes over the start-up heap (realtime)
        spin = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
        spin.start()
        _log(f"recording to {out} "
             f"({'all topics' if args.all else ', '.join(args.topics)}); Ctrl-C to stop")
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while not stop.event.is_set():
            if deadline is not None and time.monotonic() >= deadline:
                break
            stop.event.wait(0.1 if deadline is None else min(0.1, deadline - time.monotonic()))
        if stop.signal_name:
            _log(f"{stop.signal_name}: stopping")
        # drain what DDS already received (reliable keep-all readers hold it) before closing
        drain_end = time.monotonic() + args.drain
        while time.monotonic() < drain_end and time.monotonic() - node.last_write < 0.3:
            time.sleep(0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            _stop_executor(executor, spin)
        if node is not None:
            node.destroy_node()
        import rclpy

        rclpy.try_shutdown(context=context)
        writer.close()
    if node is not None and args.topics:
        never = [t for t in args.topics if t not in node.subscribed]
        if never:
            _log(f"warning: never appeared (nothing recorded): {', '.join(never)}")
    counts = writer.counts
    total = sum(counts.values())
    print(f"[slip_bag] recorded {total} messages on {len(counts)} topics to {out}")
    for topic, n in sorted(counts.items()):
        print(f"  {topic}  {n}")
    if node is not None and node.errors:
        _log(f"{len(node.errors)} write errors, first: {node.errors[0]}")
        return 1
    return 0


class _Follower:
    """Closed-loop pacing of ``play --follow``: bag time in flight <= ``window``.

    Subscribes the followed output topics (raw bytes; the header stamp is bytes 4-12 of the
    CDR payload) and lets the player publish a message of log time t only while
    t <= min over the topics of (newest stamp seen) + window. Replayed stamps are the bag's
    sensor stamps, which follow its log times. A topic counts from its first message on (a
    node may say nothing while it warms up; until any topic has spoken the bag's start is
    the reference); one without progress for ``timeout`` seconds after that is dropped
    (warned), so a stalled node cannot stall the replay for ever.
    """

    def __init__(self, node: Any, topics: list[str], window_s: float, timeout_s: float,
                 start_ns: int, stop: threading.Event) -> None:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from slip_bringup.bag_io import message_class

        self.window_ns = int(window_s * NS_PER_S)
        self.timeout_s = timeout_s
        self.stop = stop
        self.cond = threading.Condition()
        self.newest: dict[str, int | None] = {}
        self.start_ns = start_ns
        self.progress_t = time.monotonic()
        self.topics = list(topics)
        self.restart(start_ns)
        self.node = node
        self.qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                              reliability=ReliabilityPolicy.RELIABLE)
        self.subs: list[Any] = []
        self.message_class = message_class

    def connect(self, timeout_s: float = 20.0) -> None:
        """Subscribe the followed topics once their publishers are known (their type)."""
        deadline = time.monotonic() + timeout_s
        todo = list(self.topics)
        while todo and not self.stop.is_set():
            types = dict(self.node.get_topic_names_and_types())
            for topic in [t for t in todo if types.get(t)]:
                self.subs.append(self.node.create_subscription(
                    self.message_class(types[topic][0]), topic, self._on_output(topic),
                    self.qos, raw=True))
                todo.remove(topic)
            if todo and time.monotonic() > deadline:
                _log(f"warning: --follow: no publisher of {', '.join(todo)} in {timeout_s:.0f}"
                     " s, not followed")
                with self.cond:
                    for t in todo:
                        self.newest.pop(t, None)
                    self.topics = [t for t in self.topics if t not in todo]
                break
            if todo:
                self.stop.wait(0.1)

    def restart(self, start_ns: int) -> None:
        """A new pass of the bag: no topic has spoken yet."""
        with self.cond:
            self.newest = dict.fromkeys(self.topics)
            self.start_ns = start_ns
            self.progress_t = time.monotonic()

    def _on_output(self, topic: str) -> Any:
        def cb(data: bytes) -> None:
            if len(data) < 12:
                return
            ns = int.from_bytes(data[4:8], "little", signed=True) * NS_PER_S + int.from_bytes(
                data[8:12], "little")
            with self.cond:
                old = self.newest.get(topic, ns)
                if topic in self.newest and (old is None or ns > old):
                    self.newest[topic] = ns
                    self.progress_t = time.monotonic()
                    self.cond.notify_all()
        return cb

    def wait_until_allowed(self, log_ns: int) -> None:
        with self.cond:
            while self.newest and not self.stop.is_set():
                spoken = {t: v for t, v in self.newest.items() if v is not None}
                ref = min(spoken.values()) if spoken else self.start_ns
                if log_ns <= ref + self.window_ns:
                    return
                if not spoken and time.monotonic() - self.progress_t > max(self.timeout_s, 30.0):
                    _log("warning: --follow: none of the topics said anything in "
                         f"{max(self.timeout_s, 30.0):.0f} s, playing on without following")
                    self.newest.clear()
                    return
                if spoken and time.monotonic() - self.progress_t > self.timeout_s:
                    slow = min(spoken, key=lambda t: spoken[t])
                    _log(f"warning: --follow {slow}: no progress for {self.timeout_s} s, "
                         "no longer followed")
                    del self.newest[slow]
                    self.progress_t = time.monotonic()
                    continue
                self.cond.wait(0.05)


def _stop_executor(executor: Any, spin: threading.Thread | None) -> None:
    executor.shutdown(timeout_sec=2.0)
    if spin is not None:
        spin.join(timeout=2.0)


def _spin_quietly(executor: Any) -> None:
    from rclpy.executors import ExternalShutdownException

    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
        executor.spin()


# ---------------------------------------------------------------------------------------------
# play
# ---------------------------------------------------------------------------------------------


def _play_qos(args: argparse.Namespace) -> Any:
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        QoSProfile,
        ReliabilityPolicy,
        qos_profile_sensor_data,
    )

    if args.qos == "sensor-data":
        return qos_profile_sensor_data
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if args.keep_all or args.fast else HistoryPolicy.KEEP_LAST,
        depth=PLAY_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def _warn_lossy_subscribers(node: Any, topics: list[str]) -> None:
    """Say which matched subscriptions can drop replayed messages (best effort)."""
    lossy = []
    for topic in topics:
        for info in node.get_subscriptions_info_by_topic(topic):
            q = _qos_from_endpoint(info.qos_profile)
            if q.reliability != "reliable":
                lossy.append(f"{info.node_namespace.rstrip('/')}/{info.node_name} on {topic}")
    if lossy:
        _log("warning: best-effort subscriptions may lose replayed messages: "
             + ", ".join(sorted(lossy)[:10]) + (" ..." if len(lossy) > 10 else ""))


def _sleep_until(target_ns: int, stop: threading.Event) -> None:
    while True:
        remaining = target_ns - time.monotonic_ns()
        if remaining <= 0:
            return
        if remaining > 50_000_000:
            if stop.wait(0.05):
                return
        else:
            time.sleep(remaining / NS_PER_S)


#: publish lateness samples kept for the play summary (a fixed memory bound)
LATENESS_KEEP = 200_000


def _header_first(type_name: str) -> bool:
    """Whether the message type's first field is a std_msgs/Header."""
    cls = message_class(type_name)
    if cls is None:
        return False
    fields = list(cls.get_fields_and_field_types().values())
    return bool(fields) and fields[0] == "std_msgs/Header"


def cmd_play(args: argparse.Namespace, ros_args: list[str]) -> int:
    """``slip_bag play``: publish the bag's messages with their original timing."""
    for err in (validate_rate(args.rate),
                validate_clock_hz(args.clock) if args.clock is not None else None):
        if err:
            _log(f"error: {err}")
            return 2
    if args.start_offset < 0:
        _log(f"error: --start-offset must be >= 0 s, got {args.start_offset}")
        return 2
    if not args.loop_gap > 0:
        _log(f"error: --loop-gap must be > 0 s, got {args.loop_gap}")
        return 2
    try:
        wait_for = parse_wait_for(args.wait_for or [])
    except ValueError as err:
        _log(f"error: {err}")
        return 2
    try:
        reader = BagReader(args.bag)
    except (BagError, OSError) as err:
        _log(f"error: {err}")
        return 2
    if reader.damage:
        _log(f"warning: bag is damaged: {reader.damage}; playing everything readable")
    bag_topics = {t.topic: t for t in reader.topics()}
    if args.topics:
        unknown = [t for t in args.topics if t not in bag_topics]
        if unknown:
            _log(f"warning: not in the bag, ignored: {', '.join(unknown)}")
        selected = [t for t in args.topics if t in bag_topics]
    else:
        selected = sorted(bag_topics)
    playable = []
    for t in selected:
        if message_class(bag_topics[t].type_name) is None:
            _log(f"warning: {t}: type {bag_topics[t].type_name} not installed here, skipped")
        else:
            playable.append(t)
    if not playable:
        _log("error: nothing to play")
        return 2

    stop = StopFlag()
    stop.install()
    import rclpy
    from rclpy.duration import Duration
    from rclpy.node import Node

    from slip_bringup.node_utils import make_executor

    _fast_heartbeats(0.02)
    t_init = time.monotonic()
    collect_before_threads()  # the one full GC pass, before any thread starts
    context = _init_rclpy(ros_args)
    node = Node("slip_bag", context=context)
    qos = _play_qos(args)
    pubs = {
        t: node.create_publisher(message_class(bag_topics[t].type_name), t, qos) for t in playable
    }
    clock_pub = None
    if args.clock is not None:
        from rosgraph_msgs.msg import Clock

        clock_pub = node.create_publisher(Clock, "/clock", qos)
    follower = _Follower(node, args.follow or [], args.window, args.follow_timeout,
                         reader.start_ns, stop.event) if args.follow else None
    executor = make_executor("events", context=context)  # parameter services, --follow
    executor.add_node(node)
    freeze_startup_heap()  # no 100 ms full GC passes over the start-up heap (realtime)
    spin = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
    spin.start()
    published = dict.fromkeys(playable, 0)
    passes = 0
    status = 0
    # bounded (a --loop soak publishes ~16k messages/s for hours): the newest LATENESS_KEEP
    lateness: collections.deque[int] = collections.deque(maxlen=LATENESS_KEEP)
    t_first = t_last = t_acked = time.monotonic()
    try:
        waitable = dict(pubs)
        if clock_pub is not None:
            waitable["/clock"] = clock_pub
        need = wanted_subscribers(playable, args.wait_for_subscribers, wait_for)
        unknown_wait = [t for t in need if t not in waitable]
        if unknown_wait:
            _log(f"warning: --wait-for topics not played, ignored: {', '.join(unknown_wait)}")
            need = {t: n for t, n in need.items() if t in waitable}
        if need:
            _log(f"paused until subscribers match: "
                 f"{', '.join(f'{t}>={n}' for t, n in sorted(need.items()))}")
            deadline = time.monotonic() + args.wait_timeout
            while True:
                missing = missing_subscribers(
                    need, {t: waitable[t].get_subscription_count() for t in need}
                )
                if not missing or stop.event.is_set():
                    break
                if time.monotonic() > deadline:
                    _log(f"error: subscribers did not match within {args.wait_timeout} s: "
                         + ", ".join(f"{t} {v}" for t, v in sorted(missing.items())))
                    return 3
                stop.event.wait(0.01)
            if not args.quiet:
                _log(f"subscribers matched {time.monotonic() - t_init:.2f} s after start-up")
            if args.settle > 0:
                stop.event.wait(args.settle)
        _warn_lossy_subscribers(node, playable)
        if follower is not None:
            follower.connect()
        start_ns = reader.start_ns + int(args.start_offset * NS_PER_S)
        progress = Progress("play", None, enabled=not args.quiet)
        clock_period_ns = int(NS_PER_S / args.clock) if args.clock is not None else 0
        from rosgraph_msgs.msg import Clock as ClockMsg

        def publish_clock(bag_ns: int) -> None:
            assert clock_pub is not None
            msg = ClockMsg()
            msg.clock.sec, msg.clock.nanosec = divmod(max(0, bag_ns), NS_PER_S)
            clock_pub.publish(msg)

        total = 0
        passes = 0
        shift = args.loop and not args.no_shift
        pass_ns = loop_pass_ns(start_ns, reader.end_ns, round(args.loop_gap * NS_PER_S))
        header_first = {t: _header_first(bag_topics[t].type_name) for t in playable}
        if shift and not all(header_first.values()):
            _log("warning: --loop: no leading std_msgs/Header, stamps not shifted: "
                 + ", ".join(t for t, h in header_first.items() if not h))
        unshiftable: set[str] = set()
        timeline: PlaybackTimeline | None = None
        next_clock_ns = 0
        last_clock_bag = -1
        while not stop.event.is_set():
            passes += 1
            offset_ns = (passes - 1) * pass_ns if shift else 0
            if not shift:  # every pass restarts the bag's time
                timeline = None
                last_clock_bag = -1
            if follower is not None and not shift:
                follower.restart(start_ns)
            for m in reader.raw.iter_raw(playable, start_ns=start_ns):
                if stop.event.is_set():
                    break
                log_ns = m.log_time_ns + offset_ns
                data = m.data
                if offset_ns and header_first[m.topic]:
                    moved = shift_header_stamp(data, offset_ns)
                    if moved is None and m.topic not in unshiftable:
                        unshiftable.add(m.topic)
                        _log(f"warning: --loop: {m.topic}: a stamp could not be shifted, "
                             "published unchanged")
                    data = moved if moved is not None else data
                if follower is not None:
                    follower.wait_until_allowed(log_ns)
                if timeline is None:
                    timeline = PlaybackTimeline(log_ns, time.monotonic_ns(), args.rate)
                    next_clock_ns = timeline.wall_start_ns
                    if passes == 1:
                        t_first = time.monotonic()
                if args.fast:
                    if clock_pub is not None and (
                        last_clock_bag < 0 or log_ns - last_clock_bag >= clock_period_ns
                    ):
                        publish_clock(log_ns)
                        last_clock_bag = log_ns
                else:
                    due = timeline.due_wall_ns(log_ns)
                    if clock_pub is not None:
                        while next_clock_ns <= due and not stop.event.is_set():
                            _sleep_until(next_clock_ns, stop.event)
                            publish_clock(min(timeline.bag_time_at(next_clock_ns), log_ns))
                            next_clock_ns += clock_period_ns
                    _sleep_until(due, stop.event)
                    if stop.event.is_set():
                        break
                    lateness.append(time.monotonic_ns() - due)
                pubs[m.topic].publish(data)
                published[m.topic] += 1
                total += 1
                if total % 1000 == 0:
                    progress.update(total, f"bag time {(m.log_time_ns - reader.start_ns) / 1e9:.1f}"
                                    f"/{(reader.end_ns - reader.start_ns) / 1e9:.1f} s")
            if not args.loop or total == 0:
                break
        t_last = time.monotonic()
        if stop.signal_name:
            _log(f"{stop.signal_name}: stopping")
        # let reliable subscribers receive everything before the publishers go away
        for topic, pub in pubs.items():
            if not pub.wait_for_all_acked(Duration(seconds=args.ack_timeout)):
                _log(f"warning: {topic}: not all messages acknowledged by the subscribers")
        t_acked = time.monotonic()
    finally:
        _stop_executor(executor, spin)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    total = sum(published.values())
    passes = passes if args.loop else 1
    elapsed = max(t_last - t_first, 1e-9) if total else 0.0
    rate = total / elapsed if elapsed > 0 else 0.0
    print(f"[slip_bag] published {total} messages in {elapsed:.3f} s ({rate:.0f} msg/s), "
          f"all acknowledged {t_acked - t_last:.3f} s later"
          + (f"; {passes} passes" if args.loop else ""))
    for topic, n in sorted(published.items()):
        print(f"  {topic}  {n}")
    if lateness:
        print(f"[slip_bag] timing: {lateness_summary(list(lateness))}"
              + (f" (the last {len(lateness)} messages)" if len(lateness) == LATENESS_KEEP
                 else ""))
    if reader.damage:
        print(f"[slip_bag] damage: {reader.damage}")
    return status


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``slip_bag``."""
    parser = argparse.ArgumentParser(
        prog="slip_bag",
        description="Inspect, record and play ROS 2 bags in MCAP (as rosbag2's MCAP plugin "
        "writes them). ROS arguments go after --ros-args.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
        "  slip_bag info bags/trial.mcap\n"
        "  slip_bag record -o /tmp/out.mcap /left/imu/leg /left/shoe/state --duration 10\n"
        "  slip_bag play bags/trial.mcap --clock 200 --wait-for-subscribers 1\n"
        "  slip_bag play bags/trial.mcap --fast --topics /left/imu/heel",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p_info = sub.add_parser("info", help="topics, types, counts, duration, rates, metadata, damage")
    p_info.add_argument("bag", help="MCAP file (or a rosbag2 directory with one .mcap)")
    p_info.add_argument("--summary-only", action="store_true",
                        help="do not read the chunks (no rates, no damage check inside chunks)")
    p_info.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")

    p_rec = sub.add_parser("record", help="record topics to an MCAP bag until Ctrl-C/--duration")
    p_rec.add_argument("-o", "--output", required=True,
                       help="output .mcap file, or a directory (then DIR/DIR_0.mcap)")
    p_rec.add_argument("topics", nargs="*", help="topics to record")
    p_rec.add_argument("-a", "--all", action="store_true",
                       help="record every topic that appears (not /rosout, /parameter_events, "
                       "hidden topics)")
    p_rec.add_argument("--exclude", help="regex of topics not to record with --all")
    p_rec.add_argument("--include-hidden", action="store_true", help="with --all: hidden too")
    p_rec.add_argument("--duration", type=float, help="stop after S seconds (wall time)")
    p_rec.add_argument("--flush-period", type=float, default=1.0,
                       help="seconds between flushes to disk (what a killed recorder keeps)")
    p_rec.add_argument("--drain", type=float, default=5.0,
                       help="on stop, keep writing already-received messages for up to S s "
                       "(until 0.3 s pass without one)")
    p_rec.add_argument("--executor", choices=["events", "single", "multi"], default="events",
                       help="executor spinning the subscriptions (default events: the least "
                       "CPU per message)")
    p_rec.add_argument("--overwrite", action="store_true", help="replace an existing file")

    p_play = sub.add_parser("play", help="publish a bag with its original timing")
    p_play.add_argument("bag", help="MCAP file (or a rosbag2 directory with one .mcap)")
    p_play.add_argument("-r", "--rate", type=float, default=1.0, help="speed factor (default 1)")
    p_play.add_argument("-l", "--loop", action="store_true",
                        help="play again and again, each pass shifted in time (stamps too)")
    p_play.add_argument("--loop-gap", type=float, default=0.001,
                        help="[s] with --loop: time between the last message of a pass and the "
                        "first of the next (default 0.001)")
    p_play.add_argument("--no-shift", action="store_true",
                        help="with --loop: replay the same stamps every pass (time jumps back)")
    p_play.add_argument("--start-offset", type=float, default=0.0,
                        help="skip the first S seconds of the bag")
    p_play.add_argument("--topics", nargs="+", help="play only these topics")
    p_play.add_argument("--clock", type=float, nargs="?", const=100.0, default=None,
                        metavar="HZ", help="publish /clock (rosgraph_msgs/Clock) at HZ "
                        "(default 100) with the playback time")
    p_play.add_argument("--fast", action="store_true",
                        help="as fast as possible, keeping message order (flow-controlled)")
    p_play.add_argument("--follow", nargs="+", action="extend", metavar="TOPIC", default=None,
                        help="pace on the graph's output: publish a message only while its "
                        "log time is at most --window ahead of the newest header stamp seen "
                        "on every TOPIC (repeatable; topics whose message starts with a "
                        "std_msgs/Header). With --fast: as fast as the graph processes, "
                        "without flooding its queues")
    p_play.add_argument("--window", type=float, default=0.05,
                        help="seconds of bag time in flight ahead of --follow (default 0.05)")
    p_play.add_argument("--follow-timeout", type=float, default=5.0,
                        help="stop following after S s without progress (a silent topic)")
    p_play.add_argument("--ack-timeout", type=float, default=5.0,
                        help="seconds to wait for subscribers to acknowledge (fast mode, end)")
    wait = p_play.add_mutually_exclusive_group()
    wait.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                      help="start only when every played topic has N matched subscribers")
    wait.add_argument("--wait-for", action="append", metavar="TOPIC=N",
                      help="start only when TOPIC has N matched subscribers (repeatable)")
    p_play.add_argument("--wait-timeout", type=float, default=60.0,
                        help="give up (exit 3) if subscribers have not matched after S seconds")
    p_play.add_argument("--settle", type=float, default=0.2,
                        help="seconds to wait after the subscribers matched (discovery settles)")
    p_play.add_argument("--qos", choices=["reliable", "sensor-data"], default="reliable",
                        help="reliable keep-last 1000 (default) or sensor-data (best effort)")
    p_play.add_argument("--keep-all", action="store_true", help="keep-all publisher history")
    p_play.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``slip_bag`` executable."""
    from rclpy.utilities import remove_ros_args

    full = list(sys.argv if argv is None else ["slip_bag", *argv])
    cli = remove_ros_args(args=full)[1:]
    parser = build_parser()
    args = parser.parse_args(cli)
    handlers: dict[str, Callable[[], int]] = {
        "info": lambda: cmd_info(args),
        "record": lambda: cmd_record(args, full),
        "play": lambda: cmd_play(args, full),
    }
    try:
        return handlers[args.command]()
    except BagError as err:
        _log(f"error: {err}")
        return 2


if __name__ == "__main__":
    sys.exit(main())
