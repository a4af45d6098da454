"""Small ROS-side helpers shared by SlipGuard nodes (message/time conversion, QoS, diagnostics).

Only conversions live here; no algorithm does.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.executors import Executor, MultiThreadedExecutor, SingleThreadedExecutor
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


EXECUTOR_ENV = "SLIPGUARD_EXECUTOR"


def make_executor(kind: str | None = None) -> Executor:
    """The executor a SlipGuard process spins.

    Args:
        kind: ``single`` (SingleThreadedExecutor, the default), ``multi``
            (MultiThreadedExecutor) or ``events`` (rclpy.experimental.EventsExecutor, several
            times less overhead per callback; experimental in Jazzy). None reads the
            ``SLIPGUARD_EXECUTOR`` environment variable.
    """
    kind = kind or os.environ.get(EXECUTOR_ENV, "single")
    if kind == "single":
        return SingleThreadedExecutor()
    if kind == "multi":
        return MultiThreadedExecutor()
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    raise ValueError(f"{EXECUTOR_ENV} must be single, multi or events, got {kind!r}")
