"""balance_controller: capture-point hybrid balance recovery and ROKAD knee assist (seed ch. 6).

Subscribes (both legs, reliable, to lose nothing on replay; depth 1000 for SlipState, 400
for ContactPatch, 100 for GaitEvent: a backlog the producers catch up on is not dropped):
    /left/slip_state, /right/slip_state        slip_msgs/SlipState (EKF q1, q2, x_s, xdot_s, v_hip)
    /left/gait_event, /right/gait_event        slip_msgs/GaitEvent (heel strike, toe-off)
    /left/contact_patch, /right/contact_patch  slip_msgs/ContactPatch (contact, COP -> ZMP)
    SlipState and ContactPatch are read as serialized bytes (raw subscriptions, the fields the
    controller uses: ~10x cheaper than message objects at 2 x 1 kHz); a malformed buffer is
    dropped and counted (``malformed_inputs`` in /diagnostics).
Publishes:
    /balance/recovery_target  slip_msgs/RecoveryTarget, reliable, depth 100, one per control step
    /rokad/assist_command     slip_msgs/AssistCommand, reliable, depth 100, one per control step
    /diagnostics              diagnostic_msgs/DiagnosticArray, about 1 Hz (node clock)

A control step runs on every SlipState of the current stance leg (or of any leg while the
stance leg is unknown or silent), at that message's header.stamp: the algorithm never reads
the wall clock, so the node works on replay with use_sim_time. The subject profile
(config/subject.yaml) gives the LIP masses and height; config/balance_controller.yaml the
gains. Bad input (non-finite state, stale or missing ContactPatch, contradictory phases)
never stops the node: the ZMP falls back to the model, the assist falls back to disengaged,
and /diagnostics says why.
"""

from __future__ import annotations

import math
import struct
import time
from collections import deque
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from slip_bringup.node_utils import diagnostics_timer, spin_node

from balance_control.core.errors import BalanceControlError
from balance_control.core.recovery import BalanceRecovery, RecoveryOutput
from balance_control.params import (
    PARAMETER_SPECS,
    ParamSpec,
    build_recovery_config,
    validate_parameters,
)
from slip_msgs.msg import AssistCommand, ContactPatch, GaitEvent, RecoveryTarget, SlipState

STATE_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100
)
#: SlipState: as deep as slip_detector's queue_depth (1 s at 1 kHz): when the process falls
#: behind, the detector catches up on its LegImu backlog in a burst and a 100-deep reader here
#: overwrote most of it (a full-graph soak on a loaded host lost 60 % of the SlipStates)
SLIP_STATE_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1000
)
#: ContactPatch: 2 s at 200 Hz, for the same reason (as deep as contact_estimator's writer)
CONTACT_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=400
)
SIDES = ("left", "right")


def _stamp_s(stamp: Any) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


_II = struct.Struct("<iI")
_5D = struct.Struct("<5d")
_D = struct.Struct("<d")


def read_slip_state(data: bytes) -> tuple[float, bool, bool, float, float, float, float, float,
                                          float, float, bool]:
    """The SlipState fields the controller uses, from its CDR bytes (raw subscription).

    (stamp, in_stance, slip_detected, detection_stamp, heel_strike_stamp, x_s, xdot_s, q1, q2,
    v_hip, ekf_active), stamps in seconds; 2 us instead of 23 us for deserialize_message.
    Raises struct.error or IndexError on a short buffer.
    """
    b = memoryview(data)[4:]  # after the CDR encapsulation header
    sec, nsec = _II.unpack_from(b, 0)
    off = _skip_strings(b, 8, 2)  # header.frame_id, side
    in_stance, ekf_active = b[off] != 0, b[off + 1] != 0
    off = ((off + 2 + 7) & ~7) + 16  # slip_indicator, slip_threshold
    slip_detected = b[off] != 0
    off = (off + 1 + 3) & ~3
    ds, dn = _II.unpack_from(b, off)
    hs, hn = _II.unpack_from(b, off + 8)
    off = (off + 16 + 7) & ~7
    _t, x_s, xdot_s, q1, q2 = _5D.unpack_from(b, off)
    (v_hip,) = _D.unpack_from(b, off + 40 + 16 * 8)  # after the 4x4 covariance
    return (sec + 1e-9 * nsec, in_stance, slip_detected, ds + 1e-9 * dn, hs + 1e-9 * hn,
            x_s, xdot_s, q1, q2, v_hip, ekf_active)


def _skip_strings(b: memoryview, off: int, n: int) -> int:
    for _ in range(n):
        off = (off + 3) & ~3
        off += 4 + int.from_bytes(b[off:off + 4], "little")
    return off


def read_contact_patch(data: bytes) -> tuple[float, bool, float, float]:
    """(stamp [s], in_contact, cop.x, normal_force) of a serialized ContactPatch.

    Skips the grids without building them (raw subscription; a ContactPatch object carries
    six arrays of rows x cols cells). Raises struct.error or IndexError on a short buffer.
    """
    b = memoryview(data)[4:]
    sec, nsec = _II.unpack_from(b, 0)
    off = _skip_strings(b, 8, 2)  # header.frame_id, side
    in_contact = b[off + 1] != 0  # after model (uint8)
    off = ((off + 2 + 3) & ~3) + 8  # rows, cols
    off = ((off + 7) & ~7) + 24  # cell_size, origin_x, origin_y
    for size in (4, 4, 4, 4, 4, 1):  # 5 float32 grids, cell_state bytes
        off = (off + 3) & ~3
        off += 4 + size * int.from_bytes(b[off:off + 4], "little")
    off = (off + 7) & ~7
    cop_x, = _D.unpack_from(b, off)
    normal_force, = _D.unpack_from(b, off + 48)  # after cop (3) and total_force (3)
    return sec + 1e-9 * nsec, in_contact, cop_x, normal_force


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.low is not None and spec.high is not None and isinstance(spec.default, float):
        desc.floating_point_range = [
            FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)
        ]
    return desc


class BalanceController(Node):
    """Wires SlipState/GaitEvent/ContactPatch into the recovery core and publishes its result."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("balance_controller", **kwargs)
        for spec in PARAMETER_SPECS:
            self.declare_parameter(spec.name, spec.default, _descriptor(spec))
        values = self._values()
        error = validate_parameters(values)
        if error is not None:
            raise BalanceControlError(f"balance_controller parameters: {error}")
        self._values_now = values
        self.recovery = BalanceRecovery(build_recovery_config(values))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._target_pub = self.create_publisher(
            RecoveryTarget, "/balance/recovery_target", STATE_QOS
        )
        self._assist_pub = self.create_publisher(AssistCommand, "/rokad/assist_command", STATE_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._subs = []
        for side in SIDES:
            self._subs.append(
                self.create_subscription(
                    SlipState, f"/{side}/slip_state", self._slip_cb(side), SLIP_STATE_QOS,
                    raw=True,
                )
            )
            self._subs.append(
                self.create_subscription(
                    GaitEvent, f"/{side}/gait_event", self._event_cb(side), STATE_QOS
                )
            )
            self._subs.append(
                self.create_subscription(
                    ContactPatch, f"/{side}/contact_patch", self._contact_cb(side), CONTACT_QOS,
                    raw=True,
                )
            )
        self._steps = 0
        self._malformed = 0
        #: messages in and out since start (diagnostics: a soak counts them per stage)
        self._inputs = {f"{k}_in_{side}": 0 for k in ("slip_states", "contact_patches")
                        for side in SIDES}
        self._inputs["assist_commands_out"] = 0
        self._zmp_fallbacks = 0
        self._unavailable = 0
        self._period: dict[str, int] = {}
        self._reset_period()
        self._invalid_states = 0
        self._errors = 0
        self._contradictions = 0
        self._last_contradiction = ""
        self._last_error = ""
        self._last_output: RecoveryOutput | None = None
        self._last_step_stamp = math.nan
        self._last_publish: tuple[float, int, int] = (math.nan, -1, -1)
        self._step_costs: deque[float] = deque(maxlen=1000)
        period = float(self.get_parameter("diagnostics_period").value)
        self._diag_timer = diagnostics_timer(self, period, self._publish_diagnostics)
        self.get_logger().info(
            f"balance_controller: m1={self.recovery.config.lip.m1:.2f} kg, "
            f"m2={self.recovery.config.lip.m2:.2f} kg, z_c={self.recovery.config.lip.z_c:.3f} m, "
            f"ROKAD on the {self.recovery.config.device_side} leg"
        )

    # -- parameters --------------------------------------------------------------------------
    def _values(self) -> dict[str, Any]:
        return {spec.name: self.get_parameter(spec.name).value for spec in PARAMETER_SPECS}

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = dict(self._values_now)
        for p in params:
            values[p.name] = p.value
        error = validate_parameters(values)
        if error is not None:
            return SetParametersResult(successful=False, reason=error)
        try:
            config = build_recovery_config(values)
        except BalanceControlError as err:
            return SetParametersResult(successful=False, reason=str(err))
        self._values_now = values
        self.recovery = BalanceRecovery(config)
        return SetParametersResult(successful=True)

    # -- inputs ------------------------------------------------------------------------------
    def _slip_cb(self, side: str) -> Any:
        slip_key = f"slip_states_in_{side}"

        def on_slip(data: bytes) -> None:
            try:
                (stamp, in_stance, detected, det_stamp, hs_stamp, x_s, xdot_s, q1, q2, v_hip,
                 ekf_active) = read_slip_state(data)
            except (struct.error, IndexError) as err:
                self._malformed_input(f"SlipState of {len(data)} bytes: {err}")
                return
            self._inputs[slip_key] += 1
            accepted = self.recovery.on_slip_state(
                side, stamp, in_stance, detected, det_stamp, hs_stamp, x_s, xdot_s, q1, q2,
                v_hip, ekf_active,
            )
            if not accepted:
                return
            last = self._last_output
            stance = last.decision.stance_side if last is not None else ""
            age = stamp - self._last_step_stamp
            # stance leg silent for a while, or the clock jumped back (replay restarted)
            silent = not math.isfinite(age) or age > 2.0 * self.recovery.config.phase.stale_after
            silent = silent or age < 0.0
            if side == stance or not stance or silent:
                self._step(stamp)

        return on_slip

    def _event_cb(self, side: str) -> Any:
        def on_event(msg: GaitEvent) -> None:
            self.recovery.on_gait_event(side, _stamp_s(msg.header.stamp), int(msg.event))

        return on_event

    def _contact_cb(self, side: str) -> Any:
        contact_key = f"contact_patches_in_{side}"

        def on_contact(data: bytes) -> None:
            try:
                stamp, in_contact, cop_x, normal_force = read_contact_patch(data)
            except (struct.error, IndexError) as err:
                self._malformed_input(f"ContactPatch of {len(data)} bytes: {err}")
                return
            self._inputs[contact_key] += 1
            self.recovery.on_contact_patch(side, stamp, in_contact, cop_x, normal_force)

        return on_contact

    def _malformed_input(self, what: str) -> None:
        self._malformed += 1
        self.get_logger().warning(f"dropped a malformed {what}", throttle_duration_sec=5.0)

    # -- step --------------------------------------------------------------------------------
    def _step(self, stamp: float) -> None:
        t0 = time.perf_counter()
        try:
            out = self.recovery.step(stamp)
        except (BalanceControlError, ValueError, ArithmeticError) as err:
            self._errors += 1
            self._period["errors"] += 1
            self._last_error = str(err)
            self.get_logger().warning(
                f"control step failed, assist disengaged: {err}", throttle_duration_sec=1.0
            )
            self._publish_safe(stamp)
            return
        self._step_costs.append(time.perf_counter() - t0)
        self._steps += 1
        self._last_step_stamp = stamp
        self._last_output = out
        self._period["steps"] += 1
        if out.zmp_fallback:
            self._zmp_fallbacks += 1
            self._period["zmp_fallback"] += 1
        if out.state_invalid:
            self._invalid_states += 1
            self._period["invalid"] += 1
        if not out.state_available:
            self._unavailable += 1
        if out.decision.contradictions:
            self._contradictions += 1
            self._period["contradictions"] += 1
            self._last_contradiction = "; ".join(out.decision.contradictions)
        if self._should_publish(out):
            self._publish(out)
            self._last_publish = (out.stamp, int(out.decision.phase), int(out.assist.mode))

    def _should_publish(self, out: RecoveryOutput) -> bool:
        """Every step during a recovery or an assist; otherwise at ``output_rate_idle``.

        The zero-authority standby (clutch pre-engaged, assist phase NONE) is idle output: its
        commands do not change and last ``command_duration`` (50 ms > 1 / 100 Hz).
        """
        if out.decision.slip_active or int(out.assist.assist_phase) != 0:
            return True
        stamp, phase, mode = self._last_publish
        if int(out.decision.phase) != phase or int(out.assist.mode) != mode:
            return True
        rate = float(self.get_parameter("output_rate_idle").value)
        age = out.stamp - stamp
        return not math.isfinite(age) or age < 0.0 or age >= 1.0 / rate - 1e-9

    def _header(self, msg: Any, stamp: float, frame: str) -> None:
        sec = math.floor(stamp)
        msg.header.stamp.sec = int(sec)
        msg.header.stamp.nanosec = min(round((stamp - sec) * 1e9), 999_999_999)
        msg.header.frame_id = frame

    def _publish_safe(self, stamp: float) -> None:
        cmd = AssistCommand()
        self._header(cmd, stamp, "")
        cmd.side = self.recovery.config.device_side
        cmd.mode = AssistCommand.MODE_DISENGAGED
        cmd.assist_phase = AssistCommand.ASSIST_NONE
        cmd.duration = self.recovery.config.assist.command_duration
        self._assist_pub.publish(cmd)
        self._inputs["assist_commands_out"] += 1

    def _publish(self, out: RecoveryOutput) -> None:
        stance = out.decision.stance_side
        tgt = RecoveryTarget()
        self._header(tgt, out.stamp, f"{stance}_stance_heel" if stance else "")
        tgt.phase = int(out.decision.phase)
        tgt.stance_side = stance
        tgt.slip_active = out.decision.slip_active
        tgt.com_x = out.com_x
        tgt.com_velocity = out.com_velocity
        nan = math.nan
        est, ctl = out.estimate, out.control
        tgt.x1 = est.x1 if est else nan
        tgt.x_s = est.x_s if est else nan
        tgt.xdot_s = est.v_s if est else nan
        tgt.delta = est.delta if est else nan
        tgt.capture_point = ctl.xi if ctl else nan
        tgt.capture_point_desired = ctl.xi_desired if ctl else nan
        if est is not None and ctl is not None:
            tgt.zmp = est.zmp if math.isfinite(est.zmp) else est.x_s + ctl.zmp_target
        else:
            tgt.zmp = nan
        tgt.zmp_target = ctl.zmp_target if ctl else nan
        tgt.zmp_limit = ctl.zmp_limit if ctl else nan
        tgt.omega = ctl.omega if ctl else nan
        tgt.slip_duration_predicted = out.slip_duration_predicted
        tgt.step_time = out.step_time
        tgt.step_length_desired = out.step_length_desired
        tgt.compensatory_step_required = bool(ctl.step_required) if ctl else False
        self._target_pub.publish(tgt)
        a = out.assist
        cmd = AssistCommand()
        self._header(cmd, out.stamp, "")
        cmd.side = self.recovery.config.device_side
        cmd.mode = int(a.mode)
        cmd.assist_phase = int(a.assist_phase)
        cmd.knee_angle_target = a.knee_angle_target
        cmd.knee_velocity_target = a.knee_velocity_target
        cmd.stiffness = a.stiffness
        cmd.damping = a.damping
        cmd.feedforward_torque = a.feedforward_torque
        cmd.torque_limit = a.torque_limit
        cmd.duration = a.duration
        self._assist_pub.publish(cmd)
        self._inputs["assist_commands_out"] += 1

    # -- diagnostics -------------------------------------------------------------------------
    def _reset_period(self) -> None:
        self._period = dict.fromkeys(
            ("steps", "invalid", "zmp_fallback", "contradictions", "errors"), 0
        )

    def _publish_diagnostics(self) -> None:
        st = DiagnosticStatus()
        st.name = "balance_controller: recovery"
        st.hardware_id = "balance_control"
        out = self._last_output
        level, message = DiagnosticStatus.OK, "running"
        per = self._period
        problems = []
        if per["invalid"]:
            problems.append(
                f"{per['invalid']} steps with a non-finite LIP state (ZMP at the ankle)"
            )
        if per["zmp_fallback"]:
            problems.append(f"{per['zmp_fallback']} steps without a ContactPatch ZMP (model ZMP)")
        if per["contradictions"]:
            problems.append(f"contradictory phase inputs: {self._last_contradiction}")
        if per["errors"]:
            problems.append(f"{per['errors']} failed steps: {self._last_error}")
        if self._steps == 0:
            level, message = DiagnosticStatus.WARN, "no SlipState received yet"
        elif problems:
            level, message = DiagnosticStatus.WARN, "; ".join(problems)
        elif per["steps"] == 0:
            message = "idle: no control step in the last period"
        st.level = level
        st.message = message
        costs = sorted(self._step_costs)
        median_us = 1e6 * costs[len(costs) // 2] if costs else math.nan
        values = {
            "phase": str(int(out.decision.phase)) if out else "none",
            "stance_side": out.decision.stance_side if out else "",
            "slip_active": str(out.decision.slip_active) if out else "False",
            "steps": str(self._steps),
            "zmp_fallback_steps": str(self._zmp_fallbacks),
            "state_unavailable_steps": str(self._unavailable),
            "invalid_state_steps": str(self._invalid_states),
            "contradictory_steps": str(self._contradictions),
            "last_contradiction": self._last_contradiction,
            "rejected_inputs": str(self.recovery.rejected_inputs),
            "malformed_inputs": str(self._malformed),
            **{k: str(v) for k, v in self._inputs.items()},
            "step_errors": str(self._errors),
            "last_error": self._last_error,
            "median_step_cost_us": f"{median_us:.1f}",
        }
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        self._reset_period()
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self._diag_pub.publish(arr)


def main(args: list[str] | None = None) -> None:
    """Run the balance_controller node (on slip_bringup's make_executor: EventsExecutor)."""
    rclpy.init(args=args)
    node = None
    try:
        node = BalanceController()
        spin_node(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except BalanceControlError as err:
        print(f"balance_controller: configuration error: {err}", flush=True)
        raise SystemExit(2) from err
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
