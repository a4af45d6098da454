"""Subject anthropometrics for the 7-link planar walker (seed ch. 4.2, Fig. 4.1).

Segment lengths, masses, centres of mass and radii of gyration follow Winter's table
(D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley 2009,
Table 4.1), the same source as ``config/subject.yaml``:

=========  ============  =========  ==================  ==================
segment    length / H    mass / M   COM / L (proximal)  rad. gyration / L
=========  ============  =========  ==================  ==================
HAT        0.288         0.678      0.374 (above hip)   0.496
thigh      0.245         0.100      0.433               0.323
shank      0.246         0.0465     0.433               0.302
foot       0.152         0.0145     0.50                0.475
=========  ============  =========  ==================  ==================

Ankle height above the sole 0.039 H (Winter Fig. 4.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from gait_sim.core.errors import ConfigError


@dataclass(frozen=True)
class Subject:
    """Anthropometrics of one subject (SI units; inertias about the segment COM)."""

    height: float = 1.75
    mass: float = 75.0
    hat_length: float = 0.504
    hat_mass: float = 50.85
    hat_com_above_hip: float = 0.1885
    hat_inertia: float = 3.181
    thigh_length: float = 0.429
    thigh_mass: float = 7.5
    thigh_com_from_hip: float = 0.1857
    thigh_inertia: float = 0.1439
    shank_length: float = 0.4305
    shank_mass: float = 3.4875
    shank_com_from_knee: float = 0.1864
    shank_inertia: float = 0.0589
    foot_length: float = 0.266
    foot_mass: float = 1.0875
    ankle_height: float = 0.0683
    heel_to_ankle: float = 0.05
    foot_inertia: float = 0.0174
    imu_thigh_proximal_from_hip: float = 0.08
    imu_thigh_distal_from_hip: float = 0.33
    imu_shank_proximal_from_knee: float = 0.08
    imu_shank_distal_from_knee: float = 0.33
    imu_heel_from_heel: float = 0.03
    imu_heel_height: float = 0.04

    def validate(self) -> str | None:
        """Return an error message if a value is not physical, else None."""
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value) or value <= 0.0:
                return f"subject.{f.name} = {value!r} must be a finite positive number"
        if self.imu_thigh_distal_from_hip > self.thigh_length:
            return "subject.imu_thigh_distal_from_hip lies below the knee"
        if self.imu_shank_distal_from_knee > self.shank_length:
            return "subject.imu_shank_distal_from_knee lies below the ankle"
        return None

    @property
    def leg_length(self) -> float:
        """Hip-to-sole length of the straight leg [m]."""
        return self.thigh_length + self.shank_length + self.ankle_height


def subject_from_height_mass(height: float, mass: float) -> Subject:
    """Derive a subject profile from height [m] and body mass [kg] with Winter's table.

    Args:
        height: standing height H [m], 1.2..2.2.
        mass: body mass M [kg], 30..150.

    Returns:
        The subject (IMU positions scaled with the segment lengths of the default 1.75 m
        subject).
    """
    if not (1.2 <= height <= 2.2) or not (30.0 <= mass <= 150.0):
        raise ConfigError(f"height {height} m / mass {mass} kg outside 1.2..2.2 m / 30..150 kg")

    def segment(len_frac: float, mass_frac: float, rog_frac: float) -> tuple[float, float, float]:
        length = len_frac * height
        m = mass_frac * mass
        return length, m, m * (rog_frac * length) ** 2

    hat_l, hat_m, hat_i = segment(0.288, 0.678, 0.496)
    th_l, th_m, th_i = segment(0.245, 0.100, 0.323)
    sh_l, sh_m, sh_i = segment(0.246, 0.0465, 0.302)
    ft_l, ft_m, ft_i = segment(0.152, 0.0145, 0.475)
    s = height / 1.75
    return Subject(
        height=height,
        mass=mass,
        hat_length=hat_l,
        hat_mass=hat_m,
        hat_com_above_hip=0.374 * hat_l,
        hat_inertia=hat_i,
        thigh_length=th_l,
        thigh_mass=th_m,
        thigh_com_from_hip=0.433 * th_l,
        thigh_inertia=th_i,
        shank_length=sh_l,
        shank_mass=sh_m,
        shank_com_from_knee=0.433 * sh_l,
        shank_inertia=sh_i,
        foot_length=ft_l,
        foot_mass=ft_m,
        ankle_height=0.039 * height,
        heel_to_ankle=0.05 * s,
        foot_inertia=ft_i,
        imu_thigh_proximal_from_hip=0.08 * s,
        imu_thigh_distal_from_hip=0.33 * s,
        imu_shank_proximal_from_knee=0.08 * s,
        imu_shank_distal_from_knee=0.33 * s,
        imu_heel_from_heel=0.03 * s,
        imu_heel_height=0.04 * s,
    )


def _ros_params(doc: Any, section: str) -> dict[str, Any]:
    """Extract ``/**: ros__parameters: <section>:`` (or any node key) from a params file."""
    if not isinstance(doc, dict):
        raise ConfigError("params file must be a mapping of node names")
    for node in doc.values():
        if isinstance(node, dict) and isinstance(node.get("ros__parameters"), dict):
            params = node["ros__parameters"]
            if isinstance(params.get(section), dict):
                return dict(params[section])
    raise ConfigError(f"no '{section}:' block under ros__parameters in the params file")


def load_subject(path: str | Path) -> Subject:
    """Load a subject profile from a ROS params file such as ``config/subject.yaml``.

    Keys absent from the file are derived from height and mass with Winter's table.
    """
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"cannot read subject file {path}: {err}") from err
    params = _ros_params(doc, "subject")
    try:
        base = subject_from_height_mass(float(params["height"]), float(params["mass"]))
    except KeyError as err:
        raise ConfigError(f"subject file {path} lacks subject.{err.args[0]}") from err
    values = {f.name: float(params.get(f.name, getattr(base, f.name))) for f in fields(Subject)}
    subject = Subject(**values)
    error = subject.validate()
    if error is not None:
        raise ConfigError(f"{path}: {error}")
    return subject


def load_shoe_geometry(path: str | Path) -> dict[str, Any]:
    """Load the ``shoe:`` block of ``config/shoe_geometry.yaml``."""
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"cannot read shoe geometry file {path}: {err}") from err
    return _ros_params(doc, "shoe")
