"""Smart-shoe sensor geometry: F/T sensor mountings into the shoe frame, pressure checks.

Shoe frame (slip_msgs/msg/PressureArray.msg): origin at the rearmost point of the sole, x
forward, y left, z up. A six-axis sensor reports the force of the floor on the shoe and the
moment about its own origin, in its own axes; :func:`wrench_to_shoe` rotates both into the
shoe frame and moves the moment to the shoe origin: M_o = R M_s + p x (R F_s).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: the three inputs of one smart shoe
SHOE_INPUTS: tuple[str, ...] = ("heel_wrench", "forefoot_wrench", "pressure")

_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "forward": (1.0, 0.0, 0.0), "backward": (-1.0, 0.0, 0.0),
    "left": (0.0, 1.0, 0.0), "right": (0.0, -1.0, 0.0),
    "up": (0.0, 0.0, 1.0), "down": (0.0, 0.0, -1.0),
}

Vec3 = tuple[float, float, float]


class ShoeGeometryError(ValueError):
    """The shoe sensor configuration is unusable; the message says what to fix."""


@dataclass(frozen=True)
class WrenchMounting:
    """Pose of a six-axis sensor in the shoe frame."""

    rotation: tuple[Vec3, Vec3, Vec3]  # rows of R: v_shoe = R v_sensor
    position: Vec3  # [m] sensor origin in the shoe frame


def wrench_mounting(name: str, axes: Sequence[str], position: Sequence[float]) -> WrenchMounting:
    """Build and check a sensor mounting from shoe-frame direction names.

    Args:
        name: sensor name for messages.
        axes: shoe-frame directions (forward, backward, left, right, up, down) of the
            sensor's x, y and z axes.
        position: [m] sensor origin in the shoe frame.
    """
    if len(axes) != 3:
        raise ShoeGeometryError(f"{name}: give three axis directions, got {list(axes)}")
    try:
        cols = [np.array(_DIRECTIONS[a.strip().lower()]) for a in axes]
    except KeyError as err:
        raise ShoeGeometryError(
            f"{name}: unknown direction {err.args[0]!r}; use forward, backward, left, right, up, "
            "down"
        ) from err
    r = np.column_stack(cols)
    if not np.allclose(r.T @ r, np.eye(3)) or np.linalg.det(r) < 0:
        raise ShoeGeometryError(
            f"{name}: axes {list(axes)} are not a right-handed orthogonal frame"
        )
    if len(position) != 3 or not np.all(np.isfinite(position)):
        raise ShoeGeometryError(f"{name}: position needs three finite numbers, got {position}")
    rows = tuple(tuple(float(v) for v in row) for row in r)
    return WrenchMounting(rotation=rows, position=tuple(float(v) for v in position))  # type: ignore[arg-type]


def wrench_to_shoe(m: WrenchMounting, force: Vec3, torque: Vec3) -> tuple[Vec3, Vec3]:
    """Rotate a sensor wrench into the shoe frame and move its moment to the shoe origin."""
    r0, r1, r2 = m.rotation
    fx = r0[0] * force[0] + r0[1] * force[1] + r0[2] * force[2]
    fy = r1[0] * force[0] + r1[1] * force[1] + r1[2] * force[2]
    fz = r2[0] * force[0] + r2[1] * force[1] + r2[2] * force[2]
    tx = r0[0] * torque[0] + r0[1] * torque[1] + r0[2] * torque[2]
    ty = r1[0] * torque[0] + r1[1] * torque[1] + r1[2] * torque[2]
    tz = r2[0] * torque[0] + r2[1] * torque[1] + r2[2] * torque[2]
    px, py, pz = m.position
    return (fx, fy, fz), (tx + py * fz - pz * fy, ty + pz * fx - px * fz, tz + px * fy - py * fx)


def pressure_problem(
    pressure: Sequence[float], cell_x: Sequence[float], cell_y: Sequence[float],
    cell_area: Sequence[float], expected_cells: int, negative_limit: float,
) -> str | None:
    """What is wrong with a pressure-array sample, or None when it is usable.

    Args:
        pressure: [Pa] cell pressures.
        cell_x: [m] cell centres.
        cell_y: [m] cell centres.
        cell_area: [m^2] cell areas.
        expected_cells: number of cells the configuration expects (0 = any).
        negative_limit: [Pa] pressures below -negative_limit are a sensor fault (small
            negative readings are noise around zero).
    """
    n = len(pressure)
    if not (len(cell_x) == len(cell_y) == len(cell_area) == n):
        return (f"malformed array: {n} pressures but {len(cell_x)}/{len(cell_y)}/"
                f"{len(cell_area)} cell x/y/area")
    if expected_cells and n != expected_cells:
        return f"expected {expected_cells} cells, got {n}"
    p = np.asarray(pressure, dtype=np.float64)
    if not np.all(np.isfinite(p)) or not np.all(np.isfinite(cell_x)) or not np.all(
            np.isfinite(cell_y)) or not np.all(np.isfinite(cell_area)):
        return "non-finite value"
    if n and float(p.min()) < -negative_limit:
        return f"negative pressure {float(p.min()):.0f} Pa"
    if n and float(np.min(cell_area)) <= 0.0:
        return "cell area <= 0"
    return None
