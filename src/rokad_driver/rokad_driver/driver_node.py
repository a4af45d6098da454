"""rokad_driver: lifecycle driver of the ROKAD knee device over CAN (seed ch. 6.6-6.7).

Interfaces (all reliable; pipeline topics depth 100 so nothing is lost on replay):

* sub ``/rokad/assist_command`` slip_msgs/AssistCommand (reliable, depth 100): the newest valid
  command is active until ``header.stamp + duration`` (ROS clock) and at most
  ``command_timeout`` after its arrival (steady clock); NaN or out-of-range fields are rejected
  or clamped with a diagnostic, never forwarded.
* pub ``/rokad/state`` slip_msgs/RokadState (reliable, depth 100) at ``state_rate``.
* pub ``/rokad/joint_states`` sensor_msgs/JointState (reliable, depth 100) at ``state_rate``:
  joint ``<side>_knee``, position = knee potentiometer, velocity, effort = spring torque.
* pub ``/diagnostics`` diagnostic_msgs/DiagnosticArray (reliable, depth 10) at 1 Hz.
* services ``/rokad/arm``, ``/rokad/disarm``, ``/rokad/clear_fault``, ``/rokad/estop``
  (slip_msgs/RokadRequest). Absolute names, like the topics, so one driver per graph; remap
  them for a second leg.

Lifecycle: configure opens the bus (``interface``, ``channel``, ``bitrate``) and starts a
python-can Notifier; activate starts the command loop (DISARMED); deactivate, cleanup and
shutdown send the safe state first. ``autostart`` configures and activates at start-up.
Bus watchdogs run on the steady clock (they supervise real-time frames), command expiry on
the ROS clock of the AssistCommand stamps (``use_sim_time`` honoured).
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections import deque
from typing import Any

import can
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from rokad_driver.core.control import AssistLimits, AssistTarget
from rokad_driver.core.errors import RokadError
from rokad_driver.core.host import HostConfig, RokadHost
from rokad_driver.core.params import validate_driver
from rokad_driver.core.protocol import RokadProtocol
from rokad_driver.core.safety import SafetyConfig, Transition
from rokad_driver.core.states import RokadStateId, fault_names
from rokad_driver.threads import (
    collect_before_threads,
    prepare_to_spin,
    python_signal_handlers,
    signals_blocked,
)
from slip_msgs.msg import AssistCommand, RokadState
from slip_msgs.srv import RokadRequest

PIPELINE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def _stamp_to_sec(stamp: Any) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


class _RxListener(can.Listener):
    """Notifier listener: frames to the host core, exceptions latched as CAN errors."""

    def __init__(self, host: RokadHost) -> None:
        self.host = host
        self.errors = 0

    def on_message_received(self, msg: can.Message) -> None:
        self.host.on_can_message(msg, time.monotonic())

    def on_error(self, exc: Exception) -> None:
        self.errors += 1
        self.host.on_listener_error(exc, time.monotonic())


def _fdesc(text: str, lo: float, hi: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, floating_point_range=[
        FloatingPointRange(from_value=lo, to_value=hi, step=0.0)])


class RokadDriverNode(LifecycleNode):
    """Lifecycle node wrapping :class:`RokadHost` (protocol + safety + assist law)."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, create interfaces; the bus opens in on_configure."""
        super().__init__("rokad_driver", **kwargs)
        d = self.declare_parameter
        d("interface", "virtual", ParameterDescriptor(
            description="python-can interface: socketcan on a real device, virtual in tests"))
        d("channel", "rokad0", ParameterDescriptor(description="CAN channel (vcan0, can0, ...)"))
        d("bitrate", 1_000_000, ParameterDescriptor(
            description="CAN bit rate [bit/s] (classic CAN)", integer_range=[
                IntegerRange(from_value=125_000, to_value=1_000_000, step=0)]))
        d("dbc_path", "", ParameterDescriptor(description="rokad.dbc ('' = config/rokad.dbc)"))
        d("side", "right", ParameterDescriptor(description="leg wearing the device"))
        d("command_rate", 500.0, _fdesc("HOST_COMMAND rate [Hz]", 50.0, 2000.0))
        d("send_on_command", True, ParameterDescriptor(
            description="also send a HOST_COMMAND as soon as an AssistCommand is accepted "
                        "(at most every min_command_gap), not only on the next periodic tick"))
        d("min_command_gap", 0.0005, _fdesc(
            "shortest interval between two HOST_COMMAND frames [s] (bus load bound)",
            0.0001, 0.02))
        d("state_rate", 100.0, _fdesc("RokadState/JointState rate [Hz]", 1.0, 1000.0))
        d("diagnostics_rate", 1.0, _fdesc("/diagnostics rate [Hz]", 0.1, 10.0))
        d("command_timeout", 0.1, _fdesc("max AssistCommand age after arrival [s]", 0.005, 2.0))
        d("status_timeout", 0.05, _fdesc("device status watchdog [s]", 0.002, 1.0))
        d("heartbeat_timeout", 0.3, _fdesc("device heartbeat watchdog [s]", 0.05, 5.0))
        d("max_counter_gap", 1, ParameterDescriptor(
            description="accepted counter step (1 = no lost frame tolerated)",
            integer_range=[IntegerRange(from_value=1, to_value=14, step=1)]))
        d("torque_slew_rate", 4500.0, _fdesc("max rise rate of |torque| [N m/s]", 10.0, 1e5))
        d("range_margin_deg", 5.0, _fdesc("torque fade zone before a knee stop [deg]", 0.5, 30.0))
        d("speed_release_deg_s", 288.0, _fdesc(
            "knee speed at which the clutch is released (non-latching) [deg/s]", 30.0, 360.0))
        d("speed_resume_deg_s", 216.0, _fdesc(
            "knee speed below which the assist resumes after a speed release [deg/s]", 10.0,
            360.0))
        d("max_stiffness", 1000.0, _fdesc("AssistCommand stiffness clamp [N m/rad]", 0.0, 5000.))
        d("max_damping", 50.0, _fdesc("AssistCommand damping clamp [N m s/rad]", 0.0, 500.0))
        d("max_duration", 0.5, _fdesc("AssistCommand duration clamp [s]", 0.01, 5.0))
        d("autostart", True, ParameterDescriptor(description="configure + activate at start"))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.bus: can.BusABC | None = None
        self.notifier: can.Notifier | None = None
        self.listener: _RxListener | None = None
        self.host: RokadHost | None = None
        self._active = False
        self._bus_lock = threading.Lock()
        #: send times of the command loop (steady clock) for jitter statistics
        self.loop_times: deque[float] = deque(maxlen=5000)
        self._cycles = 0  # periodic command cycles run (the notifier is checked every 50th)
        self.side = str(self.get_parameter("side").value)

        self._io_group = MutuallyExclusiveCallbackGroup()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # The command loop is a dedicated thread on the monotonic clock (a fixed-rate timer
        # that never waits behind executor callbacks); it starts on activate.
        self._loop_stop = threading.Event()
        #: set by an accepted AssistCommand: the loop sends it without waiting for its tick
        self._command_kick = threading.Event()
        self._loop_thread: threading.Thread | None = None
        self._logged_state = RokadStateId.DISARMED
        self._state_timer = self.create_timer(
            1.0 / float(self.get_parameter("state_rate").value), self._on_state_timer,
            callback_group=self._io_group, clock=steady, autostart=False)
        self._diag_timer = self.create_timer(
            1.0 / float(self.get_parameter("diagnostics_rate").value), self._on_diag_timer,
            callback_group=self._io_group, clock=steady)
        self.state_pub = self.create_lifecycle_publisher(RokadState, "/rokad/state",
                                                         PIPELINE_QOS)
        self.joint_pub = self.create_lifecycle_publisher(JointState, "/rokad/joint_states",
                                                         PIPELINE_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(AssistCommand, "/rokad/assist_command", self._on_assist,
                                 PIPELINE_QOS, callback_group=self._io_group)
        for name, handler in (("arm", self._srv_arm), ("disarm", self._srv_disarm),
                              ("clear_fault", self._srv_clear), ("estop", self._srv_estop)):
            self.create_service(RokadRequest, f"/rokad/{name}", handler,
                                callback_group=self._io_group)
        if bool(self.get_parameter("autostart").value):
            self.trigger_configure()
            if self.host is not None:
                self.trigger_activate()

    # ------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = {p.name: p.value for p in params}
        err = validate_driver(values)
        if err is None and self._active and {"interface", "channel", "bitrate", "command_rate",
                                             "dbc_path", "send_on_command",
                                             "min_command_gap"} & values.keys():
            err = "bus and rate parameters change only while inactive (deactivate first)"
        return SetParametersResult(successful=err is None, reason=err or "")

    def _host_config(self) -> HostConfig:
        g = self.get_parameter
        return HostConfig(
            command_timeout=float(g("command_timeout").value),
            max_counter_gap=int(g("max_counter_gap").value),
            torque_slew_rate=float(g("torque_slew_rate").value),
            range_margin=math.radians(float(g("range_margin_deg").value)),
            speed_release=math.radians(float(g("speed_release_deg_s").value)),
            speed_resume=math.radians(float(g("speed_resume_deg_s").value)),
            assist_limits=AssistLimits(float(g("max_stiffness").value),
                                       float(g("max_damping").value),
                                       float(g("max_duration").value)),
            safety=SafetyConfig(status_timeout=float(g("status_timeout").value),
                                heartbeat_timeout=float(g("heartbeat_timeout").value)),
        )

    # ------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the DBC, open the bus, start the Notifier."""
        g = self.get_parameter
        values = {n: g(n).value for n in ("interface", "channel", "bitrate", "command_rate",
                                          "status_timeout", "side")}
        if err := validate_driver(values):
            self.get_logger().error(f"configure failed: {err}")
            return TransitionCallbackReturn.FAILURE
        try:
            protocol = RokadProtocol(str(g("dbc_path").value) or None)
            host = RokadHost(protocol, self._host_config())
            bus = can.Bus(interface=str(values["interface"]), channel=str(values["channel"]),
                          bitrate=int(values["bitrate"]))
        except (RokadError, can.CanError, OSError, ValueError) as err:
            self.get_logger().error(f"configure failed: {err}")
            return TransitionCallbackReturn.FAILURE
        self.side = str(values["side"])
        self.host, self.bus = host, bus
        self.listener = _RxListener(host)
        with signals_blocked():
            self.notifier = can.Notifier(bus, [self.listener], timeout=0.05)
        self.get_logger().info(
            f"bus {values['interface']}:{values['channel']} @ {values['bitrate']} open, "
            f"DBC {protocol.path}")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start the command loop, DISARMED."""
        self._active = True
        self._logged_state = RokadStateId.DISARMED
        self._loop_stop.clear()
        self._loop_thread = threading.Thread(
            target=self._run_command_loop,
            args=(float(self.get_parameter("command_rate").value),
                  bool(self.get_parameter("send_on_command").value),
                  float(self.get_parameter("min_command_gap").value)),
            name="rokad_driver command loop", daemon=True)
        with signals_blocked():
            self._loop_thread.start()
        self._state_timer.reset()
        self.get_logger().info("active: command loop running, DISARMED")
        return super().on_activate(state)

    def _go_safe(self, reason: str) -> None:
        host, bus = self.host, self.bus
        if host is None or bus is None:
            return
        host.deactivate(time.monotonic(), reason)
        for _ in range(3):
            self._send(host.safe_frames())

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Safe state, then stop the command loop."""
        self._stop_loop()
        self._state_timer.cancel()
        self._go_safe("lifecycle deactivate")
        return super().on_deactivate(state)

    def _close_bus(self) -> None:
        if self.notifier is not None:
            self.notifier.stop(timeout=0.5)
            self.notifier = None
        with self._bus_lock:
            if self.bus is not None:
                self.bus.shutdown()
                self.bus = None

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the bus."""
        self._close_bus()
        self.host = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Safe state, then close the bus."""
        self._stop_loop()
        self._go_safe("lifecycle shutdown")
        self._close_bus()
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self) -> None:
        """Send the safe state before the node disappears."""
        self._stop_loop()
        self._go_safe("node destroyed")
        self._close_bus()
        super().destroy_node()

    # ------------------------------------------------------------ loop
    def _send(self, frames: list[can.Message]) -> None:
        host = self.host
        with self._bus_lock:
            bus = self.bus
            if bus is None or host is None:
                return
            for frame in frames:
                try:
                    bus.send(frame, timeout=0.002)
                except can.CanError as err:
                    host.on_send_error(err, time.monotonic())
                    return
            if bus.state == can.BusState.ERROR:
                host.on_send_error(can.CanOperationError("bus state ERROR (bus-off)"),
                                   time.monotonic())

    def _check_notifier(self, now: float) -> None:
        notifier, host = self.notifier, self.host
        if notifier is None or host is None:
            return
        if notifier.exception is not None:
            host.on_notifier_dead(now, repr(notifier.exception))
        dead = [r for r in notifier._readers if isinstance(r, threading.Thread)
                and not r.is_alive()]
        if dead:
            host.on_notifier_dead(now, f"{len(dead)} reader thread(s) stopped")

    def _stop_loop(self) -> None:
        self._active = False
        self._loop_stop.set()
        self._command_kick.set()
        thread, self._loop_thread = self._loop_thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=1.0)

    def _run_command_loop(self, rate: float, send_on_command: bool = True,
                          min_gap: float = 0.0005) -> None:
        """Run the periodic HOST_COMMAND cycles until stopped.

        With ``send_on_command`` an accepted AssistCommand also runs a cycle at once (its
        torque reaches the bus without waiting up to one period), never two cycles closer
        than ``min_gap``; the periodic schedule is kept.
        """
        period = 1.0 / rate
        next_tick = time.monotonic()
        last = -math.inf
        kick = self._command_kick
        while not self._loop_stop.is_set():
            last = time.monotonic()
            self._command_cycle()
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay <= 0.0:  # overrun: restart the schedule instead of bursting to catch up
                next_tick = time.monotonic()
                continue
            while delay > 0.0:
                if send_on_command:
                    woken = kick.wait(delay)
                else:
                    woken = False
                    self._loop_stop.wait(delay)
                if self._loop_stop.is_set():
                    return
                if woken:
                    kick.clear()
                    now = time.monotonic()
                    if now - last >= min_gap:
                        last = now
                        self._command_cycle(periodic=False)
                delay = next_tick - time.monotonic()

    def _command_cycle(self, periodic: bool = True) -> None:
        host = self.host
        if host is None or not self._active:
            return
        now = time.monotonic()
        if periodic:  # loop jitter statistics cover the periodic schedule only
            self.loop_times.append(now)
            self._cycles += 1
            if self._cycles % 50 == 0:
                self._check_notifier(now)
        ros_now = self.get_clock().now().nanoseconds * 1e-9
        self._send(host.tick(now, ros_now))
        state = host.safety.state
        if state != self._logged_state:
            self._logged_state = state
            text = f"{state.name}: {host.safety.last_event}"
            if state in (RokadStateId.FAULT, RokadStateId.ESTOP):
                self.get_logger().error(text)
            else:
                self.get_logger().info(text)

    def _on_assist(self, msg: AssistCommand) -> None:
        host = self.host
        if host is None:
            return
        if msg.side and msg.side != self.side:
            host.reject_command(f"side '{msg.side}' != '{self.side}'")
            self.get_logger().warning(
                f"AssistCommand for side '{msg.side}' rejected (this device: '{self.side}')",
                throttle_duration_sec=1.0)
            return
        raw = AssistTarget(
            stamp=_stamp_to_sec(msg.header.stamp), mode=int(msg.mode),
            knee_angle_target=float(msg.knee_angle_target),
            knee_velocity_target=float(msg.knee_velocity_target),
            stiffness=float(msg.stiffness), damping=float(msg.damping),
            feedforward_torque=float(msg.feedforward_torque),
            torque_limit=float(msg.torque_limit), duration=float(msg.duration))
        ok, problem = host.set_target(raw, time.monotonic(),
                                      self.get_clock().now().nanoseconds * 1e-9)
        if ok:
            self._command_kick.set()
        if problem:
            self.get_logger().warning(f"AssistCommand {'clamped' if ok else 'rejected'}: "
                                      f"{problem}", throttle_duration_sec=1.0)

    # ------------------------------------------------------------ services
    def _answer(self, result: Transition | None, response: Any) -> Any:
        if result is None:
            response.success, response.message = False, "driver not configured/active"
            response.state = RokadState.STATE_DISARMED
            return response
        response.success, response.message, response.state = (
            result.success, result.message, int(result.state))
        self.get_logger().info(f"request -> {result.state.name}: {result.message}")
        return response

    def _srv_arm(self, request: Any, response: Any) -> Any:
        host = self.host
        result = host.arm(time.monotonic(), request.reason) if host and self._active else None
        return self._answer(result, response)

    def _srv_disarm(self, request: Any, response: Any) -> Any:
        host = self.host
        return self._answer(host.disarm(time.monotonic(), request.reason) if host else None,
                            response)

    def _srv_clear(self, request: Any, response: Any) -> Any:
        host = self.host
        return self._answer(host.clear_fault(time.monotonic(), request.reason) if host else None,
                            response)

    def _srv_estop(self, request: Any, response: Any) -> Any:
        host = self.host
        return self._answer(host.estop(time.monotonic(), request.reason or "service")
                            if host else None, response)

    # ------------------------------------------------------------ outputs
    def _on_state_timer(self) -> None:
        host = self.host
        if host is None:
            return
        now = time.monotonic()
        ros_now = self.get_clock().now()
        snap = host.snapshot(now, ros_now.nanoseconds * 1e-9)
        msg = RokadState()
        # stamp: ROS time of the status frame this state reflects. The age is monotonic (wall)
        # time: under use_sim_time a replay runs at another rate, so it cannot be subtracted
        # from sim time (at 0.1x it put states up to 10x the age too early): stamp = now
        sim_time = bool(self.get_parameter("use_sim_time").value)
        age = 0.0 if (math.isinf(snap.status_age) or sim_time) else snap.status_age
        # with use_sim_time the clock reads 0 until the first /clock: never go below zero
        age = min(age, ros_now.nanoseconds * 1e-9)
        msg.header.stamp = (ros_now - Duration(seconds=age)).to_msg()
        msg.header.frame_id = f"{self.side}_knee"
        msg.side = self.side
        msg.state = int(snap.state)
        msg.fault_flags = int(snap.fault_flags)
        msg.clutch_engaged = snap.clutch_engaged
        msg.knee_angle = snap.knee_angle
        msg.knee_velocity = snap.knee_velocity
        msg.spring_deflection = snap.spring_deflection
        msg.spring_torque = snap.spring_torque
        msg.motor_velocity = snap.motor_velocity
        msg.motor_current = snap.motor_current
        msg.commanded_torque = snap.commanded_torque
        msg.command_age = snap.command_age
        msg.status_age = snap.status_age
        msg.last_safety_event = snap.last_event
        self.state_pub.publish(msg)
        if snap.status_time is not None:
            js = JointState()
            js.header = msg.header
            js.name = [f"{self.side}_knee"]
            js.position = [snap.knee_angle]
            js.velocity = [snap.knee_velocity]
            js.effort = [snap.spring_torque]
            self.joint_pub.publish(js)

    def loop_jitter(self) -> tuple[float, float, float]:
        """(mean period, p99 |period - nominal|, max |period - nominal|) of the command loop [s]."""
        times = list(self.loop_times)
        if len(times) < 3:
            return math.nan, math.nan, math.nan
        nominal = 1.0 / float(self.get_parameter("command_rate").value)
        periods = sorted(abs(b - a - nominal) for a, b in itertools.pairwise(times))
        mean = (times[-1] - times[0]) / (len(times) - 1)
        return mean, periods[int(0.99 * (len(periods) - 1))], periods[-1]

    def _on_diag_timer(self) -> None:
        host = self.host
        status = DiagnosticStatus()
        status.name = "rokad_driver: ROKAD link"
        status.hardware_id = f"rokad_{self.side}"
        if host is None:
            status.level = DiagnosticStatus.WARN
            status.message = "not configured (bus closed)"
        else:
            snap = host.snapshot(time.monotonic(), self.get_clock().now().nanoseconds * 1e-9)
            mean, p99, worst = self.loop_jitter()
            if snap.state in (RokadStateId.FAULT, RokadStateId.ESTOP):
                status.level = DiagnosticStatus.ERROR
            elif snap.fault_flags:
                status.level = DiagnosticStatus.WARN
            else:
                status.level = DiagnosticStatus.OK
            status.message = f"{snap.state.name}: {snap.last_event}"
            pairs = {
                "state": snap.state.name, "device_state": snap.device_state.name,
                "faults": fault_names(snap.fault_flags), "status_age_s": f"{snap.status_age:.4f}",
                "command_age_s": f"{snap.command_age:.4f}",
                "last_command_problem": host.last_command_problem,
                "loop_period_mean_ms": f"{1e3 * mean:.3f}",
                "loop_jitter_p99_ms": f"{1e3 * p99:.3f}",
                "loop_jitter_max_ms": f"{1e3 * worst:.3f}",
                "listener_errors": str(self.listener.errors if self.listener else 0),
            }
            pairs.update({k: str(v) for k, v in snap.counts.items()})
            status.values = [KeyValue(key=k, value=v) for k, v in pairs.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status]
        self.diag_pub.publish(arr)


def main(args: list[str] | None = None) -> None:
    """Run the driver.

    The command loop and the CAN receive path run in their own threads, so the executor only
    serves I/O callbacks (subscription, services, state/diagnostics timers): a
    SingleThreadedExecutor suffices. Measured here: the MultiThreadedExecutor did not return
    from spin() on SIGINT in 1 of 4 runs (0 of 6 single-threaded) and costs more CPU.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    python_signal_handlers()
    collect_before_threads()
    node = RokadDriverNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    prepare_to_spin()
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
