"""Linearly implicit Euler step of the walker with compliant contact.

``(M + h C + h² K) Δv = h (F - h K v)``, ``v⁺ = v + Δv``, ``q⁺ = q + h v⁺``: the stiff parts
(contact springs/dampers and joint PD) are taken implicitly through their Jacobians, so a
1 ms step stays stable with millimetre-stiff floors; everything else is explicit
(semi-implicit Euler). The contact forces the step actually applied are reported
(``F - h K (J v + J Δv) - C J Δv``), so ground-truth forces are consistent with the motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gait_sim.core.contact import ContactForces, Floor, PointContact
from gait_sim.core.errors import SimulationError
from gait_sim.core.foot import SoleGeometry
from gait_sim.core.multibody import FOOT_L, FOOT_R, PlanarBiped, PointKinematics

Array = NDArray[np.float64]
SIDES = ("left", "right")


@dataclass
class StepResult:
    """Everything a sensor or ground-truth model needs about one step."""

    q: Array                   # state at the start of the step
    v: Array
    accel: Array               # (9,) generalized acceleration (v⁺ - v)/h
    sole: PointKinematics      # both soles, left points first, at the start of the step
    contact: ContactForces     # contact law output (modes, friction coefficients)
    applied: Array             # (2n, 2) world force actually applied on each sole point


@dataclass
class Prepared:
    """Kinematics of the current state shared by the controller and the step."""

    com_points: PointKinematics
    sole: PointKinematics
    com: Array
    com_vel: Array


class Integrator:
    """Owns the state (q, v) of a :class:`PlanarBiped` on a :class:`Floor`."""

    def __init__(self, biped: PlanarBiped, sole: SoleGeometry, floor: Floor,
                 contact: PointContact, dt: float) -> None:
        self.biped = biped
        self.sole = sole
        self.floor = floor
        self.contact = contact
        self.dt = dt
        n = sole.local.shape[0]
        self.n_sole = n
        self.sole_points = biped.point_set([FOOT_L] * n + [FOOT_R] * n,
                                           np.vstack((sole.local, sole.local)))
        self.q, self.v = biped.standing_state()
        self._bkb = biped.B.T
        # link COMs and sole points evaluated as one point set
        self._all = biped.point_set(list(range(7)) + [FOOT_L] * n + [FOOT_R] * n,
                                    np.vstack((biped.com_local, sole.local, sole.local)))
        self._jx = np.zeros((2 * n, 9))
        self._jz = np.zeros((2 * n, 9))
        self._jx[:, 0] = 1.0
        self._jz[:, 1] = 1.0

    def prepare(self) -> Prepared:
        """Link-COM and sole kinematics of the current state (computed once per step)."""
        b = self.biped
        c, s = b.trig(self.q)
        pa = self._all.evaluate(c, s, self.q, self.v)
        pc = PointKinematics(pos=pa.pos[:7], vel=pa.vel[:7], jx=pa.jx[:7], jz=pa.jz[:7],
                             acc_bias=pa.acc_bias[:7])
        ps = PointKinematics(pos=pa.pos[7:], vel=pa.vel[7:], jx=pa.jx[7:], jz=pa.jz[7:],
                             acc_bias=pa.acc_bias[7:])
        w = b.mass / b.total_mass
        return Prepared(com_points=pc, sole=ps, com=w @ pc.pos, com_vel=w @ pc.vel)

    def step(self, tau: Array, kp: Array, kd: Array, q_ext: Array | None = None,
             prep: Prepared | None = None) -> StepResult:
        """Advance one step with joint torques ``tau`` (6,) from a PD law of gains kp, kd.

        Args:
            tau: joint torques, flexion positive, JOINT_NAMES order [N m].
            kp: joint stiffness the controller used (for the implicit step) [N m/rad].
            kd: joint damping the controller used [N m s/rad].
            q_ext: optional extra generalized force (9,).
            prep: kinematics from :meth:`prepare` for the current state (computed if None).
        """
        h = self.dt
        b = self.biped
        q, v = self.q, self.v
        if prep is None:
            prep = self.prepare()
        M, f = b.dynamics(q, v, prep.com_points)
        Bt = self._bkb
        Q = f + Bt @ (tau - h * kp * (b.B @ v))
        if q_ext is not None:
            Q = Q + q_ext
        A = M + (Bt * (h * kd + h * h * kp)) @ b.B
        pk = prep.sole
        cf = self.contact.evaluate(pk.pos, pk.vel, self.floor)
        jx, jz = self._jx, self._jz
        jx[:, 2:] = pk.jx
        jz[:, 2:] = pk.jz
        gx = cf.force[:, 0] - h * cf.stiffness[:, 0] * pk.vel[:, 0]
        gz = cf.force[:, 1] - h * cf.stiffness[:, 1] * pk.vel[:, 1]
        Q = Q + jx.T @ gx + jz.T @ gz
        wx = h * cf.damping[:, 0] + h * h * cf.stiffness[:, 0]
        wz = h * cf.damping[:, 1] + h * h * cf.stiffness[:, 1]
        A = A + (jx.T * wx) @ jx + (jz.T * wz) @ jz
        dv = np.linalg.solve(A, h * Q)
        if not np.all(np.isfinite(dv)):
            raise SimulationError("non-finite velocity update: reduce dt or contact stiffness")
        jdv = np.empty_like(pk.vel)
        jdv[:, 0] = jx @ dv
        jdv[:, 1] = jz @ dv
        applied = cf.force - h * cf.stiffness * (pk.vel + jdv) - cf.damping * jdv
        self.v = v + dv
        self.q = q + h * self.v
        if abs(self.q[1]) > 10.0 or not np.all(np.isfinite(self.q)):
            raise SimulationError("state diverged (hip left the scene)")
        accel = np.asarray(dv / h, dtype=float)
        return StepResult(q=q, v=v, accel=accel, sole=pk, contact=cf, applied=applied)
