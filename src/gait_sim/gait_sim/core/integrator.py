"""Linearly implicit Euler step of the walker with compliant contact.

``(M + h C + h² K) Δv = h (F - h K v)``, ``v⁺ = v + Δv``, ``q⁺ = q + h v⁺``: the stiff parts
(contact springs/dampers and joint PD) are taken implicitly through their Jacobians, so a
1 ms step stays stable with millimetre-stiff floors; everything else is explicit
(semi-implicit Euler). The contact forces the step actually applied are reported
(``F - h K (J v + J Δv) - C J Δv``), so ground-truth forces are consistent with the motion.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gait_sim.core.contact import ContactForces, Floor, PointContact
from gait_sim.core.errors import SimulationError
from gait_sim.core.foot import SoleGeometry
from gait_sim.core.multibody import (
    FOOT_L,
    FOOT_R,
    GRAVITY,
    NDOF,
    PlanarBiped,
    PointKinematics,
)

Array = NDArray[np.float64]

# The LU solve of np.linalg.solve without its wrapper (argument checks and an errstate
# context cost ~5-8 µs per 9x9 call, more than the solve): numpy's own gufunc, typed in its
# stubs; numpy is pinned (constraints.txt), and any other numpy falls back to the public
# function. A singular system gives non-finite values, which step() rejects. (LAPACK's posv
# via scipy is as fast, but importing scipy.linalg costs ~0.25 s per process.)
_solve = np.linalg.solve
try:
    from numpy.linalg import _umath_linalg

    _solve = _umath_linalg.solve1  # type: ignore[assignment]
except (ImportError, AttributeError):   # pragma: no cover - other numpy versions
    pass
SIDES = ("left", "right")

# The compiled kernels (gait_sim.core.kernels, numba) are the default step; the numpy
# formulation below is the reference (GAIT_SIM_KERNELS=python selects it, e.g. to compare).
try:
    from gait_sim.core import kernels as _kernels
except ImportError:   # pragma: no cover - numba is a pinned dependency
    _kernels = None   # type: ignore[assignment]


def compiled_default() -> bool:
    """Whether an :class:`Integrator` uses the compiled kernels unless told otherwise."""
    return _kernels is not None and os.environ.get("GAIT_SIM_KERNELS", "numba") != "python"


@dataclass(slots=True)
class StepResult:
    """Everything a sensor or ground-truth model needs about one step."""

    q: Array                   # state at the start of the step
    v: Array
    accel: Array               # (9,) generalized acceleration (v⁺ - v)/h
    sole: PointKinematics      # both soles, left points first, at the start of the step
    contact: ContactForces     # contact law output (modes, friction coefficients)
    applied: Array             # (2n, 2) world force actually applied on each sole point
    normal_load: tuple[float, float] | None = None   # Σ applied z per foot (compiled path)
    truth_sums: Array | None = None   # compiled path: (3, 9) per-foot sums (kernels.foot_sums)


@dataclass(slots=True)
class Prepared:
    """Kinematics of the current state shared by the controller and the step."""

    com_points: PointKinematics | None   # link COMs (the compiled path keeps them in kin)
    sole: PointKinematics
    com: Array
    com_vel: Array
    u: Array | None = None           # [cos θ, sin θ] (14,)
    jac: Array | None = None         # (2 (7 + 2n), 7) angle Jacobians, link COMs then soles
    kin: Array | None = None         # compiled path: the kernels' point table
    ankle_x: tuple[float, float] | None = None   # mean x of the left / right sole points


class Integrator:
    """Owns the state (q, v) of a :class:`PlanarBiped` on a :class:`Floor`.

    The step is written for numpy's per-call overhead (a 9-DOF chain is ~100 multiply-adds;
    what costs is the number of array operations): every link COM, sole point and the
    whole-body COM come from one matrix product (:class:`PointSet`), and the mass matrix, the
    joint PD and contact linearisations and all generalized forces are one weighted product
    of a stacked Jacobian ``Jₛ`` (rows: link COM x/z, sole point x/z, joint rows B, inertia
    rows e_θ)::

        A = M + h Bᵀ(K_d + h K_p)B + Σ_c J_cᵀ(h C_c + h² K_c)J_c = Jₛᵀ diag(w) Jₛ
        w = [m_i, h C_c + h² K_c, h K_d + h² K_p, I_i]
        h Q = h Jₛᵀ [m_i (g - J̇_i q̇), F_c - h K_c J_c v, τ - h K_p B v, 0]

    which is the same linearly implicit Euler step as before, term by term.
    """

    def __init__(self, biped: PlanarBiped, sole: SoleGeometry, floor: Floor,
                 contact: PointContact, dt: float, compiled: bool | None = None,
                 heel_split_x: float | None = None) -> None:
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
        # link COMs, sole points and the whole-body COM evaluated as one point set
        self._all = biped.point_set(list(range(7)) + [FOOT_L] * n + [FOOT_R] * n,
                                    np.vstack((biped.com_local, sole.local, sole.local)))
        self._all.add_combination(biped.mass / biped.total_mass)
        npts = 7 + 2 * n
        self._npts = npts
        rows = 2 * npts + 6 + 7
        js = np.zeros((rows, NDOF))
        js[0 : 2 * npts : 2, 0] = 1.0          # x rows
        js[1 : 2 * npts : 2, 1] = 1.0          # z rows
        js[2 * npts : 2 * npts + 6] = biped.B
        js[2 * npts + 6 :, 2:] = np.eye(7)
        self._jst = np.ascontiguousarray(js.T)  # Jₛᵀ (9, rows), the stored form
        m2 = np.repeat(biped.mass, 2)
        self._neg_m2 = -m2
        self._gravity_rows = m2 * np.tile((0.0, GRAVITY), 7)
        w = np.zeros(rows)                      # weights / h (see step)
        w[:14] = m2 / dt
        w[2 * npts + 6 :] = biped.inertia / dt
        self._w = w
        self._g = np.zeros(rows)
        self._sc = slice(14, 2 * npts)          # sole rows
        self._pd = slice(2 * npts, 2 * npts + 6)
        self._uidx = np.concatenate((np.arange(2, 9), np.arange(2, 9)))
        self._ushift = np.repeat((0.0, 0.5 * math.pi), 7)
        self.compiled = compiled_default() if compiled is None else bool(compiled)
        if self.compiled and _kernels is None:   # pragma: no cover
            raise SimulationError("compiled kernels requested but numba is not importable")
        # compiled path: offset tables, model constants and the contact state as arrays
        self._oa = np.ascontiguousarray(self._all.oa[:npts])
        self._ob = np.ascontiguousarray(self._all.ob[:npts])
        self._com_w = biped.mass / biped.total_mass
        self._mass = np.ascontiguousarray(biped.mass, dtype=float)
        self._inertia = np.ascontiguousarray(biped.inertia, dtype=float)
        self._B = np.ascontiguousarray(biped.B, dtype=float)
        cp = contact.params
        self._cpar = np.array([cp.k_normal, cp.c_normal, 1.0 / cp.damping_ramp, cp.k_tangent,
                               cp.c_tangent, 1.0 / cp.v_stribeck, cp.v_stick])
        self._k_anchor = np.full(2 * n, math.nan)
        self._k_sliding = np.zeros(2 * n, dtype=np.bool_)
        self._k_dir = np.zeros(2 * n)
        self._zero_ext = np.zeros(NDOF)
        self._shoe_x = np.ascontiguousarray(sole.shoe_x, dtype=float)
        self._shoe_z = np.ascontiguousarray(sole.shoe_z, dtype=float)
        self.set_heel_split(math.inf if heel_split_x is None else heel_split_x)
        self._patch_key: tuple[object, ...] = ()
        self._patches = np.zeros((0, 4))
        self._mu0 = np.zeros(2)

    def set_heel_split(self, heel_split_x: float) -> None:
        """Shoe-frame x of the heel/forefoot split used by the compiled per-foot sums."""
        self._heel_pt = (self._shoe_x < heel_split_x).astype(float)

    def _floor_arrays(self) -> tuple[Array, Array]:
        """The floor as the kernels' arrays (rebuilt when a patch is laid)."""
        fl = self.floor
        key = (fl.mu_static, fl.mu_dynamic, len(fl.patches))
        if key != self._patch_key:
            self._patch_key = key
            self._mu0 = np.array([fl.mu_static, fl.mu_dynamic])
            self._patches = np.array([[p.x_min, p.x_max, p.mu_static, p.mu_dynamic]
                                      for p in fl.patches], dtype=float).reshape(-1, 4)
        return self._mu0, self._patches

    @property
    def anchor(self) -> Array:
        """Stick anchors (world x) of the sole points, NaN off the floor."""
        return self._k_anchor.copy() if self.compiled else self.contact.anchor

    @property
    def sliding(self) -> NDArray[np.bool_]:
        """Which sole points slide."""
        return self._k_sliding.copy() if self.compiled else self.contact.sliding

    def prepare(self) -> Prepared:
        """Link-COM and sole kinematics of the current state (computed once per step)."""
        if self.compiled:
            return self._prepare_compiled()
        q = self.q
        u = np.cos(q[self._uidx] - self._ushift)      # [cos θ, sin θ] = cos([θ, θ - π/2])
        pa = self._all.evaluate_u(u, q, self.v)
        npts = self._npts
        jac = pa.jac
        assert jac is not None
        pc = PointKinematics(pos=pa.pos[:7], vel=pa.vel[:7], jx=pa.jx[:7], jz=pa.jz[:7],
                             acc_bias=pa.acc_bias[:7])
        ps = PointKinematics(pos=pa.pos[7:npts], vel=pa.vel[7:npts], jx=pa.jx[7:npts],
                             jz=pa.jz[7:npts], acc_bias=pa.acc_bias[7:npts],
                             jac=jac[14 : 2 * npts])
        return Prepared(com_points=pc, sole=ps, com=pa.pos[npts], com_vel=pa.vel[npts], u=u,
                        jac=jac[: 2 * npts])

    def _prepare_compiled(self) -> Prepared:
        kin = _kernels.kinematics(self.q, self.v, self._oa, self._ob, self._com_w,
                                  self.n_sole)
        npts = self._npts
        ps = PointKinematics(pos=kin[7:npts, 0:2], vel=kin[7:npts, 2:4], jx=kin[7:npts, 6:13],
                             jz=kin[7:npts, 13:20], acc_bias=kin[7:npts, 4:6])
        row = kin[npts + 1]
        return Prepared(com_points=None, sole=ps, com=kin[npts, 0:2], com_vel=kin[npts, 2:4],
                        kin=kin, ankle_x=(float(row[0]), float(row[1])))

    def _step_compiled(self, tau: Array, kp: Array, kd: Array, q_ext: Array | None,
                       prep: Prepared | None) -> StepResult:
        h = self.dt
        q, v = self.q, self.v
        if prep is None or prep.kin is None:
            prep = self._prepare_compiled()
        assert prep.kin is not None
        mu0, patches = self._floor_arrays()
        # tau/kp/kd/q_ext are fresh contiguous float arrays (controller, harness)
        state, cont = _kernels.implicit_step(
            q, v, prep.kin, tau, kp, kd, self._zero_ext if q_ext is None else q_ext,
            h, self._mass, self._inertia, self._B, self.n_sole, self._cpar, mu0, patches,
            self._k_anchor, self._k_sliding, self._k_dir, self._shoe_x, self._shoe_z,
            self._heel_pt)
        accel = state[2]
        if not math.isfinite(float(accel.sum())):
            raise SimulationError("non-finite velocity update: reduce dt or contact stiffness")
        self.v = state[0]
        self.q = state[1]
        if abs(self.q[1]) > 10.0:
            raise SimulationError("state diverged (hip left the scene)")
        modes = cont[:, 6:8] > 0.5
        cf = ContactForces(force=cont[:, 0:2], stiffness=cont[:, 2:4], damping=cont[:, 4:6],
                           in_contact=modes[:, 0], sliding=modes[:, 1],
                           mu_static=cont[:, 8], mu_dynamic=cont[:, 9])
        load = state[3]
        return StepResult(q=q, v=v, accel=accel, sole=prep.sole, contact=cf,
                          applied=cont[:, 10:12], normal_load=(float(load[0]), float(load[1])),
                          truth_sums=state[4:7])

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
        if self.compiled:
            return self._step_compiled(tau, kp, kd, q_ext, prep)
        h = self.dt
        q, v = self.q, self.v
        if prep is None or prep.jac is None:
            prep = self.prepare()
        jac = prep.jac
        assert jac is not None
        pk = prep.sole
        cf = self.contact.evaluate(pk.pos, pk.vel, self.floor)
        jst, w, g = self._jst, self._w, self._g
        sc, pd = self._sc, self._pd
        jst[2:, : 2 * self._npts] = jac.T
        # the system divided by h: A/h = Jₛᵀ diag(w/h) Jₛ, Δv = (A/h)⁻¹ Q
        # w/h: link masses / h, contact C + h K (interleaved x, z per point), joint
        # K_d + h K_p, inertias / h
        wc = cf.damping + h * cf.stiffness
        w[sc] = wc.ravel()
        hkp = h * kp
        w[pd] = kd + hkp
        # generalized forces: gravity and velocity products of the link COMs (J̇q̇ = -bias)
        g14 = g[:14]
        assert prep.com_points is not None
        np.multiply(prep.com_points.acc_bias.ravel(), self._neg_m2, out=g14)
        g14 -= self._gravity_rows
        gc = cf.force - h * cf.stiffness * pk.vel     # explicit contact force minus h K J v
        g[sc] = gc.ravel()
        g[pd] = tau - hkp * np.dot(self.biped.B, v)
        Q = np.dot(jst, g)
        if q_ext is not None:
            Q += q_ext
        A = np.dot(jst * w, jst.T)                    # symmetric positive definite
        dv = _solve(A, Q)
        if not math.isfinite(float(np.dot(dv, dv))):
            raise SimulationError("non-finite velocity update: reduce dt or contact stiffness")
        jdv = np.dot(dv, jst[:, sc]).reshape(-1, 2)
        applied = gc - wc * jdv                       # F - h K (J v + J Δv) - C J Δv
        v_new = v + dv
        self.v = v_new
        self.q = q + h * v_new
        if abs(self.q[1]) > 10.0:
            raise SimulationError("state diverged (hip left the scene)")
        accel = dv * (1.0 / h)
        return StepResult(q=q, v=v, accel=accel, sole=pk, contact=cf, applied=applied)
