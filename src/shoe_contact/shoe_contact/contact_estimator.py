"""contact_estimator: smart-shoe state -> shoe-floor contact patch (seed ch. 2-3).

Run one instance per shoe, in namespace /left or /right.

Subscribes (relative names):
    shoe/state            slip_msgs/SmartShoe, reliable, depth 100 (from shoe_ingest)
Publishes:
    contact_patch         slip_msgs/ContactPatch, reliable, depth 100, one per SmartShoe
    contact_patch/image   sensor_msgs/Image rgb8, reliable, depth 10: normal pressure (left
                          panel) and stick (green) / slip (red) map (right), toe up; shown by
                          Foxglove's Image panel and RViz's Image display
    /diagnostics          diagnostic_msgs/DiagnosticArray at 1 Hz

The model is chosen by the ``model`` parameter (quasi_static = Algorithm 1, lugre =
Algorithm 2). The contour comes from config/shoe_geometry.yaml (``shoe.contour_x/y``, a left
shoe; mirrored for the right one). All numerics live in shoe_contact.core; this module
converts messages and parameters only. Time is the SmartShoe header stamp.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: threads only contend

import sys
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from slip_bringup.node_utils import STATE_QOS, diagnostic_status

from shoe_contact.core.errors import ContactModelError, GeometryError
from shoe_contact.core.estimator import (
    ERROR,
    ContactEstimator,
    EstimatorConfig,
    Health,
    PatchEstimate,
    ShoeSample,
)
from shoe_contact.core.geometry import Contour
from shoe_contact.core.image import render_patch
from slip_msgs.msg import ContactPatch, SmartShoe

IMAGE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE)

#: parameter name -> (EstimatorConfig path, description, lo, hi)
_FLOAT_PARAMS: dict[str, tuple[str, str, float, float]] = {
    "available_mu": ("available_mu", "floor friction coefficient μ the models assume", 0.01, 3.0),
    "cell_size": ("cell_size", "[m] beam side c of the network", 0.001, 0.05),
    "contact_force_threshold": ("contact_force_threshold", "[N] F_n below this is swing",
                                0.0, 1e4),
    "loaded_pressure_fraction": ("loaded_pressure_fraction",
                                 "beams below this fraction of the peak pressure are unloaded",
                                 0.0, 0.9),
    "saturation_pressure": ("saturation_pressure", "[Pa] a cell at or above this is saturated",
                            1e3, 1e9),
    "dead_cell_neighbour_pressure": ("dead_cell_neighbour_pressure",
                                     "[Pa] a zero cell next to this much load counts as dead",
                                     0.0, 1e9),
    "max_bad_cell_fraction": ("max_bad_cell_fraction",
                              "more unusable cells than this fraction -> no patch", 0.0, 1.0),
    "max_skew": ("max_skew", "[s] SmartShoe.max_skew above this is reported", 0.0, 1.0),
    "youngs_modulus": ("quasi_static.youngs_modulus", "[Pa] sole rubber E", 1e4, 1e11),
    "poisson_ratio": ("quasi_static.poisson_ratio", "sole rubber ν", 0.0, 0.4999),
    "sole_height": ("quasi_static.sole_height", "[m] sole thickness h (beam height)", 1e-4, 0.1),
    "bending_share_max": ("quasi_static.bending_share_max",
                          "largest |F_b|/|F_f| of (2.8)-(2.9)", 0.0, 1.0),
    "sigma_initial": ("normal_load.sigma_initial", "log-normal σ before any fit (Table 2.1)",
                      0.05, 2.0),
    "sigma_smoothing": ("normal_load.sigma_smoothing", "weight of one frame's σ fit", 0.0, 1.0),
    "legendre_ridge": ("normal_load.ridge", "ridge weight of the Legendre fit", 0.0, 10.0),
    "lugre_mu_c_ratio": ("lugre_mu_c_ratio", "μ_C / μ_S of the LuGre model", 0.05, 1.0),
    "lugre_k_total": ("lugre_k_total", "[N/m] total sole shear stiffness k_b", 1.0, 1e10),
    "lugre_sigma0_total": ("lugre_sigma0_total", "[N/m] total bristle stiffness σ0", 1.0, 1e12),
    "lugre_sigma2_total": ("lugre_sigma2_total", "[N s/m] total viscous friction σ2", 0.0, 1e6),
    "lugre_v_s": ("lugre_v_s", "[m/s] Stribeck velocity", 1e-6, 10.0),
    "lugre_h_max": ("lugre_h_max", "[s] LuGre step while the patch sticks", 1e-5, 0.1),
}
_INT_PARAMS: dict[str, tuple[str, str, int, int]] = {
    "dead_cell_frames": ("dead_cell_frames", "loaded frames a zero cell may last", 1, 100000),
    "ramp_steps": ("quasi_static.ramp_steps", "load increments of Algorithm 1", 1, 1000),
    "lugre_max_steps": ("lugre_max_steps", "LuGre steps per frame at most (real-time budget)",
                        1, 100000),
}
_STR_PARAMS: dict[str, tuple[str, str]] = {
    "model": ("model", "quasi_static (Algorithm 1) or lugre (Algorithm 2)"),
    "lugre_scheme": ("lugre_scheme", "LuGre integrator: split (fast) or exponential"),
    "peak_mode": ("normal_load.peak_mode",
                  "sensor_cop (each log-normal term at its sensor's COP) or seed (common peak)"),
}


def _set(cfg: EstimatorConfig, path: str, value: Any) -> None:
    obj: Any = cfg
    parts = path.split(".")
    for part in parts[:-1]:
        obj = getattr(obj, part)
    current = getattr(obj, parts[-1])
    setattr(obj, parts[-1], type(current)(value))


def _get(cfg: EstimatorConfig, path: str) -> Any:
    obj: Any = cfg
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def config_from_values(values: dict[str, Any]) -> tuple[EstimatorConfig, str | None]:
    """Build an EstimatorConfig from parameter values; returns (config, error or None)."""
    cfg = EstimatorConfig()
    table = {**{k: v[0] for k, v in _FLOAT_PARAMS.items()},
             **{k: v[0] for k, v in _INT_PARAMS.items()},
             **{k: v[0] for k, v in _STR_PARAMS.items()}}
    for name, value in values.items():
        if name in table:
            try:
                _set(cfg, table[name], value)
            except (TypeError, ValueError) as err:
                return cfg, f"{name}: {err}"
    return cfg, cfg.validate()


class ContactEstimatorNode(Node):
    """Per-shoe wrapper of core.estimator.ContactEstimator."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("contact_estimator", **kwargs)
        defaults = EstimatorConfig()
        self.declare_parameter("side", "", ParameterDescriptor(
            description="'left' or 'right'; empty = last namespace component", read_only=True))
        for name, (path, desc, lo, hi) in _FLOAT_PARAMS.items():
            self.declare_parameter(name, float(_get(defaults, path)), ParameterDescriptor(
                description=desc, floating_point_range=[
                    FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]))
        for name, (path, desc, ilo, ihi) in _INT_PARAMS.items():
            self.declare_parameter(name, int(_get(defaults, path)), ParameterDescriptor(
                description=desc, integer_range=[IntegerRange(from_value=ilo, to_value=ihi,
                                                              step=1)]))
        for name, (path, desc) in _STR_PARAMS.items():
            self.declare_parameter(name, str(_get(defaults, path)),
                                   ParameterDescriptor(description=desc))
        self.declare_parameter("publish_image", True, ParameterDescriptor(
            description="publish contact_patch/image"))
        self.declare_parameter("image_scale", 8, ParameterDescriptor(
            description="pixels per beam in the image", integer_range=[
                IntegerRange(from_value=1, to_value=64, step=1)]))
        self.declare_parameter("shoe.contour_x", [0.0], ParameterDescriptor(
            description="[m] sole contour x (config/shoe_geometry.yaml, left shoe)",
            read_only=True))
        self.declare_parameter("shoe.contour_y", [0.0], ParameterDescriptor(
            description="[m] sole contour y", read_only=True))
        side = str(self.get_parameter("side").value) or self.get_namespace().strip("/").split(
            "/")[-1]
        if side not in ("left", "right"):
            raise ContactModelError(
                f"side must be 'left' or 'right' (parameter or namespace), got {side!r}")
        self.side = side
        cfg, err = config_from_values(self._values())
        if err:
            raise ContactModelError(f"contact_estimator parameters: {err}")
        self._contour: Contour | None = None
        self.estimator: ContactEstimator | None = None
        self._geometry_error = ""
        try:
            self._contour = Contour.from_lists(
                [float(v) for v in self.get_parameter("shoe.contour_x").value],
                [float(v) for v in self.get_parameter("shoe.contour_y").value],
                mirror_y=side == "right")
            self.estimator = ContactEstimator(self._contour, cfg)
        except GeometryError as geo:
            # stay up: publish MODEL_NONE patches and an ERROR diagnostic saying what to fix
            self._geometry_error = f"unusable shoe contour: {geo}"
            self.get_logger().error(self._geometry_error)
        self._cfg = cfg
        self.add_on_set_parameters_callback(self._on_set)
        self._pub = self.create_publisher(ContactPatch, "contact_patch", STATE_QOS)
        self._img_pub = self.create_publisher(Image, "contact_patch/image", IMAGE_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._sub = self.create_subscription(SmartShoe, "shoe/state", self._on_state, STATE_QOS)
        self._timer = self.create_timer(1.0, self._publish_diagnostics)
        beams = 0 if self.estimator is None else int(self.estimator.grid.inside.sum())
        self.get_logger().info(
            f"{side} shoe: {self._sub.topic_name} -> {self._pub.topic_name} "
            f"({cfg.model}, {beams} beams of {cfg.cell_size * 1e3:.1f} mm)")

    def _values(self, override: list[Parameter] | None = None) -> dict[str, Any]:
        names = [*_FLOAT_PARAMS, *_INT_PARAMS, *_STR_PARAMS]
        vals = {n: self.get_parameter(n).value for n in names}
        for p in override or []:
            if p.name in vals:
                vals[p.name] = p.value
        return vals

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        cfg, err = config_from_values(self._values(params))
        if err:
            return SetParametersResult(successful=False, reason=err)
        if self._contour is not None:
            try:
                self.estimator = ContactEstimator(self._contour, cfg)
            except ContactModelError as e:
                return SetParametersResult(successful=False, reason=str(e))
        self._cfg = cfg
        return SetParametersResult(successful=True)

    def _on_state(self, msg: SmartShoe) -> None:
        h, f = msg.heel_wrench, msg.forefoot_wrench
        sample = ShoeSample(
            stamp=msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
            heel=(h.force.x, h.force.y, h.force.z, h.torque.x, h.torque.y, h.torque.z),
            forefoot=(f.force.x, f.force.y, f.force.z, f.torque.x, f.torque.y, f.torque.z),
            pressure=np.asarray(msg.pressure, dtype=float),
            cell_x=np.asarray(msg.cell_x, dtype=float),
            cell_y=np.asarray(msg.cell_y, dtype=float),
            cell_area=np.asarray(msg.cell_area, dtype=float),
            max_skew=float(msg.max_skew),
        )
        if self.estimator is None:
            est = PatchEstimate(available_mu=self._cfg.available_mu)
        else:
            est = self.estimator.process(sample)
        out = to_message(est, self.side)
        out.header = msg.header
        out.header.frame_id = f"{self.side}_shoe"
        self._pub.publish(out)
        if self.get_parameter("publish_image").value:
            img = render_patch(est.rows, est.cols, est.normal_pressure, est.cell_state,
                               int(self.get_parameter("image_scale").value))
            im = Image(height=int(img.shape[0]), width=int(img.shape[1]), encoding="rgb8",
                       is_bigendian=0, step=int(img.shape[1]) * 3, data=img.tobytes())
            im.header = out.header
            self._img_pub.publish(im)

    def _publish_diagnostics(self) -> None:
        hl = self.estimator.health if self.estimator is not None else Health(
            level=ERROR, message=self._geometry_error)
        values = {
            "model": self._cfg.model, "frames": hl.frames, "patches": hl.patches,
            "rejected": hl.rejected, "loaded_beams": hl.loaded_beams, "sigma": hl.sigma,
            "model_cop_x": hl.model_cop[0], "model_cop_y": hl.model_cop[1],
            "saturated_cells": hl.saturated_cells, "dead_cells": hl.dead_cells,
            "bad_cells": hl.bad_cells, "last_solve_ms": hl.last_solve_ms,
        }
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [diagnostic_status(f"contact_estimator: {self.side}", bytes([hl.level]),
                                        hl.message, values, hardware_id=f"{self.side}_shoe")]
        self._diag_pub.publish(arr)


def to_message(est: PatchEstimate, side: str) -> ContactPatch:
    """PatchEstimate -> slip_msgs/ContactPatch (header left to the caller)."""
    m = ContactPatch()
    m.side = side
    m.model = int(est.model)
    m.in_contact = bool(est.in_contact)
    m.rows, m.cols = int(est.rows), int(est.cols)
    m.cell_size = float(est.cell_size)
    m.origin_x, m.origin_y = float(est.origin_x), float(est.origin_y)
    for name in ("normal_pressure", "friction_x", "friction_y", "deformation_x",
                 "deformation_y"):
        setattr(m, name, np.asarray(getattr(est, name), dtype=np.float32))
    m.cell_state = np.asarray(est.cell_state, dtype=np.uint8).tobytes()
    cx, cy = est.cop
    m.cop.x, m.cop.y, m.cop.z = float(cx), float(cy), 0.0
    m.total_force.x, m.total_force.y, m.total_force.z = (float(v) for v in est.total_force)
    m.normal_force = float(est.normal_force)
    m.tangential_force = float(est.tangential_force)
    m.rcof = float(est.rcof)
    m.available_mu = float(est.available_mu)
    m.slip_ratio = float(est.slip_ratio)
    m.whole_patch_slip = bool(est.whole_patch_slip)
    return m


def main(args: list[str] | None = None) -> None:
    """Run one contact_estimator node."""
    rclpy.init(args=args)
    node = None
    try:
        node = ContactEstimatorNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ContactModelError as err:
        print(f"contact_estimator: configuration error: {err}", file=sys.stderr)
        sys.exit(2)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
