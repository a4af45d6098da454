"""IMU mounting rotations: from each sensor's own axes to the LegImu segment frames.

Mounting is stated with anatomical direction names (body upright), one name per sensor axis,
e.g. ``[superior, posterior, right]`` for a sensor whose x points up, y backwards and z to the
body's right. ``medial``/``lateral`` are resolved with the leg's side. The names must form a
right-handed orthonormal triad; this is checked when the node starts.

Segment frames (as documented in slip_msgs/msg/LegImu.msg; z always to the body's left so that
``angular_velocity.z`` is the rate of the seed's clockwise-positive absolute angles, Fig. 5.2):

* thigh and shank: x superior (along the segment, proximal), y anterior, z left;
* heel: x anterior (along the foot), y inferior, z left.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

Matrix3 = NDArray[np.float64]

#: the five IMUs of a leg, in LegImu order (seed notation I_t1, I_t2, I_s1, I_s2, I_h)
IMU_NAMES: tuple[str, ...] = (
    "thigh_proximal", "thigh_distal", "shank_proximal", "shank_distal", "heel",
)

# anatomical basis: X anterior, Y left, Z superior (REP-103 body frame)
_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "anterior": (1.0, 0.0, 0.0),
    "posterior": (-1.0, 0.0, 0.0),
    "left": (0.0, 1.0, 0.0),
    "right": (0.0, -1.0, 0.0),
    "superior": (0.0, 0.0, 1.0),
    "inferior": (0.0, 0.0, -1.0),
}

_SEGMENT_AXES: dict[str, tuple[str, str, str]] = {
    "thigh": ("superior", "anterior", "left"),
    "shank": ("superior", "anterior", "left"),
    "heel": ("anterior", "inferior", "left"),
}


class MountingError(ValueError):
    """A sensor mounting in the configuration is not a valid rotation."""


def segment_of(imu_name: str) -> str:
    """Segment ('thigh', 'shank' or 'heel') an IMU of IMU_NAMES sits on."""
    if imu_name not in IMU_NAMES:
        raise MountingError(f"unknown IMU {imu_name!r}; expected one of {', '.join(IMU_NAMES)}")
    return imu_name.split("_")[0]


def segment_axes(imu_name: str) -> list[str]:
    """The segment frame's axes as anatomical names: the default mounting of an IMU."""
    return list(_SEGMENT_AXES[segment_of(imu_name)])


def direction(name: str, side: str) -> NDArray[np.float64]:
    """Unit vector of an anatomical direction name for a leg side."""
    key = name.strip().lower()
    if key in ("medial", "lateral"):
        if side not in ("left", "right"):
            raise MountingError(f"side must be 'left' or 'right' to resolve {key!r}, got {side!r}")
        outward = side
        inward = "right" if side == "left" else "left"
        key = outward if key == "lateral" else inward
    if key not in _DIRECTIONS:
        raise MountingError(
            f"unknown direction {name!r}: use anterior, posterior, superior, inferior, "
            "left, right, medial or lateral"
        )
    return np.array(_DIRECTIONS[key])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> Matrix3:
    """Rotation R = Rz(yaw) Ry(pitch) Rx(roll) (REP-103 fixed-axis roll-pitch-yaw), radians."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return np.asarray(rz @ ry @ rx, dtype=np.float64)


def mounting_rotation(
    imu_name: str,
    side: str,
    axes: Sequence[str],
    misalignment_rpy: Sequence[float] = (0.0, 0.0, 0.0),
) -> Matrix3:
    """Rotation that maps a vector in sensor axes to the IMU's segment frame.

    Args:
        imu_name: one of IMU_NAMES.
        side: 'left' or 'right'.
        axes: anatomical directions of the sensor's x, y and z axes (body upright).
        misalignment_rpy: a measured correction [rad]: the sensor frame is the nominal
            frame of ``axes`` rotated by these roll-pitch-yaw angles about its own axes.

    Returns:
        R with v_segment = R @ v_sensor.

    Raises:
        MountingError: the axes are unknown, repeated, not orthogonal or left-handed.
    """
    if len(axes) != 3:
        raise MountingError(f"{side}/{imu_name}: give exactly three axis directions, got {axes!r}")
    sensor_in_body = np.column_stack([direction(a, side) for a in axes])
    if not np.allclose(sensor_in_body.T @ sensor_in_body, np.eye(3)):
        raise MountingError(
            f"{side}/{imu_name}: axes {list(axes)} are not mutually perpendicular"
        )
    if np.linalg.det(sensor_in_body) < 0:
        raise MountingError(
            f"{side}/{imu_name}: axes {list(axes)} form a left-handed frame; "
            "flip one axis (an IMU frame is right-handed)"
        )
    if len(misalignment_rpy) != 3 or not np.all(np.isfinite(misalignment_rpy)):
        raise MountingError(f"{side}/{imu_name}: misalignment needs three finite angles")
    sensor_in_body = sensor_in_body @ rpy_matrix(*misalignment_rpy)
    segment_in_body = np.column_stack(
        [direction(a, side) for a in _SEGMENT_AXES[segment_of(imu_name)]]
    )
    return np.asarray(segment_in_body.T @ sensor_in_body, dtype=np.float64)


def rotate(
    r: Sequence[Sequence[float]], x: float, y: float, z: float
) -> tuple[float, float, float]:
    """R @ (x, y, z) for a 3x3 nested sequence (fast path for per-sample use)."""
    r0, r1, r2 = r
    return (
        r0[0] * x + r0[1] * y + r0[2] * z,
        r1[0] * x + r1[1] * y + r1[2] * z,
        r2[0] * x + r2[1] * y + r2[2] * z,
    )
