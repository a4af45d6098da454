"""Shoe sole geometry: contact points of the rolling foot and the shoe frame (Fig. 4.1).

The seed models the stance foot as a disc of radius R = 0.22 m rolling on the floor
(Fig. 4.1(b), fitted to shoe-floor rolling data in Fig. 4.3). A single disc cannot carry
forefoot load (pressure cells, forefoot F/T sensor), so the sole here is a rocker profile
sampled by contact points: the R = 0.22 m heel arc of Fig. 4.1, whose lowest point is
0.015 m in front of the ankle, a flat mid-sole up to the metatarsal heads (0.75 of the shoe
length) and a toe rocker of radius ``toe_radius``. Each point carries its own compliant
normal force and stick/slip friction (:mod:`gait_sim.core.contact`), so rolling, flat foot,
heel-off and toe-off emerge from the contact forces.

Shoe frame (config/shoe_geometry.yaml): origin at the rearmost sole point, x forward, z up
(normal to the sole). Foot link frame (multibody): origin at the ankle, a forward, b up;
``a = x - heel_to_ankle``, ``b = z - ankle_height``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gait_sim.core.anthropometrics import Subject

Array = NDArray[np.float64]

ROLLING_RADIUS = 0.22        # [m] seed Fig. 4.1
ROLLING_CENTRE_X = 0.015     # [m] in front of the ankle (seed Fig. 4.1)


@dataclass(frozen=True)
class SoleGeometry:
    """Sole contact points in the shoe frame and in the foot link frame."""

    shoe_x: Array        # (n,) shoe-frame x of each contact point [m]
    shoe_z: Array        # (n,) shoe-frame z (height of the rocker profile above the sole)
    local: Array         # (n, 2) foot link frame (a, b)
    heel_to_ankle: float
    ankle_height: float
    length: float

    def shoe_to_local(self, shoe_xz: Array) -> Array:
        """Convert shoe-frame (x, z) points (n, 2) to foot link frame (a, b)."""
        out = np.array(shoe_xz, dtype=float, copy=True)
        out[..., 0] -= self.heel_to_ankle
        out[..., 1] -= self.ankle_height
        return out


def sole_profile(x: Array, subject: Subject, length: float, toe_radius: float = 0.10) -> Array:
    """Height of the rocker sole above the flat sole plane at shoe-frame ``x``."""
    x = np.asarray(x, dtype=float)
    heel_x0 = subject.heel_to_ankle + ROLLING_CENTRE_X
    toe_x0 = 0.75 * length
    z = np.zeros_like(x)
    heel = x < heel_x0
    dx = np.minimum(heel_x0 - x[heel], ROLLING_RADIUS)
    z[heel] = ROLLING_RADIUS - np.sqrt(ROLLING_RADIUS**2 - dx**2)
    toe = x > toe_x0
    dx = np.minimum(x[toe] - toe_x0, toe_radius)
    z[toe] = toe_radius - np.sqrt(toe_radius**2 - dx**2)
    return z


def make_sole(subject: Subject, length: float, rows_x: list[float] | None = None) -> SoleGeometry:
    """Contact points at the pressure-row positions plus the heel and toe ends."""
    rows = sorted(rows_x) if rows_x else list(np.linspace(0.02, 0.9 * length, 8))
    xs = np.array(sorted({0.0, 0.008, *rows, 0.95 * length, length}))
    zs = sole_profile(xs, subject, length)
    local = np.stack((xs - subject.heel_to_ankle, zs - subject.ankle_height), axis=1)
    return SoleGeometry(shoe_x=xs, shoe_z=zs, local=local, heel_to_ankle=subject.heel_to_ankle,
                        ankle_height=subject.ankle_height, length=length)
