"""Floating-base planar 7-link walker: kinematics and equations of motion (seed ch. 4.2).

Generalized coordinates (a floating-base variant of the seed's q_e = [q_a, x_s, y_s]):
``q = [x_h, z_h, θ_0 .. θ_6]`` with the hip position (x forward, z up, world) and the
absolute pitch angles of the links

====  =============  ========
idx   link           parent
====  =============  ========
0     HAT            (hip)
1     left thigh     (hip)
2     left shank     1
3     left foot      2
4     right thigh    (hip)
5     right shank    4
6     right foot     5
====  =============  ========

Every θ is a rotation about the world's left axis (clockwise-positive in the seed's figures,
x to the right): positive θ tilts the top of a segment forward (toes down for a foot).
A link-frame point (a, b) (a forward, b up, θ = 0) lies at ``p = r + R(θ)(a, b)`` with
``R(θ)(a, b) = (a cosθ + b sinθ, -a sinθ + b cosθ)``.

The equations of motion are assembled by the Jacobian (projected Newton-Euler, i.e.
Lagrange for holonomic chains, which is what (4.1)/(4.5) of the seed come from):
``M(q) q̈ = Σ_i m_i J_iᵀ (g - J̇_i q̇) + Bᵀ τ + Σ_c J_cᵀ F_c`` with
``M = Σ_i m_i J_iᵀ J_i + I_i e_θi e_θiᵀ``; this is generic for any planar tree.

Joint angles (anatomical, flexion positive, as in slip_msgs) are linear in q:
hip flexion = θ_HAT - θ_thigh, knee flexion = θ_shank - θ_thigh,
ankle dorsiflexion = θ_shank - θ_foot (0 with the foot perpendicular to the shank).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gait_sim.core.anthropometrics import Subject

Array = NDArray[np.float64]

GRAVITY = 9.81
NDOF = 9
HAT, THIGH_L, SHANK_L, FOOT_L, THIGH_R, SHANK_R, FOOT_R = range(7)
LINK_NAMES = ("hat", "left_thigh", "left_shank", "left_foot", "right_thigh", "right_shank",
              "right_foot")
JOINT_NAMES = ("left_hip", "left_knee", "left_ankle", "right_hip", "right_knee", "right_ankle")
PARENT = (-1, -1, THIGH_L, SHANK_L, -1, THIGH_R, SHANK_R)
THIGH = {"left": THIGH_L, "right": THIGH_R}
SHANK = {"left": SHANK_L, "right": SHANK_R}
FOOT = {"left": FOOT_L, "right": FOOT_R}


def joint_matrix() -> Array:
    """Constant B (6 x 9) with joint angles = B q (order of :data:`JOINT_NAMES`)."""
    B = np.zeros((6, NDOF))
    for k, (th, sh, ft) in enumerate(((THIGH_L, SHANK_L, FOOT_L), (THIGH_R, SHANK_R, FOOT_R))):
        B[3 * k + 0, 2 + HAT], B[3 * k + 0, 2 + th] = 1.0, -1.0      # hip flexion
        B[3 * k + 1, 2 + sh], B[3 * k + 1, 2 + th] = 1.0, -1.0       # knee flexion
        B[3 * k + 2, 2 + sh], B[3 * k + 2, 2 + ft] = 1.0, -1.0       # ankle dorsiflexion
    return B


class PointSet:
    """A fixed set of body points (link, link-frame offset), evaluated vectorised.

    Each point's position is ``p = (x_h, z_h) + Σ_j R(θ_j) O_j`` over the links j on its path
    from the hip; the offset table ``O`` (n, 7, 2) holds the parent-joint offsets and the
    point's own offset, zero for links off the path.
    """

    def __init__(self, biped: PlanarBiped, links: list[int], local: Array) -> None:
        n = len(links)
        table = np.zeros((n, 7, 2))
        for k, (link, off) in enumerate(zip(links, np.asarray(local, dtype=float),
                                            strict=True)):
            table[k, link] = off
            parent = PARENT[link]
            while parent >= 0:
                table[k, parent] = biped.child_joint[parent]
                parent = PARENT[parent]
        self.links = list(links)
        self.oa = table[:, :, 0]
        self.ob = table[:, :, 1]

    def evaluate(self, c: Array, s: Array, q: Array, v: Array) -> PointKinematics:
        """Kinematics for pitch cosines/sines ``c, s`` (7,) and state (q, v)."""
        oa, ob = self.oa, self.ob
        wx = oa * c + ob * s            # R(θ_j) O_j, x
        wz = ob * c - oa * s            # R(θ_j) O_j, z
        jx = wz                         # ∂/∂θ_j of x  (= -a sinθ + b cosθ)
        jz = -wx                        # ∂/∂θ_j of z  (= -a cosθ - b sinθ)
        om = v[2:]
        om2 = om * om
        n = oa.shape[0]
        pos = np.empty((n, 2))
        vel = np.empty((n, 2))
        bias = np.empty((n, 2))
        pos[:, 0] = wx.sum(axis=1)
        pos[:, 0] += q[0]
        pos[:, 1] = wz.sum(axis=1)
        pos[:, 1] += q[1]
        vel[:, 0] = jx @ om
        vel[:, 0] += v[0]
        vel[:, 1] = jz @ om
        vel[:, 1] += v[1]
        bias[:, 0] = -(wx @ om2)
        bias[:, 1] = -(wz @ om2)
        return PointKinematics(pos=pos, vel=vel, jx=jx, jz=jz, acc_bias=bias)


@dataclass
class PointKinematics:
    """Positions (n, 2), velocities (n, 2), angle Jacobians (n, 7) per axis and J̇q̇ (n, 2).

    The full Jacobian of point k is ``[1, 0, jx[k]]`` (x row) and ``[0, 1, jz[k]]`` (z row).
    """

    pos: Array
    vel: Array
    jx: Array
    jz: Array
    acc_bias: Array

    def acceleration(self, accel: Array) -> Array:
        """Point accelerations (n, 2) for the generalized acceleration ``accel`` (9,)."""
        th = accel[2:]
        out = self.acc_bias.copy()
        out[:, 0] += accel[0] + self.jx @ th
        out[:, 1] += accel[1] + self.jz @ th
        return out


class PlanarBiped:
    """Rigid 7-link planar walker built from a :class:`Subject`."""

    def __init__(self, subject: Subject) -> None:
        self.subject = subject
        s = subject
        self.mass = np.array([s.hat_mass, s.thigh_mass, s.shank_mass, s.foot_mass,
                              s.thigh_mass, s.shank_mass, s.foot_mass])
        self.inertia = np.array([s.hat_inertia, s.thigh_inertia, s.shank_inertia,
                                 s.foot_inertia, s.thigh_inertia, s.shank_inertia,
                                 s.foot_inertia])
        self.total_mass = float(self.mass.sum())
        # foot COM: half-way between ankle and the metatarsal heads (Winter), mid-height
        foot_com = (0.5 * (0.75 * s.foot_length - s.heel_to_ankle), -0.5 * s.ankle_height)
        self.com_local = np.array([
            (0.0, s.hat_com_above_hip),
            (0.0, -s.thigh_com_from_hip), (0.0, -s.shank_com_from_knee), foot_com,
            (0.0, -s.thigh_com_from_hip), (0.0, -s.shank_com_from_knee), foot_com,
        ])
        # distal joint of each parent link in its own frame (knee on thigh, ankle on shank)
        self.child_joint = {THIGH_L: np.array([0.0, -s.thigh_length]),
                            SHANK_L: np.array([0.0, -s.shank_length]),
                            THIGH_R: np.array([0.0, -s.thigh_length]),
                            SHANK_R: np.array([0.0, -s.shank_length])}
        self.B = joint_matrix()
        self.coms = PointSet(self, list(range(7)), self.com_local)

    def point_set(self, links: list[int], local: Array) -> PointSet:
        """A :class:`PointSet` of points on this walker."""
        return PointSet(self, links, local)

    @staticmethod
    def trig(q: Array) -> tuple[Array, Array]:
        """Cosines and sines of the seven link pitch angles."""
        th = q[2:]
        return np.cos(th), np.sin(th)

    # ------------------------------------------------------------------ dynamics
    def dynamics(self, q: Array, v: Array,
                 pk: PointKinematics | None = None) -> tuple[Array, Array]:
        """Mass matrix M (9 x 9) and bias force f (gravity minus velocity products).

        Implements ``M q̈ = f + Bᵀτ + Σ J_cᵀ F_c`` (seed (4.1) in floating-base form).
        ``pk`` may pass the link-COM kinematics of (q, v) if already computed.
        """
        if pk is None:
            c, s = self.trig(q)
            pk = self.coms.evaluate(c, s, q, v)
        m = self.mass
        M = np.empty((NDOF, NDOF))
        M[0, 0] = M[1, 1] = self.total_mass
        M[0, 1] = M[1, 0] = 0.0
        mjx = m[:, None] * pk.jx
        mjz = m[:, None] * pk.jz
        M[0, 2:] = M[2:, 0] = mjx.sum(axis=0)
        M[1, 2:] = M[2:, 1] = mjz.sum(axis=0)
        M[2:, 2:] = pk.jx.T @ mjx + pk.jz.T @ mjz + np.diag(self.inertia)
        fx = -m * pk.acc_bias[:, 0]
        fz = -m * (pk.acc_bias[:, 1] + GRAVITY)
        f = np.empty(NDOF)
        f[0] = fx.sum()
        f[1] = fz.sum()
        f[2:] = pk.jx.T @ fx + pk.jz.T @ fz
        return M, f

    def energy(self, q: Array, v: Array) -> tuple[float, float]:
        """Kinetic and potential energy [J] (potential zero at z = 0)."""
        c, s = self.trig(q)
        pk = self.coms.evaluate(c, s, q, v)
        kinetic = 0.5 * float(np.sum(self.mass * np.sum(pk.vel**2, axis=1)))
        kinetic += 0.5 * float(np.sum(self.inertia * v[2:] ** 2))
        potential = float(np.sum(self.mass * GRAVITY * pk.pos[:, 1]))
        return kinetic, potential

    def com(self, q: Array, v: Array) -> tuple[Array, Array]:
        """Whole-body COM position and velocity (world, 2-vectors)."""
        c, s = self.trig(q)
        pk = self.coms.evaluate(c, s, q, v)
        w = self.mass / self.total_mass
        return w @ pk.pos, w @ pk.vel

    def joint_angles(self, q: Array) -> Array:
        """Joint angles [rad] in :data:`JOINT_NAMES` order."""
        return self.B @ q

    def standing_state(self, x: float = 0.0) -> tuple[Array, Array]:
        """Upright standing pose with the flat soles just touching z = 0."""
        s = self.subject
        q = np.zeros(NDOF)
        q[0] = x
        q[1] = s.thigh_length + s.shank_length + s.ankle_height
        return q, np.zeros(NDOF)
