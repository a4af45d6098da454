"""Mock-bus harness: real rokad_driver + rokad_sim nodes in one process, driven like a client.

Used by the ROS integration tests and by bench/bench_rokad_driver_*.py. The two nodes share a
python-can ``virtual`` channel (in-process), a test client node publishes AssistCommands
from its own thread and calls the driver's services; a SingleThreadedExecutor spins the three
nodes in a background thread. Measurements read the device core under its lock (the
device is simulated, so its internal state is the "torque at the simulated knee").
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from rokad_driver.driver_node import PIPELINE_QOS, RokadDriverNode
from rokad_driver.mock_pair import make_pair
from rokad_driver.sim_node import RokadSimNode
from slip_msgs.msg import AssistCommand, RokadState
from slip_msgs.srv import RokadRequest


@dataclass(frozen=True)
class SafeResult:
    """Times from an injection to the safe state on each side [s] (None: not reached)."""

    host: float | None
    device: float | None
    torque_peak: float
    applied_peak: float


class MockBench:
    """Driver + simulated device + client on one virtual CAN channel."""

    def __init__(self, context: Context, watchdog: float = 0.1,
                 driver_params: dict[str, Any] | None = None,
                 sim_params: dict[str, Any] | None = None) -> None:
        """Create the nodes (the driver autostarts: configured, active, DISARMED).

        Args:
            context: an initialised rclpy context (own domain id).
            watchdog: status/command watchdog of both sides [s].
            driver_params: extra rokad_driver overrides.
            sim_params: extra rokad_sim overrides.
        """
        self.context = context
        self.watchdog = watchdog
        heartbeat = max(0.3, 2.0 * watchdog)
        dp = {"status_timeout": watchdog, "command_timeout": watchdog,
              "heartbeat_timeout": heartbeat, **(driver_params or {})}
        # the wearer co-contracts: 200 N m/rad about 30 deg, 5 N m s/rad (settles in ~0.2 s)
        sp = {"command_timeout": watchdog, "heartbeat_timeout": heartbeat,
              "wearer_stiffness": 200.0, "knee_damping": 5.0,
              "initial_knee_angle_deg": 30.0, **(sim_params or {})}
        self.driver: RokadDriverNode
        self.sim: RokadSimNode
        self.driver, self.sim = make_pair(context, driver_params=dp, sim_params=sp)
        self.client = Node("rokad_test_client", context=context)
        self.pub = self.client.create_publisher(AssistCommand, "/rokad/assist_command",
                                                PIPELINE_QOS)
        self.states: list[RokadState] = []
        self.client.create_subscription(RokadState, "/rokad/state", self.states.append,
                                        PIPELINE_QOS)
        self.joint_states: list[JointState] = []
        self.client.create_subscription(JointState, "/rokad/joint_states",
                                        self.joint_states.append, PIPELINE_QOS)
        self.diagnostics: list[DiagnosticArray] = []
        self.client.create_subscription(DiagnosticArray, "/diagnostics",
                                        self.diagnostics.append, 10)
        self.clients = {name: self.client.create_client(RokadRequest, f"/rokad/{name}")
                        for name in ("arm", "disarm", "clear_fault", "estop")}
        self.executor = SingleThreadedExecutor(context=context)
        for node in (self.sim, self.driver, self.client):
            self.executor.add_node(node)
        self._spin = threading.Thread(target=self.executor.spin, daemon=True)
        self._spin.start()
        self._assist: dict[str, float] | None = None
        self._assist_stop = threading.Event()
        self._assist_thread: threading.Thread | None = None
        self.first_publish: float | None = None

    # ------------------------------------------------------------------ client side
    def call(self, name: str, reason: str = "test", timeout: float = 3.0) -> Any:
        """Call /rokad/<name> and return the response (raises TimeoutError)."""
        cli = self.clients[name]
        if not cli.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"/rokad/{name} not available")
        fut = cli.call_async(RokadRequest.Request(reason=reason))
        end = time.monotonic() + timeout
        while not fut.done():
            if time.monotonic() > end:
                raise TimeoutError(f"/rokad/{name} did not answer")
            time.sleep(0.002)
        return fut.result()

    def make_command(self, torque: float, stiffness: float = 0.0, target: float = 0.5,
                     mode: float = 1, limit: float = 90.0, duration: float | None = None,
                     damping: float = 0.0) -> AssistCommand:
        """An AssistCommand stamped now (driver clock); duration defaults to the watchdog."""
        msg = AssistCommand()
        msg.header.stamp = self.driver.get_clock().now().to_msg()
        msg.side = "right"
        msg.mode = int(mode)
        msg.assist_phase = AssistCommand.ASSIST_PRIMARY_FLEXION if mode else 0
        msg.knee_angle_target = target
        msg.stiffness = stiffness
        msg.damping = damping
        msg.feedforward_torque = torque
        msg.torque_limit = limit
        msg.duration = self.watchdog if duration is None else duration
        return msg

    def start_assist(self, torque: float, rate: float = 100.0, **kw: float) -> None:
        """Publish an assist command at ``rate`` from a background thread."""
        self.stop_assist()
        self._assist = {"torque": torque, **kw}
        self._assist_stop.clear()
        self.first_publish = None

        def run() -> None:
            while not self._assist_stop.is_set():
                cmd = self._assist
                if cmd is not None:
                    self.pub.publish(self.make_command(**cmd))
                    if self.first_publish is None:
                        self.first_publish = time.monotonic()
                self._assist_stop.wait(1.0 / rate)

        self._assist_thread = threading.Thread(target=run, daemon=True)
        self._assist_thread.start()

    def stop_assist(self) -> None:
        """Stop publishing (the command then goes stale)."""
        self._assist_stop.set()
        if self._assist_thread is not None:
            self._assist_thread.join(timeout=1.0)
            self._assist_thread = None

    def inject(self, name: str, value: bool = True) -> None:
        """Set the sim's ``fault.<name>`` parameter."""
        result = self.sim.set_parameters([Parameter(f"fault.{name}", value=value)])[0]
        if not result.successful:
            raise RuntimeError(result.reason)

    # ------------------------------------------------------------------ observations
    def device(self) -> tuple[str, float, float, bool]:
        """(state name, spring torque, applied torque, safe) of the simulated device."""
        with self.sim.lock:
            d = self.sim.device
            return d.state.name, d.spring_torque, d.applied_torque, d.safe

    def wait_for(self, predicate: Any, timeout: float, poll: float = 0.002) -> float | None:
        """Poll ``predicate()`` until true; return the elapsed time or None."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if predicate():
                return time.monotonic() - t0
            time.sleep(poll)
        return None

    def wait_link(self, timeout: float = 3.0) -> None:
        """Wait until the driver sees fresh status and heartbeat frames.

        Also waits for the first /rokad/state and /rokad/joint_states at the client: the
        first message of a type loads its C type support (dlopen with the GIL held), which
        stalled every thread of the process for > 100 ms on this machine and tripped the
        watchdogs when it happened in the middle of an assist.
        """
        if self.wait_for(lambda: self.driver.host is not None
                         and self.driver.host.safety.link_ready(time.monotonic())
                         and bool(self.states) and bool(self.joint_states),
                         timeout) is None:
            raise TimeoutError("no device status/heartbeat on the bus")

    def arm_and_assist(self, torque: float, settle_torque: float = 0.8) -> float:
        """Arm through the service, assist, wait for the spring torque; return the latency."""
        self.wait_link()
        res = self.call("arm")
        if not res.success:
            raise RuntimeError(f"arm refused: {res.message}")
        self.start_assist(torque)
        latency = self.wait_for(lambda: abs(self.device()[1]) >= settle_torque * abs(torque),
                                3.0)
        if latency is None:
            raise TimeoutError(f"no torque: device {self.device()}, host "
                               f"{self.driver.host.safety.last_event if self.driver.host else ''}")
        return latency

    def wait_safe(self, horizon: float = 2.0, since: float | None = None) -> SafeResult:
        """Wait until both sides are safe; times from ``since`` (monotonic, default now).

        The torque peak is the largest |spring torque| at the simulated knee meanwhile.
        """
        t0 = time.monotonic() if since is None else since
        host_t: float | None = None
        dev_t: float | None = None
        peak = applied = 0.0
        while time.monotonic() - t0 < horizon and (host_t is None or dev_t is None):
            host = self.driver.host
            now = time.monotonic() - t0
            if host_t is None and host is not None and not host.safety.assisting:
                host_t = now
            _, spring, app, safe = self.device()
            peak, applied = max(peak, abs(spring)), max(applied, abs(app))
            if dev_t is None and safe:
                dev_t = now
            time.sleep(0.001)
        return SafeResult(host_t, dev_t, peak, applied)

    def close(self) -> None:
        """Stop everything (driver first: it sends the safe state)."""
        self.stop_assist()
        self.executor.shutdown(timeout_sec=1.0)
        self._spin.join(timeout=2.0)
        for node in (self.driver, self.sim, self.client):
            self.executor.remove_node(node)
        self.driver.destroy_node()
        self.sim.destroy_node()
        self.client.destroy_node()


def percentile(values: list[float], q: float) -> float:
    """The q-quantile (0..1) by linear interpolation (nan for an empty list)."""
    if not values:
        return math.nan
    s = sorted(values)
    pos = q * (len(s) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


__all__ = ["MockBench", "SafeResult", "percentile"]
