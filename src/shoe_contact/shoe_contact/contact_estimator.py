"""contact_estimator: smart-shoe state -> shoe-floor contact patch (seed ch. 2-3).

Run one instance per shoe, in namespace /left or /right.

Subscribes (relative names):
    shoe/state            slip_msgs/SmartShoe, reliable, depth 100 (from shoe_ingest), read
                          as CDR bytes (slip_bringup.core.shoe_cdr; malformed: dropped, counted)
Publishes:
    contact_patch         slip_msgs/ContactPatch, reliable, depth 400, one per SmartShoe
    contact_patch/image   sensor_msgs/Image rgb8, reliable, depth 10: normal pressure (left
                          panel) and stick (green) / slip (red) map (right), toe up; shown by
                          Foxglove's Image panel and RViz's Image display; on a patch solve,
                          at most ``image_rate`` (default 10 Hz)
    /diagnostics          diagnostic_msgs/DiagnosticArray at 1 Hz

Patch rate (``patch_rate``, default 10 Hz; 0 = the full model on every frame): the
normal-load distribution and the friction model of the patch (the quasi-static beam network
takes ~1-4 ms a frame here, the normal-load fit ~1-2 ms more) run once per 1/patch_rate of
stamp time, and at every change between swing and stance. Every other SmartShoe still gets
its ContactPatch at the shoe rate: header, in_contact, cop, total_force, normal_force,
tangential_force and rcof are this frame's F/T resultant (what balance_controller reads);
model, the grids, slip_ratio and whole_patch_slip are the last solved patch (at most
1/patch_rate old). Swing frames, bad or out-of-order frames always go through the full
estimator (swing is cheap there; bad input gets its diagnostic at once). Consequences of a
lower rate: the normal-load model's σ smoothing and the dead-cell counter
(``dead_cell_frames``) count solves, not frames, and the LuGre model integrates the time
between its solves in one call (use ``patch_rate: 0`` with ``model: lugre`` for the
frame-rate dynamics). With ``patch_rate: 0`` the outputs are those of the estimator on every
frame, as before. A held frame's ContactPatch is the solve's serialized message with the
stamp and the resultant fields rewritten (no grid conversion per frame).

The model is chosen by the ``model`` parameter (quasi_static = Algorithm 1, lugre =
Algorithm 2). The contour comes from config/shoe_geometry.yaml (``shoe.contour_x/y``, a left
shoe; mirrored for the right one). All numerics live in shoe_contact.core; this module
converts messages and parameters only. Time is the SmartShoe header stamp.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: threads only contend

import dataclasses
import math
import struct
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image
from slip_bringup.core.shoe_cdr import ShoeCdrError, read_smart_shoe
from slip_bringup.node_utils import STATE_QOS, diagnostic_status, diagnostics_timer, run_node

from shoe_contact.core.errors import ContactInputError, ContactModelError, GeometryError
from shoe_contact.core.estimator import (
    ERROR,
    MODEL_NONE,
    WARN,
    ContactEstimator,
    EstimatorConfig,
    Health,
    PatchEstimate,
    ShoeSample,
)
from shoe_contact.core.geometry import Contour
from shoe_contact.core.image import render_patch
from shoe_contact.core.normal_load import Wrench, resultant_forces
from slip_msgs.msg import ContactPatch, SmartShoe

#: ContactPatch: reliable, 2 s at 200 Hz: a reliable keep-last writer overwrites samples a
#: reader has not acknowledged yet, and 100 (0.5 s) lost 77 of 120001 per shoe in a 10-minute
#: 1 kHz soak when the balance controller's process was scheduled late
PATCH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=400,
                       reliability=ReliabilityPolicy.RELIABLE)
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


#: [Hz] default patch solve rate: balance_controller needs only in_contact, COP and F_n (fresh
#: on every frame); the grids feed the image, Foxglove and slip_eval's slip_ratio, for which
#: 10 Hz (every 20th frame at 200 Hz) is enough. Measured at 1x on this host (a solve with the
#: normal-load fit ~4-6 ms): two shoes cost ~1.6 cores at 200 Hz, ~0.25 at 25 Hz, ~0.21 at
#: 10 Hz, whole nodes (bench/bench_e2e_soak.py --graph full) -- the whole graph has ~2 cores
PATCH_RATE_DEFAULT = 10.0
PATCH_RATE_MAX = 1000.0
#: [s] a frame this close before the next due solve gets the solve (stamp jitter)
PATCH_DUE_TOLERANCE = 0.0005


#: [Hz] default rate of contact_patch/image (rendering a 296 x 228 image takes ~1 ms here)
IMAGE_RATE_DEFAULT = 10.0


class HeldPatchBytes:
    """The serialized ContactPatch of the last solve, re-stamped for the held frames.

    A held frame differs from its solve only in header.stamp and the F/T resultant fields
    (cop, total_force, normal_force, tangential_force, rcof): those are written into a copy
    of the solve's CDR bytes (XCDR1 little-endian), so the five grids are not converted again
    (rclpy's publish of a ContactPatch object costs ~0.3 ms here, the copy a few us).
    """

    _STAMP = struct.Struct("<iI")
    _RESULTANT = struct.Struct("<9d")

    def __init__(self, data: bytes) -> None:
        """Take the bytes of a ContactPatch (header.frame_id fixed for the held frames)."""
        self._buf = bytearray(data)
        self._offset = 4 + _resultant_offset(memoryview(self._buf)[4:])

    def frame(self, sec: int, nanosec: int, est: PatchEstimate) -> bytes:
        """The held patch with this stamp and ``est``'s resultant fields."""
        buf = self._buf
        self._STAMP.pack_into(buf, 4, sec, nanosec)
        cx, cy = est.cop
        fx, fy, fz = est.total_force
        self._RESULTANT.pack_into(buf, self._offset, float(cx), float(cy), 0.0, float(fx),
                                  float(fy), float(fz), float(est.normal_force),
                                  float(est.tangential_force), float(est.rcof))
        return bytes(buf)


def _resultant_offset(b: memoryview) -> int:
    """Offset of ``cop`` in a ContactPatch CDR body (after the encapsulation header)."""
    def u32(off: int) -> int:
        return int.from_bytes(b[off:off + 4], "little")

    off = 8  # header.stamp
    for _ in range(2):  # header.frame_id, side
        off = (off + 3) & ~3
        off += 4 + u32(off)
    off = ((off + 2 + 3) & ~3) + 8  # model, in_contact; rows, cols
    off = ((off + 7) & ~7) + 24  # cell_size, origin_x, origin_y
    for size in (4, 4, 4, 4, 4, 1):  # five float32 grids, cell_state
        off = (off + 3) & ~3
        off += 4 + size * u32(off)
    off = (off + 7) & ~7
    if off + 72 > len(b):
        raise ContactModelError(f"ContactPatch of {len(b) + 4} bytes is truncated")
    return off


def validate_patch_rate(rate: float) -> str | None:
    """Error message for an unusable ``patch_rate``, or None."""
    if not (math.isfinite(rate) and 0.0 <= rate <= PATCH_RATE_MAX):
        return (f"patch_rate must be 0 (every frame) or in (0, {PATCH_RATE_MAX:g}] Hz, "
                f"got {rate}")
    return None


class PatchScheduler:
    """Runs the full estimator at ``rate`` (stamp time), the F/T resultant on every frame.

    A frame gets the full :meth:`ContactEstimator.process` when the rate is 0, when no patch
    is held, when the last solve is 1/rate old (less :data:`PATCH_DUE_TOLERANCE`), when the
    frame is not a loaded stance frame with finite wrenches and a newer stamp (swing, bad
    input: the estimator decides and reports), and always after a frame that gave no patch.
    Any other frame returns the held patch with this frame's resultant force fields.
    """

    def __init__(self, estimator: ContactEstimator, rate: float) -> None:
        """Schedule ``estimator`` at ``rate`` [Hz] (0: every frame)."""
        self.estimator = estimator
        self.rate = rate
        self._held: PatchEstimate | None = None
        self._due = math.inf
        self._last_stamp = -math.inf
        self.solves = 0
        self.held_frames = 0

    def process(self, s: ShoeSample) -> tuple[PatchEstimate, bool]:
        """(estimate of this frame, whether the full estimator ran)."""
        if self._held is not None and self.rate > 0.0:
            cheap = self._resultant_only(s)
            if cheap is not None:
                self._last_stamp = s.stamp
                self.held_frames += 1
                return cheap, False
        if math.isfinite(s.stamp) and s.stamp <= self._last_stamp:
            return self._drop_stale(), True
        est = self.estimator.process(s)
        self.solves += 1
        if math.isfinite(s.stamp) and s.stamp > self._last_stamp:
            self._last_stamp = s.stamp
        if est.model != MODEL_NONE and self.rate > 0.0:
            self._held = est
            self._due = s.stamp + 1.0 / self.rate - PATCH_DUE_TOLERANCE
        else:
            self._held = None
        return est, True

    def _drop_stale(self) -> PatchEstimate:
        """Drop a frame not newer than the newest one (held frames included).

        The estimator's own last stamp may be an older solved frame, so the scheduler drops it
        as the estimator would, with the same diagnostic.
        """
        hl = self.estimator.health
        hl.frames += 1
        hl.rejected += 1
        hl.level = WARN
        hl.message = "duplicate or backwards stamp: frame dropped"
        return PatchEstimate(available_mu=self.estimator.config.available_mu)

    def _resultant_only(self, s: ShoeSample) -> PatchEstimate | None:
        held = self._held
        assert held is not None
        if not (math.isfinite(s.stamp) and self._last_stamp < s.stamp < self._due):
            return None
        try:
            forces = resultant_forces(Wrench.from_sequence(s.heel),
                                      Wrench.from_sequence(s.forefoot))
        except ContactInputError:
            return None
        if not forces.normal_force >= self.estimator.config.contact_force_threshold:
            return None  # swing (or NaN): the estimator decides
        return dataclasses.replace(
            held, cop=forces.cop,
            total_force=(float(forces.total[0]), float(forces.total[1]),
                         float(forces.total[2])),
            normal_force=forces.normal_force, tangential_force=forces.tangential_force,
            rcof=forces.rcof)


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
        self.declare_parameter("patch_rate", PATCH_RATE_DEFAULT, ParameterDescriptor(
            description="[Hz] of stamp time: how often the normal-load and friction model of "
                        "the patch runs (0 = every frame); the other frames get this frame's "
                        "F/T resultant (COP, forces, RCOF) with the last patch's grids",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=PATCH_RATE_MAX,
                                                     step=0.0)]))
        self.declare_parameter("publish_image", True, ParameterDescriptor(
            description="publish contact_patch/image (one per patch solve)"))
        self.declare_parameter("image_rate", IMAGE_RATE_DEFAULT, ParameterDescriptor(
            description="[Hz] of stamp time: contact_patch/image at most this often, on a patch "
                        "solve (0 = every solve); a display needs no more",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=PATCH_RATE_MAX,
                                                     step=0.0)]))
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
        err = err or validate_patch_rate(float(self.get_parameter("patch_rate").value))
        if err:
            raise ContactModelError(f"contact_estimator parameters: {err}")
        self._patch_rate = float(self.get_parameter("patch_rate").value)
        self.scheduler: PatchScheduler | None = None
        self._held: HeldPatchBytes | None = None
        self._next_image = -math.inf
        self._frames_in = 0
        self._malformed = 0
        self._frame_id = f"{side}_shoe"
        self._contour: Contour | None = None
        self.estimator: ContactEstimator | None = None
        self._geometry_error = ""
        try:
            self._contour = Contour.from_lists(
                [float(v) for v in self.get_parameter("shoe.contour_x").value],
                [float(v) for v in self.get_parameter("shoe.contour_y").value],
                mirror_y=side == "right")
            self.estimator = ContactEstimator(self._contour, cfg)
            self.scheduler = PatchScheduler(self.estimator, self._patch_rate)
        except GeometryError as geo:
            # stay up: publish MODEL_NONE patches and an ERROR diagnostic saying what to fix
            self._geometry_error = f"unusable shoe contour: {geo}"
            self.get_logger().error(self._geometry_error)
        self._cfg = cfg
        self.add_on_set_parameters_callback(self._on_set)
        self._pub = self.create_publisher(ContactPatch, "contact_patch", PATCH_QOS)
        self._img_pub = self.create_publisher(Image, "contact_patch/image", IMAGE_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._sub = self.create_subscription(SmartShoe, "shoe/state", self._on_state, STATE_QOS,
                                             raw=True)
        self._timer = diagnostics_timer(self, 1.0, self._publish_diagnostics)
        beams = 0 if self.estimator is None else int(self.estimator.grid.inside.sum())
        self.get_logger().info(
            f"{side} shoe: {self._sub.topic_name} -> {self._pub.topic_name} "
            f"({cfg.model}, {beams} beams of {cfg.cell_size * 1e3:.1f} mm, patch "
            + (f"at {self._patch_rate:g} Hz)" if self._patch_rate > 0 else "on every frame)"))

    def _values(self, override: list[Parameter] | None = None) -> dict[str, Any]:
        names = [*_FLOAT_PARAMS, *_INT_PARAMS, *_STR_PARAMS]
        vals = {n: self.get_parameter(n).value for n in names}
        for p in override or []:
            if p.name in vals:
                vals[p.name] = p.value
        return vals

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        rate = self._patch_rate
        for p in params:
            if p.name == "patch_rate":
                rate = float(p.value)
                err = validate_patch_rate(rate)
                if err:
                    return SetParametersResult(successful=False, reason=err)
        if all(p.name in ("patch_rate", "publish_image", "image_scale", "image_rate")
               for p in params):
            self._patch_rate = rate
            if self.scheduler is not None:
                self.scheduler.rate = rate
            return SetParametersResult(successful=True)
        cfg, err = config_from_values(self._values(params))
        if err:
            return SetParametersResult(successful=False, reason=err)
        if self._contour is not None:
            try:
                self.estimator = ContactEstimator(self._contour, cfg)
            except ContactModelError as e:
                return SetParametersResult(successful=False, reason=str(e))
            self.scheduler = PatchScheduler(self.estimator, rate)
        self._patch_rate = rate
        self._cfg = cfg
        return SetParametersResult(successful=True)

    def _on_state(self, data: bytes) -> None:
        try:
            sec, nanosec, heel, fore, (p, x, y, a), max_skew = read_smart_shoe(data)
        except ShoeCdrError as err:
            self._malformed += 1
            self.get_logger().warning(f"dropped a malformed SmartShoe: {err}",
                                      throttle_duration_sec=5.0)
            return
        sample = ShoeSample(
            stamp=sec + nanosec * 1e-9, heel=heel, forefoot=fore,
            pressure=np.asarray(p, dtype=float), cell_x=np.asarray(x, dtype=float),
            cell_y=np.asarray(y, dtype=float), cell_area=np.asarray(a, dtype=float),
            max_skew=float(max_skew),
        )
        self._frames_in += 1
        if self.scheduler is None:
            est, solved = PatchEstimate(available_mu=self._cfg.available_mu), True
        else:
            est, solved = self.scheduler.process(sample)
        if solved or self._held is None:
            out = to_message(est, self.side)
            out.header.stamp.sec, out.header.stamp.nanosec = sec, nanosec
            out.header.frame_id = self._frame_id
            data = serialize_message(out)
            self._held = HeldPatchBytes(data) if est.model != MODEL_NONE else None
        else:  # the held patch's grids, this frame's stamp and resultant
            data = self._held.frame(sec, nanosec, est)
        self._pub.publish(data)
        if solved and self.get_parameter("publish_image").value and (
                sample.stamp >= self._next_image):
            rate = float(self.get_parameter("image_rate").value)
            self._next_image = sample.stamp + (1.0 / rate - PATCH_DUE_TOLERANCE if rate > 0
                                               else 0.0)
            img = render_patch(est.rows, est.cols, est.normal_pressure, est.cell_state,
                               int(self.get_parameter("image_scale").value))
            im = Image(height=int(img.shape[0]), width=int(img.shape[1]), encoding="rgb8",
                       is_bigendian=0, step=int(img.shape[1]) * 3, data=img.tobytes())
            im.header.stamp.sec, im.header.stamp.nanosec = sec, nanosec
            im.header.frame_id = self._frame_id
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
            "patch_rate_hz": self._patch_rate, "frames_in": self._frames_in,
            "malformed": self._malformed,
            "held_frames": self.scheduler.held_frames if self.scheduler is not None else 0,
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
    set_resultant(m, est)
    m.available_mu = float(est.available_mu)
    m.slip_ratio = float(est.slip_ratio)
    m.whole_patch_slip = bool(est.whole_patch_slip)
    return m


def set_resultant(m: ContactPatch, est: PatchEstimate) -> None:
    """Copy the F/T resultant fields (COP, forces, RCOF) of ``est`` into ``m``."""
    cx, cy = est.cop
    m.cop.x, m.cop.y, m.cop.z = float(cx), float(cy), 0.0
    m.total_force.x, m.total_force.y, m.total_force.z = (float(v) for v in est.total_force)
    m.normal_force = float(est.normal_force)
    m.tangential_force = float(est.tangential_force)
    m.rcof = float(est.rcof)


def main(args: list[str] | None = None) -> None:
    """Run one contact_estimator node (spins slip_bringup's make_executor: EventsExecutor)."""
    run_node(ContactEstimatorNode, "contact_estimator", (ContactModelError,), args)


if __name__ == "__main__":
    main()
