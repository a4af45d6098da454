"""rokad_sim: the simulated ROKAD device (seed ch. 6.7) speaking config/rokad.dbc on a CAN bus.

The mechanics and firmware live in :mod:`rokad_driver.core.device`; this node opens the bus,
receives host frames through a python-can Notifier, advances the device in a firmware thread
(``rate``, 1 kHz physics inside; a thread, not an executor timer, like the device's own
CPU) and sends the device's frames.

Interfaces:

* pub ``/ground_truth/rokad_knee`` sensor_msgs/JointState (reliable, depth 100) at 50 Hz:
  true knee angle, velocity and spring torque (simulation ground truth).
* pub ``/diagnostics`` diagnostic_msgs/DiagnosticArray at 1 Hz.
* fault injection through parameters, settable at run time: ``fault.drop_status``,
  ``fault.drop_heartbeat``, ``fault.drop_commands``, ``fault.corrupt_crc``,
  ``fault.freeze_counter``, ``fault.motor_fault``, ``fault.bus_off``, ``fault.error_frame``,
  ``fault.estop_button``.

Load: shank + foot of the subject profile (``subject.*``, pass config/subject.yaml) plus the
device's lower link, hanging from a thigh inclined by ``thigh_inclination_deg``.

python-can's ``virtual`` interface connects buses of one process only: run rokad_sim in the
same process as rokad_driver (``rokad_mock``) or use ``socketcan`` on a vcan device.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import fields
from typing import Any

import can
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from rokad_driver.core.device import DeviceParams, FaultInjection, RokadDevice
from rokad_driver.core.errors import ConfigError
from rokad_driver.core.params import shank_foot_load, validate_sim
from rokad_driver.core.protocol import RokadProtocol
from rokad_driver.core.states import fault_names
from rokad_driver.threads import (
    collect_before_threads,
    prepare_to_spin,
    python_signal_handlers,
    signals_blocked,
)

PIPELINE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
FAULT_NAMES = tuple(f.name for f in fields(FaultInjection))

#: Winter (2009) defaults of config/subject.yaml (1.75 m, 75 kg), used without that file.
SUBJECT_DEFAULTS = {
    "subject.shank_mass": 3.4875, "subject.shank_com_from_knee": 0.1864,
    "subject.shank_inertia": 0.0589, "subject.shank_length": 0.4305,
    "subject.foot_mass": 1.0875, "subject.foot_inertia": 0.0174,
}


def _fdesc(text: str, lo: float, hi: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, floating_point_range=[
        FloatingPointRange(from_value=lo, to_value=hi, step=0.0)])


class _DeviceListener(can.Listener):
    def __init__(self, node: RokadSimNode) -> None:
        self.node = node
        self.errors = 0

    def on_message_received(self, msg: can.Message) -> None:
        node = self.node
        with node.lock:
            node.device.on_frame(msg, time.monotonic() - node.t0)

    def on_error(self, exc: Exception) -> None:
        self.errors += 1


class RokadSimNode(Node):
    """Simulated ROKAD device node."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, build the device, open the bus and start the loop."""
        super().__init__("rokad_sim", **kwargs)
        d = self.declare_parameter
        d("interface", "virtual", ParameterDescriptor(description="python-can interface"))
        d("channel", "rokad0", ParameterDescriptor(description="CAN channel"))
        d("bitrate", 1_000_000, ParameterDescriptor(description="CAN bit rate [bit/s]"))
        d("dbc_path", "", ParameterDescriptor(description="rokad.dbc ('' = config/rokad.dbc)"))
        d("rate", 500.0, _fdesc("device loop timer [Hz] (physics substeps at 1 kHz)", 50., 2000.))
        d("status_period", 0.002, _fdesc("status frame period [s]", 0.001, 0.1))
        d("command_timeout", 0.05, _fdesc("firmware host-command watchdog [s]", 0.002, 1.0))
        d("heartbeat_timeout", 0.3, _fdesc("firmware host-heartbeat watchdog [s]", 0.05, 5.0))
        d("motor_inertia", 1.0e-4, _fdesc("motor-side inertia [kg m^2]", 1e-6, 1e-2))
        d("motor_damping", 2.0e-4, _fdesc("motor-side viscous friction [N m s/rad]", 0.0, 1.0))
        d("torque_constant", 0.038, _fdesc("motor torque constant [N m/A]", 1e-3, 1.0))
        d("max_current", 60.0, _fdesc("motor driver current limit [A]", 1.0, 200.0))
        d("knee_damping", 1.0, _fdesc("passive knee damping [N m s/rad]", 0.0, 50.0))
        d("thigh_inclination_deg", 0.0, _fdesc("thigh from vertical [deg]", -90.0, 120.0))
        d("initial_knee_angle_deg", 10.0, _fdesc("knee angle at boot [deg]", 0.0, 120.0))
        d("clutch_engage_delay_ms", 30.0, _fdesc("disc-brake engage delay [ms]", 0.0, 500.0))
        d("clutch_release_delay_ms", 10.0, _fdesc("disc-brake release delay [ms]", 0.0, 500.0))
        d("wearer_stiffness", 0.0, _fdesc("wearer knee stiffness about the start angle "
                                          "[N m/rad] (0 = relaxed free shank)", 0.0, 1000.0))
        d("wearer_damping", 0.0, _fdesc("wearer knee damping [N m s/rad]", 0.0, 100.0))
        d("device_shank_mass", 1.0, _fdesc("device lower link mass [kg]", 0.0, 5.0))
        for key, value in SUBJECT_DEFAULTS.items():
            d(key, value, _fdesc(f"subject profile {key.split('.')[1]} (SI)", 0.0, 100.0))
        for name in FAULT_NAMES:
            d(f"fault.{name}", False, ParameterDescriptor(description=f"inject {name}"))
        names = ["interface", "channel", "bitrate", "rate", "motor_inertia", "torque_constant",
                 "max_current", "command_timeout", "heartbeat_timeout", "status_period",
                 "knee_damping", "clutch_engage_delay_ms", "clutch_release_delay_ms",
                 *SUBJECT_DEFAULTS]
        problem = validate_sim({n: self.get_parameter(n).value for n in names})
        if problem:
            raise ConfigError(f"rokad_sim parameters: {problem}")
        self.add_on_set_parameters_callback(self._on_set_parameters)

        g = self.get_parameter
        inertia, mass_moment = shank_foot_load(
            float(g("subject.shank_mass").value), float(g("subject.shank_com_from_knee").value),
            float(g("subject.shank_inertia").value), float(g("subject.shank_length").value),
            float(g("subject.foot_mass").value), float(g("subject.foot_inertia").value),
            float(g("device_shank_mass").value))
        params = DeviceParams(
            motor_inertia=float(g("motor_inertia").value),
            motor_damping=float(g("motor_damping").value),
            torque_constant=float(g("torque_constant").value),
            max_current=float(g("max_current").value),
            load_inertia=inertia, load_mass_moment=mass_moment,
            thigh_inclination=math.radians(float(g("thigh_inclination_deg").value)),
            knee_damping=float(g("knee_damping").value),
            human_stiffness=float(g("wearer_stiffness").value),
            human_damping=float(g("wearer_damping").value),
            human_rest_angle=math.radians(float(g("initial_knee_angle_deg").value)),
            initial_knee_angle=math.radians(float(g("initial_knee_angle_deg").value)),
            clutch_engage_delay=1e-3 * float(g("clutch_engage_delay_ms").value),
            clutch_release_delay=1e-3 * float(g("clutch_release_delay_ms").value),
            status_period=float(g("status_period").value),
            command_timeout=float(g("command_timeout").value),
            heartbeat_timeout=float(g("heartbeat_timeout").value),
        )
        try:
            protocol = RokadProtocol(str(g("dbc_path").value) or None)
            self.bus = can.Bus(interface=str(g("interface").value),
                               channel=str(g("channel").value), bitrate=int(g("bitrate").value))
        except (can.CanError, OSError, ValueError) as err:
            raise ConfigError(f"rokad_sim cannot open the bus: {err}") from err
        self.lock = threading.Lock()
        self.t0 = time.monotonic()
        self.device = RokadDevice(protocol, params, start_time=0.0)
        self._apply_faults({f"fault.{n}": g(f"fault.{n}").value for n in FAULT_NAMES})
        self.listener = _DeviceListener(self)
        with signals_blocked():
            self.notifier = can.Notifier(self.bus, [self.listener], timeout=0.05)
        self.send_errors = 0

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._io_group = MutuallyExclusiveCallbackGroup()
        # The firmware loop runs in its own thread (like the device's own processor): it never
        # waits on the executor, and costs no executor wake-ups at the loop rate.
        self._period = 1.0 / float(g("rate").value)
        self._stop = threading.Event()
        self._loop_thread = threading.Thread(target=self._run_loop, name="rokad_sim firmware",
                                             daemon=True)
        with signals_blocked():
            self._loop_thread.start()
        self.truth_pub = self.create_publisher(JointState, "/ground_truth/rokad_knee",
                                               PIPELINE_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_timer(0.02, self._on_truth, callback_group=self._io_group, clock=steady)
        self.create_timer(1.0, self._on_diag, callback_group=self._io_group, clock=steady)

    def _apply_faults(self, values: dict[str, Any]) -> None:
        for key, value in values.items():
            name = key.removeprefix("fault.")
            if name in FAULT_NAMES:
                setattr(self.device.inject, name, bool(value))

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = {p.name: p.value for p in params}
        err = validate_sim(values)
        if err is None:
            with self.lock:
                self._apply_faults({k: v for k, v in values.items() if k.startswith("fault.")})
            if {k for k in values if not k.startswith("fault.")}:
                self.get_logger().info("non-fault parameters take effect at the next start")
        return SetParametersResult(successful=err is None, reason=err or "")

    def _run_loop(self) -> None:
        next_tick = time.monotonic()
        while not self._stop.is_set():
            with self.lock:
                frames = self.device.advance(time.monotonic() - self.t0)
            for frame in frames:
                try:
                    self.bus.send(frame, timeout=0.002)
                except can.CanError:
                    self.send_errors += 1
            next_tick += self._period
            delay = next_tick - time.monotonic()
            if delay > 0.0:
                self._stop.wait(delay)
            else:
                next_tick = time.monotonic()

    def _on_truth(self) -> None:
        with self.lock:
            dev = self.device
            theta, omega, tau = dev.theta, dev.omega, dev.spring_torque
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = ["rokad_knee"]
        msg.position, msg.velocity, msg.effort = [theta], [omega], [tau]
        self.truth_pub.publish(msg)

    def _on_diag(self) -> None:
        with self.lock:
            dev = self.device
            pairs = {
                "state": dev.state.name, "faults": fault_names(int(dev.faults)),
                "clutch": dev.clutch.name, "last_event": dev.last_event,
                "knee_angle_deg": f"{math.degrees(dev.theta):.2f}",
                "spring_torque_nm": f"{dev.spring_torque:.2f}",
                "max_spring_torque_nm": f"{dev.telemetry.max_spring_torque:.2f}",
                "limit_violations": str(dev.telemetry.limit_violations),
                "send_errors": str(self.send_errors),
                "injected": ",".join(n for n in FAULT_NAMES if getattr(dev.inject, n)) or "none",
            }
            failing = dev.state.name in ("FAULT", "ESTOP")
        status = DiagnosticStatus(name="rokad_sim: simulated ROKAD", hardware_id="rokad_sim")
        status.level = DiagnosticStatus.WARN if failing else DiagnosticStatus.OK
        status.message = f"{pairs['state']}: {pairs['last_event']}"
        status.values = [KeyValue(key=k, value=v) for k, v in pairs.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status]
        self.diag_pub.publish(arr)

    def destroy_node(self) -> None:
        """Stop the firmware loop and the Notifier, close the bus."""
        self._stop.set()
        self._loop_thread.join(timeout=1.0)
        self.notifier.stop(timeout=0.5)
        self.bus.shutdown()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Run the simulated device alone (socketcan/vcan; virtual needs rokad_mock)."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    python_signal_handlers()
    collect_before_threads()
    node = RokadSimNode()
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
