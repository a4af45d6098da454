"""Small ROS-side helpers shared by SlipGuard nodes (message/time conversion, QoS, diagnostics).

Only conversions live here; no algorithm does.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.context import Context
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node
from rclpy.qos import (
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE

#: QoS of states and commands between SlipGuard nodes: reliable, deep enough for bursts
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE
)


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def input_qos(reliability: str, depth: int) -> QoSProfile:
    """QoS for raw sensor inputs.

    Args:
        reliability: ``best_effort`` (sensor-data QoS, matches every publisher) or
            ``reliable`` (loses nothing, but only matches reliable publishers such as
            ``slip_bag play``).
        depth: keep-last history depth.
    """
    if reliability == "best_effort":
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=qos_profile_sensor_data.reliability,
            durability=qos_profile_sensor_data.durability,
        )
    if reliability == "reliable":
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE
        )
    raise ValueError(f"input reliability must be 'best_effort' or 'reliable', got {reliability!r}")


def diagnostic_status(
    name: str,
    level: bytes,
    message: str,
    values: Mapping[str, object],
    hardware_id: str = "",
) -> DiagnosticStatus:
    """Build a DiagnosticStatus with key/value pairs rendered as strings."""
    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=_fmt(v)) for k, v in values.items()],
    )


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def diagnostics_timer(node: Node, period_s: float, callback: Callable[[], None]) -> Any:
    """The timer of a node's /diagnostics: on the steady clock, whatever ``use_sim_time`` says.

    Diagnostics report the process (rates, counters, faults) to an operator, in wall time.
    Their values and stamps still use the node clock. A timer on the ROS clock stops when
    /clock stops (the end of a replay, a paused player), and Jazzy's EventsExecutor cannot
    run ROS-clock timers on a simulated clock at all: its TimersManager has no simulated
    time (ros2/rclcpp#2457, the same design in rclpy): fed a /clock every 1 ms, a 1 s timer
    fired twice at 1.001 s, then at every /clock for about a second, then never again; in a
    1 kHz soak the detectors' counters froze 30 s in.
    """
    from rclpy.clock import Clock, ClockType

    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


EXECUTOR_ENV = "SLIPGUARD_EXECUTOR"
#: executor of every SlipGuard process unless SLIPGUARD_EXECUTOR says otherwise
DEFAULT_EXECUTOR = "events"
EXECUTOR_KINDS = ("events", "single", "multi")
#: how often a spinning EventsExecutor checks that its context is still up [s]
EVENTS_STOP_CHECK_S = 0.1


def make_executor(kind: str | None = None, context: Context | None = None) -> Executor:
    """The executor a SlipGuard process spins.

    Args:
        kind: ``events`` (the default: rclpy.experimental.EventsExecutor, a C++ event queue
            with several times less CPU per callback, wrapped so that it stops on SIGINT,
            SIGTERM and ``rclpy.try_shutdown()``), ``single`` (SingleThreadedExecutor) or
            ``multi`` (MultiThreadedExecutor). None reads the ``SLIPGUARD_EXECUTOR``
            environment variable.
        context: the rclpy context (None: the default context).

    The EventsExecutor runs every callback of its nodes one at a time in the spinning thread
    (callback groups do not add concurrency) and supports no guard conditions; timers on the
    ROS clock follow ``/clock`` under ``use_sim_time``. A subscription callback that takes
    the message info (two parameters) gets the message only from it in Jazzy (rclpy's own
    executors pass both): give the second parameter a default.
    """
    kind = kind or os.environ.get(EXECUTOR_ENV) or DEFAULT_EXECUTOR
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    if kind == "multi":
        return MultiThreadedExecutor(context=context)
    if kind == "events":
        return _stoppable_events_executor(context)
    raise ValueError(f"{EXECUTOR_ENV} must be one of {', '.join(EXECUTOR_KINDS)}, got {kind!r}")


PROFILE_ENV = "SLIPGUARD_PROFILE_DIR"


@contextlib.contextmanager
def profiled(name: str) -> Iterator[None]:
    """Profile the calling thread with cProfile while the block runs, if asked to.

    With ``SLIPGUARD_PROFILE_DIR`` set, the stats go to ``<dir>/<name>-<pid>.prof`` (read
    them with ``python -m pstats``) and ``<dir>/<name>-<pid>.cpu`` gets one line: the
    thread's and the process's CPU seconds over the block (the difference is rmw/DDS
    threads). Without it the block runs as is. For measurements only (cProfile roughly
    doubles the cost of Python code; the timer is the thread's CPU clock).
    """
    folder = os.environ.get(PROFILE_ENV)
    if not folder:
        yield
        return
    import cProfile

    prof = cProfile.Profile(time.thread_time)  # CPU time of this thread, not wall time
    t_thread, t_proc, t_wall = time.thread_time(), time.process_time(), time.monotonic()
    prof.enable()
    try:
        yield
    finally:
        prof.disable()
        os.makedirs(folder, exist_ok=True)
        base = os.path.join(folder, f"{name}-{os.getpid()}")
        prof.dump_stats(base + ".prof")
        with open(base + ".cpu", "w") as f:
            f.write(f"thread {time.thread_time() - t_thread:.3f} process "
                    f"{time.process_time() - t_proc:.3f} wall "
                    f"{time.monotonic() - t_wall:.3f}\n")


def spin_node(node: Node, kind: str | None = None) -> None:
    """Spin one node on :func:`make_executor` until its context shuts down.

    Raises what the executor raises on shutdown (KeyboardInterrupt or
    ExternalShutdownException): a node's ``main()`` catches both, as ``rclpy.spin`` needs.
    """
    executor = make_executor(kind, context=node.context)
    executor.add_node(node)
    apply_realtime(node.get_logger())
    try:
        with profiled(node.get_name()):
            executor.spin()
    finally:
        executor.shutdown()


def apply_realtime(logger: Any) -> None:
    """Apply the scheduling slip_pipeline asked for (core.realtime) and a 1 ms GIL interval.

    Called right before the process spins. The GIL switch interval is 1 ms in every node
    process (core.realtime.apply_from_env) and the start-up heap is frozen out of the
    garbage collector (core.realtime.freeze_startup_heap: no 50-110 ms full GC passes); a
    SCHED_FIFO request is logged when applied, or with why it was refused (the node then
    runs with normal scheduling).
    """
    from slip_bringup.core.realtime import (
        PRIORITY_ENV,
        RT_SWITCH_INTERVAL_S,
        apply_from_env,
        fifo_priority,
        freeze_startup_heap,
    )

    freeze_startup_heap()
    failed = apply_from_env(default_interval=RT_SWITCH_INTERVAL_S)
    if failed:
        logger.warning(failed)
    elif os.environ.get(PRIORITY_ENV, "0") not in ("", "0"):
        logger.info(f"real-time: SCHED_FIFO priority {fifo_priority()}, GIL switch interval "
                    f"{1e3 * sys.getswitchinterval():g} ms")


def run_node(
    factory: Callable[[], Node],
    name: str,
    config_errors: tuple[type[Exception], ...],
    args: list[str] | None = None,
) -> None:
    """``main()`` of a SlipGuard node (ros2/demos shape): init, spin, clean shutdown.

    Spins on :func:`make_executor`. A configuration error (one of ``config_errors``) ends the
    process with status 2 and a one-line message naming what to fix.
    """
    rclpy.init(args=args)
    node = None
    try:
        from slip_bringup.core.realtime import collect_before_threads

        collect_before_threads()  # the one full GC pass, before the node starts threads
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        apply_realtime(node.get_logger())
        with profiled(name):
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except config_errors as err:
        print(f"{name}: configuration error: {err}", file=sys.stderr)
        sys.exit(2)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def _stoppable_events_executor(context: Context | None) -> Executor:
    """An EventsExecutor whose ``spin()`` returns when the context shuts down.

    The Jazzy EventsExecutor's own ``spin()`` has no timeout and never noticed SIGINT or
    ``rclpy.try_shutdown()`` here (measured: it kept spinning, one run at 58 % of a core after
    the shutdown). ``spin_until_future_complete`` with a timeout does return: rclpy's signal
    handler shuts the context down on SIGINT/SIGTERM, and the next call raises
    ExternalShutdownException. So ``spin()`` is a loop of those calls on a future that a
    context shutdown or ``shutdown()`` completes (the loop wakes at once) plus a check every
    ``EVENTS_STOP_CHECK_S``.
    """
    import faulthandler

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.task import Future

    ctx = context if context is not None else rclpy.get_default_context()
    # the pybind11 class that rclpy.experimental.EventsExecutor() wraps; that factory also
    # enables faulthandler (a Python backtrace if the C++ side crashes) and registers wake
    faulthandler.enable()
    base: Any = rclpy_implementation.EventsExecutor

    class StoppableEventsExecutor(base):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__(ctx)
            self._stop: Future = Future()
            self._stopped = False
            ctx.on_shutdown(self.wake)
            ctx.on_shutdown(self._on_context_shutdown)

        def _on_context_shutdown(self) -> None:
            self._stopped = True
            stop = self._stop
            if not stop.done():
                stop.set_result(True)

        def shutdown(self, timeout_sec: float | None = None) -> bool:
            """Stop spinning (``spin()`` returns) and remove the nodes."""
            self._on_context_shutdown()
            return bool(super().shutdown(timeout_sec))

        def spin(self) -> None:
            while ctx.ok() and not self._stopped:
                # a fresh future per call: spin_until_future_complete adds a done callback
                # to the future it is given, which would pile up on a long-lived one
                self._stop = Future()
                if self._stopped or not ctx.ok():
                    break
                self.spin_until_future_complete(self._stop, EVENTS_STOP_CHECK_S)
            if not ctx.ok():
                raise ExternalShutdownException()

    ex: Executor = StoppableEventsExecutor()
    return ex
