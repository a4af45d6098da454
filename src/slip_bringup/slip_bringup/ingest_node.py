"""Common node part of the ingest nodes (imu_ingest, shoe_ingest).

Declares the alignment timing, QoS and side parameters (with descriptors and a validation
callback), owns the StampAligner and publishes per-sensor diagnostics at 1 Hz. Subclasses
create their subscriptions with :meth:`input_qos` and feed :meth:`offer`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Generic, TypeVar

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile

from slip_bringup.core.alignment import (
    AlignedFrame,
    AlignmentError,
    AlignmentTiming,
    StampAligner,
    aligner_from_timing,
    validate_timing,
)
from slip_bringup.node_utils import (
    ERROR,
    OK,
    WARN,
    diagnostic_status,
    diagnostics_timer,
    input_qos,
    run_node,
)

T = TypeVar("T")

_TIMING = ("tolerance", "max_wait", "silence_timeout", "time_jump_reset")


class IngestConfigError(ValueError):
    """An ingest node's parameters are unusable: the message says which and why."""


def float_descriptor(description: str, lo: float, hi: float,
                     read_only: bool = False) -> ParameterDescriptor:
    """ParameterDescriptor of a floating-point parameter with a range."""
    return ParameterDescriptor(
        description=description, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi, step=0.0)],
    )


class AlignedIngestNode(Node, Generic[T]):
    """Base of the ingest nodes: parameters, aligner and diagnostics."""

    def __init__(self, node_name: str, sensors: Sequence[str], defaults: AlignmentTiming,
                 **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.sensors = tuple(sensors)
        self.declare_parameter("side", "", ParameterDescriptor(
            description="side 'left' or 'right'; empty = last namespace component (/left, /right)",
            read_only=True))
        self.declare_parameter("tolerance", defaults.tolerance, float_descriptor(
            "[s] largest distance of a sample stamp from the median stamp of its frame "
            "(keep it below one sample period minus the stamp jitter)", 0.0, 0.05))
        self.declare_parameter("max_wait", defaults.max_wait, float_descriptor(
            "[s] how long (receive time) a sample waits for its partners before it is dropped",
            0.0001, 10.0))
        self.declare_parameter("silence_timeout", defaults.silence_timeout, float_descriptor(
            "[s] a sensor this far behind the newest sample is reported silent", 0.001, 10.0))
        self.declare_parameter("time_jump_reset", defaults.time_jump_reset, float_descriptor(
            "[s] a backwards stamp jump larger than this is a time reset (looped bag)",
            0.01, 1e6))
        self.declare_parameter("input_reliability", "best_effort", ParameterDescriptor(
            description="raw input QoS: best_effort (sensor-data QoS, matches live drivers) or "
                        "reliable (lossless replay from slip_bag play)", read_only=True))
        self.declare_parameter("input_depth", 100, ParameterDescriptor(
            description="raw input subscription history depth", read_only=True,
            integer_range=[IntegerRange(from_value=1, to_value=10000, step=1)]))

        configured = str(self.get_parameter("side").value)
        side = configured or self.get_namespace().strip("/").split("/")[-1]
        if side not in ("left", "right"):
            raise IngestConfigError(
                f"{node_name} needs side 'left' or 'right': set the 'side' parameter or run it in "
                f"namespace /left or /right (got {side!r})"
            )
        self.side = side
        self.timing = self._timing_from_params({})
        error = validate_timing(self.timing)
        if error:
            raise IngestConfigError(error)
        self.aligner: StampAligner[T] = aligner_from_timing(self.sensors, self.timing)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        reliability = str(self.get_parameter("input_reliability").value)
        try:
            self.input_qos: QoSProfile = input_qos(
                reliability, int(self.get_parameter("input_depth").value))
        except ValueError as err:
            raise IngestConfigError(str(err)) from err
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._diag_timer = diagnostics_timer(self, 1.0, self.publish_diagnostics)
        self._last_counts = {s: 0 for s in self.sensors}
        self.output_publisher: Publisher | None = None  # set by the subclass (diagnostics)
        self._last_diag_ns: int | None = None

    # -- parameters ------------------------------------------------------------------------
    def _timing_from_params(self, overrides: dict[str, float]) -> AlignmentTiming:
        values = {k: float(self.get_parameter(k).value) for k in _TIMING}
        values.update(overrides)
        return AlignmentTiming(**values)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        overrides = {p.name: float(p.value) for p in params if p.name in _TIMING}
        if not overrides:
            return SetParametersResult(successful=True)
        timing = self._timing_from_params(overrides)
        error = validate_timing(timing)
        if error:
            return SetParametersResult(successful=False, reason=error)
        stats = self.aligner.stats
        try:
            self.aligner = aligner_from_timing(self.sensors, timing)
        except AlignmentError as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.aligner.stats = stats
        self.timing = timing
        return SetParametersResult(successful=True)

    # -- data ------------------------------------------------------------------------------
    def offer(self, sensor: str, stamp_ns: int, payload: T,
              values: Iterable[float]) -> list[AlignedFrame[T]]:
        """Hand one raw sample to the aligner; returns the frames it completed."""
        return self.aligner.push(sensor, stamp_ns, payload, values, time.monotonic_ns())

    # -- diagnostics -----------------------------------------------------------------------
    def publish_diagnostics(self) -> None:
        """Publish one DiagnosticArray: a status per sensor and one for the frames."""
        now = self.get_clock().now()
        dt = (now.nanoseconds - self._last_diag_ns) * 1e-9 if self._last_diag_ns else 0.0
        self._last_diag_ns = now.nanoseconds
        al = self.aligner
        newest = al.newest_stamp_ns
        silent = dict(al.silent_sensors(newest, round(self.timing.silence_timeout * 1e9))
                      ) if newest is not None else {}
        arr = DiagnosticArray()
        arr.header.stamp = now.to_msg()
        for name in self.sensors:
            st = al.stats[name]
            rate = (st.accepted - self._last_counts[name]) / dt if dt > 0 else 0.0
            self._last_counts[name] = st.accepted
            level, message = OK, "ok"
            if st.accepted == 0:
                level, message = WARN, "no data yet"
            elif name in silent:
                level, message = ERROR, f"silent for {silent[name]:.3f} s: frames blocked"
            elif st.rejected_total:
                level, message = WARN, f"rejected samples, last: {st.last_reject_reason}"
            values: dict[str, object] = {
                "rate_hz": rate, "accepted": st.accepted, "unmatched": st.unmatched,
                "time_resets": st.time_resets, "rejected": st.rejected_total,
            }
            values.update({f"rejected: {k}": v for k, v in st.rejected.items()})
            arr.status.append(diagnostic_status(
                f"{self.get_name()}: {self.side} {name}", level, message, values,
                hardware_id=f"{self.side}_{name}"))
        arr.status.append(diagnostic_status(
            f"{self.get_name()}: {self.side} frames", OK if al.frames else WARN,
            "publishing" if al.frames else "no frame yet",
            {"frames": al.frames, "pending": al.pending(),
             "out_of_order_frames": al.out_of_order_frames,
             "output_subscribers": (self.output_publisher.get_subscription_count()
                                    if self.output_publisher is not None else 0)}))
        self._diag_pub.publish(arr)


def run_ingest(
    factory: Callable[[], Node],
    name: str,
    config_errors: tuple[type[Exception], ...],
    args: list[str] | None = None,
) -> None:
    """``main()`` of an ingest node (ros2/demos shape): init, spin, clean shutdown.

    A configuration error (``config_errors`` or :class:`IngestConfigError`) ends the process
    with status 2 and a one-line message naming what to fix.
    """
    run_node(factory, name, (IngestConfigError, *config_errors), args)
