"""Replay a bag through a whole graph composed in one process (``slip_pipeline replay``).

Every node of the graph, the bag player and the recorder run in this process and exchange
messages through :class:`slip_bringup.intra_process.IntraProcessBus` instead of DDS (rclpy has
no intra-process transport of its own). The nodes are the same classes, parameters and
params files as in ``slip_pipeline launch``; only the transport differs, as with rclcpp's
composable nodes and ``use_intra_process_comms``. Outside processes still see every topic
the graph publishes (the bus forwards to DDS when a DDS subscriber is matched).

Time: the player drives ``/clock`` from the bag's log times (``use_sim_time`` nodes follow
it), at most every ``clock_period`` of bag time and before every message that crosses it.
``rate=None`` replays as fast as the graph processes: a chunk of ``chunk`` bag time per
turn of the executor, so the nodes' sim-time timers (diagnostics, the ROKAD driver's command
schedule) run between chunks; otherwise the bag time follows the wall clock times ``rate``.
Nothing is dropped: a message is delivered to every subscriber before the next one is read
(there is no QoS depth to overflow), and the recorder writes every message a node published,
stamped with the bag time at which it was published.

The simulated ROKAD (``rokad_sim``) stands for hardware and keeps the wall clock: in a fast
replay the device, its CAN frames and watchdogs run in real time while the graph's sim time
runs faster; a fast replay measures the software, a 1x replay the whole loop.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from slip_bringup.bag_io import BagReader, BagWriter, message_class, message_type_name
from slip_bringup.core.bag_errors import BagError
from slip_bringup.core.graph import Graph
from slip_bringup.core.playback import NS_PER_S, loop_pass_ns, shift_header_stamp
from slip_bringup.core.stop_flag import StopFlag
from slip_bringup.intra_process import IntraProcessBus

#: set to print the CPU time of every subscriber callback after a replay
TIMING_ENV = "SLIPGUARD_REPLAY_TIMING"
#: time between the last message of a --loop pass and the first of the next [ns]
LOOP_GAP_NS = 1_000_000


class ReplayError(RuntimeError):
    """The bag cannot be replayed through the graph (nothing to play, unreadable bag)."""


@dataclass
class ReplayResult:
    """What a replay did: counts per topic and its cost."""

    bag_duration_s: float
    wall_s: float
    cpu_s: float
    played: dict[str, int]
    published: dict[str, int]
    delivered: dict[str, int]
    recorded: dict[str, int] = field(default_factory=dict)
    interrupted: bool = False
    damage: str | None = None
    passes: int = 1

    @property
    def speed(self) -> float:
        """Bag seconds per wall second."""
        return self.bag_duration_s / self.wall_s if self.wall_s > 0 else float("nan")

    @property
    def cpu_per_bag_s(self) -> float:
        """CPU seconds of this process per bag second."""
        return self.cpu_s / self.bag_duration_s if self.bag_duration_s > 0 else float("nan")


@dataclass
class _Input:
    topic: str
    msg_type: type
    data: bytes
    log_ns: int


@dataclass
class SimTimer:
    """A node timer on the simulated ROS clock, fired by the player (see take_sim_timers)."""

    node: str
    period_ns: int
    callback: Any
    next_ns: int = 0
    fired: int = 0


def take_sim_timers(nodes: list[Any]) -> list[SimTimer]:
    """Take the timers on the ROS clock of ``use_sim_time`` nodes out of the executor.

    rclpy's EventsExecutor (Jazzy) schedules timers in a TimersManager that does not support
    a simulated clock (ros2/rclcpp#2457, the same design): fed a /clock every 1-2 ms, a 1 s
    diagnostics timer fired twice at 1.001 s, then at every step for a second, then never
    (measured here: 514 diagnostics per node in a 5.8 s replay instead of 5). The replay
    therefore fires these timers itself when the bag time it publishes on /clock crosses
    their period, in the executor thread, as rcl would on a simulated clock (a timer made at
    time 0 fires first at one period).
    """
    from rclpy.clock import ClockType

    out: list[SimTimer] = []
    for node in nodes:
        if not node.get_parameter("use_sim_time").value:
            continue
        for timer in list(node.timers):
            if timer.clock.clock_type != ClockType.ROS_TIME or timer.is_canceled():
                continue
            out.append(SimTimer(node.get_fully_qualified_name(), int(timer.timer_period_ns),
                                timer.callback, int(timer.timer_period_ns)))
            node.destroy_timer(timer)
    return out


class _Player:
    """Feeds the bag's messages (and /clock) into the bus, turn by turn of the executor."""

    def __init__(self, bus: IntraProcessBus, reader: BagReader, topics: dict[str, type],
                 clock: Any, clock_period_ns: int, chunk_ns: int, tail_ns: int,
                 rate: float | None, timers: list[SimTimer], loop: bool = False,
                 duration_ns: int | None = None) -> None:
        self.bus, self.reader, self.topics = bus, reader, topics
        self.timers = timers
        self.clock_pub, self.clock_type = clock, clock.msg_type
        self.clock_period_ns, self.chunk_ns, self.tail_ns = clock_period_ns, chunk_ns, tail_ns
        self.rate, self.loop = rate, loop
        self.start_ns = reader.start_ns
        self.pass_ns = loop_pass_ns(reader.start_ns, reader.end_ns, LOOP_GAP_NS)
        self.stop_ns = (reader.start_ns + duration_ns if duration_ns is not None
                        else None if loop else reader.end_ns)
        self.header_first = {t: _header_first(c) for t, c in topics.items()}
        self.passes = 0
        self._it: Iterator[_Input] = self._feed()
        self._next: _Input | None = next(self._it, None)
        self.now_ns = self.start_ns  # bag time of the newest published /clock or message
        self.last_ns = self.start_ns  # log time of the newest played message
        self._next_clock_ns = self.start_ns
        self.played: Counter[str] = Counter()
        self.done = False
        self._t0: float | None = None
        self.cpu0 = 0.0
        self.wall_s = self.cpu_s = 0.0  # from the first turn to the end of the tail

    def _feed(self) -> Iterator[_Input]:
        """The bag's messages in log-time order; with ``loop`` every pass shifted in time."""
        while True:
            offset = self.passes * self.pass_ns
            n = 0
            for m in self.reader.raw.iter_raw(list(self.topics)):
                log_ns = m.log_time_ns + offset
                if self.stop_ns is not None and log_ns > self.stop_ns:
                    return
                data = m.data
                if offset and self.header_first[m.topic]:
                    data = shift_header_stamp(data, offset) or data
                n += 1
                yield _Input(m.topic, self.topics[m.topic], data, log_ns)
            self.passes += 1
            if not self.loop or n == 0:
                return

    def _clock(self, ns: int) -> None:
        msg = self.clock_type()
        msg.clock.sec, msg.clock.nanosec = divmod(max(0, ns), NS_PER_S)
        self.clock_pub.publish(msg)
        self.now_ns = ns
        self._next_clock_ns = ns + self.clock_period_ns
        for t in self.timers:
            if t.next_ns <= ns:
                t.next_ns += t.period_ns * max(1, (ns - t.next_ns) // t.period_ns + 1)
                t.fired += 1
                t.callback()
                self.bus.drain()

    def step(self) -> None:
        """One turn: publish the bag up to the turn's target time, then return."""
        if self.done:
            return
        if self._t0 is None:
            self._t0, self.cpu0 = time.monotonic(), time.process_time()
            self._clock(self.start_ns)
        if self.rate is None:
            target = self.now_ns + self.chunk_ns
        else:
            target = self.start_ns + int((time.monotonic() - self._t0) * self.rate * NS_PER_S)
        while self._next is not None and self._next.log_ns <= target:
            m = self._next
            if m.log_ns >= self._next_clock_ns:
                self._clock(m.log_ns)
            self.bus.publish(m.topic, m.msg_type, m.data)
            self.played[m.topic] += 1
            self.now_ns = max(self.now_ns, m.log_ns)
            self.last_ns = m.log_ns
            self._next = next(self._it, None)
        if self._next is None:  # the tail: /clock runs on so that timers and expiries happen
            end = self.last_ns + self.tail_ns
            while self._next_clock_ns <= min(target, end):
                self._clock(self._next_clock_ns)
            if target >= end:
                self.finish()
            target = min(target, end)
        elif target >= self._next_clock_ns and self._next.log_ns > self._next_clock_ns:
            self._clock(min(target, self._next.log_ns - 1))
        # the bag is played up to the target even where it has no message (a gap longer
        # than a chunk, a 100 Hz bag, the tail): the next turn goes on from there
        self.now_ns = max(self.now_ns, target)
        self.bus.drain()

    def finish(self) -> None:
        """Stop playing (the end of the bag and its tail, or a stop request)."""
        if not self.done and self._t0 is not None:
            self.wall_s = time.monotonic() - self._t0
            self.cpu_s = time.process_time() - self.cpu0
        self.done = True


def _header_first(msg_type: type) -> bool:
    """Whether the message type's first field is a std_msgs/Header (its stamp can move)."""
    fields = list(msg_type.get_fields_and_field_types().values())  # type: ignore[attr-defined]
    return bool(fields) and fields[0] == "std_msgs/Header"


def replay(graph: Graph, overrides: dict[str, Path], bag: Path, out: Path | None, *,
           rate: float | None = None, loop: bool = False, duration: float | None = None,
           clock_period: float = 1e-2, chunk: float = 2e-3, tail: float = 0.5,
           wait_for: dict[str, int] | None = None, wait_timeout: float = 30.0,
           arm: bool = False, linger: float = 0.0, clock_out: bool = True,
           start_at: float | None = None, executor_kind: str = "events",
           rt_priority: int = 0, log: Any = None) -> ReplayResult:
    """Replay ``bag`` through ``graph`` composed in this process; record to ``out``.

    Args:
        graph: the nodes to compose, as for ``slip_pipeline launch``; a subset of a graph
            composes those nodes only (the others may run in other processes: what they
            subscribe reaches them over DDS).
        overrides: label -> inline-parameter file (slip_pipeline.write_overrides).
        bag: the MCAP to play: every topic some node of the graph subscribes is played.
        out: the MCAP to record every message a node published to (None: record nothing).
        rate: bag seconds per wall second; None = as fast as the graph processes.
        loop: play the bag again and again, each pass shifted in time by the played span
            plus 1 ms (log times, /clock and leading header stamps), until ``duration``.
        duration: stop after this much bag time [s] (None: the end of the bag).
        clock_period: /clock granularity [s of bag time] (10 ms: 100 Hz, as slip_bag play; a
            1 kHz /clock costs every use_sim_time process of a graph ~5 % of a core).
        chunk: bag time per executor turn in the fast mode [s].
        tail: bag time /clock keeps running after the last message [s].
        wait_for: topic -> DDS subscribers (in other processes) to wait for before playing.
        wait_timeout: how long to wait for them, and for the ROKAD to arm [s].
        arm: arm the ROKAD (service /rokad/arm) before playing, as ``make demo`` does; a
            ROKAD that does not arm is logged and the replay goes on (it stays safe).
        linger: keep the nodes spinning this long after the end [s of wall time]: their
            1 Hz diagnostics then report the final counters.
        clock_out: publish /clock over DDS too (False: for this process's nodes only, when
            another replay of the same bag drives the graph's clock).
        start_at: start playing at this UNIX time [s] (players of one bag in several
            processes then share the bag's time line to within the scheduling jitter).
        executor_kind: make_executor's kind for the nodes' services and steady timers.
        rt_priority: SCHED_FIFO priority of this process's threads once playing starts
            (slip_bringup.core.realtime; 0: none); a paced replay only, standing in for the
            live process of nodes a graph gives ``rt_priority``.
        log: a ``callable(str)`` for progress lines (None: quiet).

    Raises:
        ReplayError: unreadable bag, nothing to play, subscribers that never matched.
    """
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future
    from rosgraph_msgs.msg import Clock as ClockMsg

    from slip_bringup.core.realtime import collect_before_threads, freeze_startup_heap, set_fifo
    from slip_bringup.node_utils import make_executor, profiled
    from slip_bringup.slip_pipeline import create_nodes

    if loop and duration is None:
        raise ReplayError("--loop needs a --duration (bag seconds) to stop")
    if rt_priority and rate is None:
        raise ReplayError("--rt-priority needs a paced replay (--rate): as fast as possible "
                          "at SCHED_FIFO, the replay would take a whole core from the host")
    try:
        reader = BagReader(bag)
    except (BagError, OSError) as err:
        raise ReplayError(f"cannot read {bag}: {err}") from err
    bag_types = {t.topic: t.type_name for t in reader.topics()}
    # SIGINT/SIGTERM set a flag that the loops below poll between turns: an interrupt
    # then never falls between an input being recorded and the outputs it causes
    rclpy.init(args=["--ros-args"], signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag()
    stop.install(escalate=True)
    nodes: list[Any] = []
    writer: BagWriter | None = None
    t_wall0, t_cpu0 = time.monotonic(), time.process_time()
    interrupted = False
    player: _Player | None = None
    bus = IntraProcessBus()
    bus.timing = bool(os.environ.get(TIMING_ENV))
    executor: Any = None
    try:
        collect_before_threads()  # the one full GC pass, before the nodes start threads
        nodes = create_nodes(graph, overrides)
        wanted = {s.topic_name for n in nodes for s in n.subscriptions}
        topics: dict[str, type] = {}
        for name in sorted(wanted & set(bag_types) - {"/clock"}):  # /clock: from log times
            cls = message_class(bag_types[name])
            if cls is None:
                raise ReplayError(f"{name}: type {bag_types[name]} is not installed here")
            topics[name] = cls
        if not topics:
            raise ReplayError(
                f"{bag} has none of the topics the graph {graph.name!r} subscribes "
                f"({', '.join(sorted(wanted - {'/clock'})) or 'none'})")
        # the player's /clock: composed like the nodes' publishers, so that nodes in other
        # processes (a partial composition) get it over DDS as well
        host = Node("slip_replay")
        clock_pub: Any
        inputs: list[tuple[str, type]] = list(topics.items())
        if clock_out:
            clock_pub = host.create_publisher(ClockMsg, "/clock", QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=100,
                reliability=ReliabilityPolicy.RELIABLE))
        else:  # this process's nodes only (another player drives the graph's /clock)
            clock_pub = _BusPublisher(bus, "/clock", ClockMsg)
            inputs.append(("/clock", ClockMsg))
        bus.compose([*nodes, host], inputs=inputs, tap_all=out is not None)
        if out is not None:
            out.parent.mkdir(parents=True, exist_ok=True)
            writer = BagWriter(out, metadata={"slip_pipeline_replay": {
                "graph": graph.name, "bag": str(bag), "nodes": ",".join(
                    n.get_fully_qualified_name() for n in nodes),
                "rate": "fast" if rate is None else f"{rate:g}"}})
            bus.add_tap(_recorder(writer, {*topics, "/clock"}, lambda: player))
        timers = take_sim_timers(nodes)
        for t in timers:
            t.next_ns = reader.start_ns + t.period_ns
        player = _Player(bus, reader, topics, clock_pub, int(clock_period * NS_PER_S),
                         int(chunk * NS_PER_S), int(tail * NS_PER_S), rate, timers, loop,
                         None if duration is None else int(duration * NS_PER_S))
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        done = Future()

        def paced_turn() -> None:  # the player of a paced replay: a 1 ms steady timer
            assert player is not None
            if not stop.requested:
                player.step()  # drains the bus (what other threads handed over too)
            if (player.done or stop.requested) and not done.done():
                done.set_result(True)

        executor = make_executor(executor_kind)
        for n in [*nodes, host]:
            executor.add_node(n)
        nodes.append(host)
        if wait_for:
            _wait_for_subscribers(nodes, wait_for, wait_timeout, executor, stop)
        if arm:
            answer = _arm(host, executor, wait_timeout, stop)
            if log:
                log(f"ROKAD: {answer}")
        if start_at is not None:  # several players of one bag start together
            while time.time() < start_at and not stop.requested:
                executor.spin_once(min(0.05, max(0.0, start_at - time.time())))
        freeze_startup_heap()  # no 50-110 ms full GC passes over the nodes' start-up heap
        if rt_priority:  # every thread made so far (DDS, the nodes' own); later ones inherit
            failed = set_fifo(rt_priority)
            if log:
                log(failed or f"real-time: SCHED_FIFO priority {rt_priority}")
        if log:
            log(f"replaying {bag.name} ({(reader.end_ns - reader.start_ns) / NS_PER_S:.2f} s, "
                f"{len(topics)} topics) through {len(nodes) - 1} nodes in one process, "
                + ("as fast as possible" if rate is None else f"at {rate:g}x")
                + (f", looped for {duration:g} s" if loop else ""))
        # Paced: the executor spins and the player is a 1 ms timer among the nodes' own
        # events (their DDS inputs, steady timers, services), which the EventsExecutor runs
        # as they come. Fast: the player runs in this loop, not in a timer (an always-due
        # timer of the EventsExecutor starved the others: the driver's 100 Hz state timer
        # ran at 3 Hz), with one executor event between turns (a spin_once costs ~90 us
        # even when idle, and takes one event).
        with profiled(f"replay-{graph.name}"):
            if rate is not None:  # made now: during the waits above it would have played
                host.create_timer(1e-3, paced_turn, clock=steady)
                while not player.done and not stop.requested:
                    executor.spin_until_future_complete(done, 0.1)
            while not player.done and not stop.requested:
                player.step()
                executor.spin_once(0.0)
            interrupted = not player.done
            # the nodes' 1 Hz diagnostics (steady clock) publish their final counters
            t_end = time.monotonic() + linger
            while time.monotonic() < t_end and not stop.requested:
                executor.spin_once(0.05)
                bus.drain()
    except (KeyboardInterrupt, ExternalShutdownException):
        interrupted = True
    finally:
        if player is not None:
            player.finish()
        for n in nodes:  # a node's destroy_node does its own clean-up (the driver: safe state)
            n.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
        if writer is not None:
            writer.close()
    if bus.timing and log:
        for topic, who, calls, cpu_s in bus.cost_table():
            log(f"  {cpu_s:8.3f} s CPU {calls:8d} calls {1e6 * cpu_s / max(calls, 1):7.1f} us  "
                f"{who} <- {topic}")
    wall, cpu = time.monotonic() - t_wall0, time.process_time() - t_cpu0
    if player is not None and player.wall_s > 0:
        wall, cpu = player.wall_s, player.cpu_s
    span = (player.last_ns - reader.start_ns) / NS_PER_S if player is not None else 0.0
    return ReplayResult(span, wall, cpu, dict(player.played) if player is not None else {},
                        dict(bus.published), bus.delivered(),
                        dict(writer.counts) if writer is not None else {}, interrupted,
                        reader.damage, player.passes if player is not None else 0)


class _BusPublisher:
    """A publisher that only reaches this process's composed subscriptions."""

    def __init__(self, bus: IntraProcessBus, topic: str, msg_type: type) -> None:
        self.bus, self.topic, self.msg_type = bus, topic, msg_type

    def publish(self, msg: Any) -> None:
        """Deliver ``msg`` through the bus."""
        self.bus.publish(self.topic, self.msg_type, msg)


def _recorder(writer: BagWriter, skip: set[str], player: Any) -> Any:
    """A bus tap writing every message a node published, at the bag time of its publish."""
    names: dict[type, str] = {}

    def record(topic: str, msg_type: type, data: bytes) -> None:
        if topic in skip:  # played from the bag (it has them already) and /clock
            return
        name = names.get(msg_type)
        if name is None:
            name = names[msg_type] = message_type_name(msg_type)
        writer.write_serialized(topic, name, data, player().now_ns)

    return record


def _arm(host: Any, executor: Any, timeout: float, stop: StopFlag) -> str:
    """Call /rokad/arm until it succeeds (the device link needs a few status frames)."""
    from slip_msgs.srv import RokadRequest

    client = host.create_client(RokadRequest, "/rokad/arm")
    answer = "no answer from /rokad/arm"
    end = time.monotonic() + timeout
    try:
        while time.monotonic() < end and not stop.requested:
            if client.service_is_ready():
                future = client.call_async(RokadRequest.Request(reason="slip_pipeline replay"))
                t_end = time.monotonic() + 5.0
                while not future.done() and time.monotonic() < t_end and not stop.requested:
                    executor.spin_once(0.05)
                result = future.result() if future.done() else None
                if result is not None:
                    answer = result.message
                    if result.success:
                        return f"armed ({answer})"
            t_wait = time.monotonic() + 0.2
            while time.monotonic() < t_wait and not stop.requested:
                executor.spin_once(0.05)
    finally:
        host.destroy_client(client)
    return f"NOT armed: {answer}"


def _wait_for_subscribers(nodes: list[Any], need: dict[str, int], timeout: float,
                          executor: Any, stop: StopFlag) -> None:
    """Spin until the nodes' publishers of ``need`` have that many DDS subscribers.

    The composed subscriptions left DDS, so what is counted is outside this process.
    """
    pubs: dict[str, list[Any]] = {}
    for n in nodes:
        for pub in n.publishers:
            pubs.setdefault(pub.topic_name, []).append(pub)
    unknown = sorted(set(need) - set(pubs))
    if unknown:
        raise ReplayError(f"--wait-for: nothing in this process publishes {', '.join(unknown)}")
    deadline = time.monotonic() + timeout
    while True:
        counts = {t: max(p.get_subscription_count() for p in pubs[t]) for t in need}
        missing = {t: f"{counts[t]}/{n}" for t, n in need.items() if counts[t] < n}
        if not missing or stop.requested:
            return
        if time.monotonic() > deadline:
            raise ReplayError("subscribers did not match within "
                              f"{timeout:g} s: " + ", ".join(f"{t} {v}" for t, v in
                                                             sorted(missing.items())))
        executor.spin_once(0.05)
