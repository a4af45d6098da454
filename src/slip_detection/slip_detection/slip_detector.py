"""slip_detector: IMU slip detection of one leg (seed ch. 5), one instance per leg namespace.

Subscribes (relative names, so ``/left/...`` or ``/right/...`` by namespace):
    imu/leg        slip_msgs/LegImu, reliable, depth ``queue_depth`` (read-only parameter,
                   default 1000 = 1 s at 1 kHz: on a loaded host a process can be starved
                   for more than the 100 ms a depth of 100 holds; read as serialized bytes)
Publishes:
    gait_event     slip_msgs/GaitEvent, reliable, depth 100: HEEL_STRIKE, HEEL_OFF, TOE_OFF
    slip_state     slip_msgs/SlipState, reliable, depth ``queue_depth``: one per accepted
                   LegImu sample (serialized directly by core.slip_state_cdr for the 1 kHz
                   rate; the deep history lets a starved subscriber catch up)
    /diagnostics   diagnostic_msgs/DiagnosticArray at ~1 Hz (node clock): sample rate, time
                   since the last sample, gating rejects, detections, heel strikes, v_x^Hip,
                   dropped samples (invalid, duplicate stamp, wrong side), time jumps, gaps,
                   LegImu ``sequence`` gaps (frames lost before the callback).

All algorithms run on the LegImu header stamps (``use_sim_time`` only affects the diagnostics
clock). Parameters: see slip_detection.core.config.PARAMETERS (descriptions and ranges are
declared), plus the subject profile ``subject.*`` (config/subject.yaml) and ``side``
(default: the namespace). A parameter change is validated by
:func:`slip_detection.core.config.validate_values`; an accepted change rebuilds the detector
(it then waits for the next swing; v_x^Hip is kept).

SlipState notes: ``x_s``, ``xdot_s`` and ``covariance`` are NaN while ``ekf_active`` is false
(q1, q2 then carry the tilt-filter angles); ``slip_detected`` stays true from the detection
until the EKF hold time (400 ms) has passed; ``heel_acceleration`` and ``theta_hh_ddot`` are
the low-passed values the indicator uses.
"""

from __future__ import annotations

import math
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from slip_bringup.node_utils import diagnostics_timer, run_node

from slip_detection.core.config import (
    PARAMETERS,
    DetectorConfig,
    ParamValue,
    validate_values,
)
from slip_detection.core.detector import LegSlipDetector, SlipOutput
from slip_detection.core.errors import SlipConfigError
from slip_detection.core.gait_events import GaitEventData
from slip_detection.core.leg_imu_cdr import (
    LegImuCdrError,
    leg_sample,
    read_leg_imu,
    read_leg_imu_sequence,
)
from slip_detection.core.slip_state_cdr import SlipStateWriter
from slip_msgs.msg import GaitEvent, LegImu, SlipState

#: pipeline topics: reliable, depth 100 (lose nothing on replay)
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE
)
_NAN16 = [math.nan] * 16


def _stamp(ns: int) -> Time:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


class SlipDetectorNode(Node):
    """Gait events, EKF slip estimation and slip indicator of one leg."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, build the detector, create the subscription and publishers."""
        super().__init__("slip_detector", **kwargs)
        for spec in PARAMETERS:
            desc = ParameterDescriptor(description=spec.description)
            if not isinstance(spec.default, bool) and spec.lo is not None and spec.hi is not None:
                desc.floating_point_range = [
                    FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi))
                ]
            default = spec.default if isinstance(spec.default, bool) else float(spec.default)
            self.declare_parameter(spec.name, default, desc)
        ns_side = self.get_namespace().strip("/").split("/")[-1]
        self.side = str(self.declare_parameter(
            "side", ns_side, ParameterDescriptor(
                description="leg: left or right (default: the namespace)", read_only=True,
                type=ParameterType.PARAMETER_STRING)).value)
        if self.side not in ("left", "right"):
            raise SlipConfigError(
                f"side must be 'left' or 'right' (got {self.side!r}): run in namespace /left "
                "or /right or set the side parameter")
        queue_depth = int(self.declare_parameter(
            "queue_depth", 1000, ParameterDescriptor(
                description="[samples] history depth of the reliable imu/leg subscription and "
                "slip_state publisher (1000 = 1 s at 1 kHz)", read_only=True,
                type=ParameterType.PARAMETER_INTEGER,
                integer_range=[IntegerRange(from_value=1, to_value=100000, step=1)])).value)
        self._values = {s.name: self._param_value(s.name) for s in PARAMETERS}
        self.cfg = DetectorConfig.from_values(self._values)
        self.detector = LegSlipDetector(self.cfg)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)

        self._frame_id = f"{self.side}_leg"
        self._writer = SlipStateWriter(self._frame_id, self.side)
        self._t0_ns: int | None = None
        self._wrong_side = 0
        self._malformed = 0
        self._last_seq: int | None = None
        self._seq_lost = 0  # LegImu frames missing from the sequence (lost before this node)
        self._last_rx_ns: int | None = None
        self._period_samples = 0
        self._last_diag_ns = self.get_clock().now().nanoseconds
        deep_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=queue_depth,
                              reliability=ReliabilityPolicy.RELIABLE)
        self._pub_state = self.create_publisher(SlipState, "slip_state", deep_qos)
        self._pub_event = self.create_publisher(GaitEvent, "gait_event", STATE_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._sub = self.create_subscription(
            LegImu, "imu/leg", self._on_leg_imu, deep_qos, raw=True)
        self._timer = diagnostics_timer(self, 1.0, self._publish_diagnostics)
        self.get_logger().info(
            f"{self.side} leg: {self._sub.topic_name} -> {self._pub_state.topic_name}, "
            f"{self._pub_event.topic_name} (gamma {self._values['indicator.gamma_deg_s2']} "
            f"deg/s^2, S_s {self._values['indicator.slip_threshold']} m/s^2)")

    # ------------------------------------------------------------------ parameters
    def _param_value(self, name: str) -> ParamValue:
        value = self.get_parameter(name).value
        if isinstance(value, bool | int | float):
            return value
        raise SlipConfigError(f"parameter {name} must be a number or bool, got {value!r}")

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        proposed = dict(self._values)
        for p in params:
            if p.name in proposed:
                proposed[p.name] = p.value
        err = validate_values(proposed)
        return SetParametersResult(successful=err is None, reason=err or "")

    def _after_set_parameters(self, params: list[Parameter]) -> None:
        changed = False
        for p in params:
            if p.name in self._values:
                self._values[p.name] = p.value
                changed = True
        if changed:
            v_hip, from_walk = self.detector.v_hip, self.detector.v_hip_from_walking
            counters = self.detector.counters
            self.cfg = DetectorConfig.from_values(self._values)
            self.detector = LegSlipDetector(self.cfg)
            self.detector.v_hip, self.detector.v_hip_from_walking = v_hip, from_walk
            self.detector.counters = counters
            self.get_logger().info("parameters changed: detector rebuilt (waits for a swing)")

    # ------------------------------------------------------------------ data path
    def _on_leg_imu(self, data: bytes) -> None:
        self._last_rx_ns = self.get_clock().now().nanoseconds
        try:
            stamp_ns, side, samples, _ = read_leg_imu(data)
        except LegImuCdrError as err:
            self._malformed += 1
            self.get_logger().warning(f"dropped a malformed LegImu: {err}",
                                      throttle_duration_sec=5.0)
            return
        if side != self.side:
            self._wrong_side += 1
            self.get_logger().warning(f"dropped LegImu of side {side!r} (this is {self.side})",
                                      throttle_duration_sec=5.0)
            return
        seq = read_leg_imu_sequence(data)
        if self._last_seq is not None:
            gap = (seq - self._last_seq - 1) & 0xFFFFFFFF
            if gap < 1_000_000:  # else: the publisher restarted (sequence went back)
                self._seq_lost += gap
        self._last_seq = seq
        if self._t0_ns is None:
            self._t0_ns = stamp_ns
        t = (stamp_ns - self._t0_ns) * 1e-9
        out, events = self.detector.process(leg_sample(t, samples))
        for ev in events:
            self._pub_event.publish(self._event_msg(ev, stamp_ns))
        if out is not None:
            self._period_samples += 1
            self._pub_state.publish(self._state_bytes(out, stamp_ns))

    def _abs_ns(self, t: float) -> int:
        assert self._t0_ns is not None
        return self._t0_ns + round(t * 1e9)

    def _event_msg(self, ev: GaitEventData, now_ns: int) -> GaitEvent:
        msg = GaitEvent()
        msg.header.stamp = _stamp(self._abs_ns(ev.stamp))
        msg.header.frame_id = self._frame_id
        msg.side = self.side
        msg.event = ev.kind
        msg.stride_time = ev.stride_time
        msg.detection_delay = ev.detection_delay
        return msg

    def _state_bytes(self, o: SlipOutput, stamp_ns: int) -> bytes:
        """Serialized SlipState (written directly: ~10x cheaper than a message object)."""
        return self._writer.write(
            stamp_ns, o.in_stance, o.ekf_active, o.slip_indicator, o.slip_threshold,
            o.slip_detected,
            0 if math.isnan(o.detection_stamp) else self._abs_ns(o.detection_stamp),
            0 if math.isnan(o.heel_strike_stamp) else self._abs_ns(o.heel_strike_stamp),
            o.time_since_heel_strike, o.x_s, o.xdot_s, o.q1, o.q2,
            o.covariance.tolist() if o.ekf_active else _NAN16,
            o.v_hip, o.theta_hh_ddot, o.heel_acceleration)

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        now = self.get_clock().now()
        now_ns = now.nanoseconds
        period = max((now_ns - self._last_diag_ns) * 1e-9, 1e-9)
        self._last_diag_ns = now_ns
        rate = self._period_samples / period
        self._period_samples = 0
        c = self.detector.counters
        since = math.inf if self._last_rx_ns is None else (now_ns - self._last_rx_ns) * 1e-9
        level, message = DiagnosticStatus.OK, "ok"
        if self._last_rx_ns is None:
            level, message = DiagnosticStatus.WARN, "no LegImu received yet"
        elif since > 0.5:
            level, message = DiagnosticStatus.ERROR, f"no LegImu for {since:.1f} s"
        elif c.time_jumps or c.gaps or c.invalid_samples or self._wrong_side or self._seq_lost:
            level, message = DiagnosticStatus.WARN, "input problems (see counters); recovered"
        values = {
            "side": self.side,
            "rate [Hz]": f"{rate:.1f}",
            "time since last sample [s]": f"{since:.3f}",
            "samples": str(c.samples),
            "heel strikes": str(c.heel_strikes),
            "heel offs": str(c.heel_offs),
            "detections": str(c.detections),
            "detections by the EKF slide rule": str(c.slide_detections),
            "gating rejects": str(c.gate_rejects),
            "gate recoveries": str(c.gate_recoveries),
            "invalid samples": str(c.invalid_samples),
            "duplicate stamps": str(c.duplicate_stamps),
            "time jumps": str(c.time_jumps),
            "gaps": str(c.gaps),
            "wrong side": str(self._wrong_side),
            "malformed": str(self._malformed),
            "sequence gaps (LegImu lost upstream or in the queue)": str(self._seq_lost),
            "v_hip [m/s]": f"{self.detector.v_hip:.3f}",
            "v_hip from walking": str(self.detector.v_hip_from_walking),
            "in stance": str(self.detector.events.in_stance),
        }
        status = DiagnosticStatus(
            level=level, name=f"slip_detector: {self.side}", message=message,
            hardware_id=f"{self.side}_leg",
            values=[KeyValue(key=k, value=v) for k, v in values.items()])
        arr = DiagnosticArray()
        arr.header.stamp = now.to_msg()
        arr.status = [status]
        self._pub_diag.publish(arr)


def main(args: list[str] | None = None) -> None:
    """Run one slip_detector node (configuration error: exit status 2)."""
    run_node(SlipDetectorNode, "slip_detector", (SlipConfigError,), args)


if __name__ == "__main__":
    main()
