"""``gait_sim`` node mode: run a trial live and publish its topics with /clock.

The simulation advances one output sample per timer tick (wall period = sample period /
realtime_factor); the timer callback only steps the generator and publishes, it never
sleeps. Topics and frames are those of :mod:`gait_sim.bag_output`.

QoS: raw sensor topics (``/{side}/imu/*``, ``/{side}/shoe/*``) sensor-data QoS (best effort,
keep last 5) like a driver; ground truth, events and ``/clock`` reliable, keep last 100.
/diagnostics at 1 Hz reports the simulated time and the trial state.

Parameters (config/gait_sim.yaml, ``/**/gait_sim``; ranges in :data:`PARAMS`): speed, rate,
duration, reaction_delay, realtime_factor, seed. They define the running trial, so changes at
run time are refused. Start with ``gait_sim node ...`` or
``gait_sim --ros-args --params-file config/gait_sim.yaml``.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.task import Future

from gait_sim.bag_output import FrameWriter, to_time
from gait_sim.core.errors import GaitSimError
from gait_sim.core.trial import Frame, Trial, TrialConfig

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def _message_class(type_name: str) -> Any:
    pkg, _, name = type_name.split("/")
    module = importlib.import_module(f"{pkg}.msg")
    return getattr(module, name)


class _PublisherSink:
    """Looks like a bag writer to :class:`FrameWriter`, publishes instead."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.pubs: dict[str, Any] = {}

    def write_serialized(self, topic: str, type_name: str, data: bytes,
                         log_time_ns: int) -> None:
        """Publish already-encoded CDR bytes on ``topic`` (publisher created on first use)."""
        pub = self.pubs.get(topic)
        if pub is None:
            raw = topic.startswith(("/left/", "/right/"))
            pub = self.node.create_publisher(_message_class(type_name), topic,
                                             qos_profile_sensor_data if raw else RELIABLE)
            self.pubs[topic] = pub
        pub.publish(data)


PARAMS: dict[str, tuple[str, float, float]] = {
    # name: (description, min, max)
    "speed": ("commanded walking speed [m/s]", 0.8, 1.8),
    "rate": ("sensor output rate [Hz] (divides 1000)", 100.0, 1000.0),
    "duration": ("trial length [s]", 0.5, 600.0),
    "reaction_delay": ("slip onset to reaction [s] (ch. 6.7)", 0.0, 2.0),
    "realtime_factor": ("simulated seconds per wall second", 0.01, 100.0),
}


class GaitSimNode(Node):
    """Publishes one simulated trial live."""

    def __init__(self, cfg: TrialConfig, realtime_factor: float = 1.0) -> None:
        super().__init__("gait_sim")
        defaults = {"speed": cfg.speed, "rate": cfg.rate, "duration": cfg.duration,
                    "reaction_delay": cfg.reaction_delay, "realtime_factor": realtime_factor}
        values: dict[str, float] = {}
        for name, (desc, lo, hi) in PARAMS.items():
            d = ParameterDescriptor(
                description=desc,
                floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)])
            values[name] = float(self.declare_parameter(name, float(defaults[name]),
                                                        d).value)
        self.declare_parameter("seed", int(cfg.seed), ParameterDescriptor(
            description="random seed of the sensor noise and the trial",
            integer_range=[IntegerRange(from_value=0, to_value=2**31 - 1, step=1)]))
        cfg.speed, cfg.rate, cfg.duration = values["speed"], values["rate"], values["duration"]
        cfg.reaction_delay = values["reaction_delay"]
        cfg.seed = int(self.get_parameter("seed").value)
        realtime_factor = values["realtime_factor"]
        err = cfg.validate()
        if err:
            raise GaitSimError(f"gait_sim parameters: {err}")
        self.add_on_set_parameters_callback(self._on_set)
        self.cfg = cfg
        self.trial = Trial(cfg)
        self.frames: Iterator[Frame] = self.trial.run()
        self.sink = _PublisherSink(self)
        self.writer = FrameWriter(self.sink, cfg, self.trial.layout)
        self.done = False
        self.finished = Future()
        self.sim_time = 0.0
        self.diag = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        period = 1.0 / (cfg.rate * max(realtime_factor, 1e-3))
        self.timer = self.create_timer(period, self._tick)
        self.diag_timer = self.create_timer(1.0, self._diagnostics)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        """Trial parameters are fixed once the trial runs (pure check in validate_change)."""
        err = validate_change([p.name for p in params])
        return SetParametersResult(successful=err is None, reason=err or "")

    def _tick(self) -> None:
        if self.done:
            return
        try:
            fr = next(self.frames)
        except StopIteration:
            self.done = True
            self.get_logger().info(f"trial finished: {self.trial.summary.outcome}")
            self.finished.set_result(True)
            return
        self.sim_time = fr.t
        self.writer.write(fr)

    def _diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = to_time(self.sim_time)
        st = DiagnosticStatus(name="gait_sim", hardware_id="simulator")
        st.level = DiagnosticStatus.OK
        st.message = "finished" if self.done else "running"
        st.values = [KeyValue(key="sim_time", value=f"{self.sim_time:.3f}"),
                     KeyValue(key="phase", value=str(self.trial.truth.phase))]
        arr.status = [st]
        self.diag.publish(arr)


def validate_change(names: list[str]) -> str | None:
    """Error for a runtime change of a trial parameter (they define the running trial)."""
    fixed = [n for n in names if n in PARAMS or n == "seed"]
    if fixed:
        return f"{', '.join(fixed)} define the running trial: restart gait_sim to change them"
    return None


def run_node(cfg: TrialConfig, realtime_factor: float = 1.0, args: list[str] | None = None) -> int:
    """Spin a :class:`GaitSimNode` until the trial ends or Ctrl-C."""
    rclpy.init(args=args)
    node = GaitSimNode(cfg, realtime_factor)
    try:
        rclpy.spin_until_future_complete(node, node.finished)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(args: list[str] | None = None) -> int:
    """ROS-style entry (``gait_sim --ros-args ...``): default trial from the config files."""
    from gait_sim.cli import _default_path
    from gait_sim.core.config import load_config

    cfg = load_config(_default_path("gait_sim.yaml"), _default_path("subject.yaml"),
                      _default_path("shoe_geometry.yaml"))
    return run_node(cfg, 1.0, args)
