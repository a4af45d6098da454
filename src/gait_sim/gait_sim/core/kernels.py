"""Compiled (numba) per-step kernels of the 1 kHz physics: kinematics, contact law, implicit step.

The Python/numpy formulation (``PointSet.evaluate_u`` of :mod:`gait_sim.core.multibody`,
``PointContact.evaluate`` of :mod:`gait_sim.core.contact`, ``Integrator.step`` of
:mod:`gait_sim.core.integrator`, ``GaitController.torques``, ``Trial._foot_sums``) stays the
reference; these kernels compute the same quantities with scalar loops that numba compiles
(``@numba.njit(cache=True)``), because at a 9-DOF chain the numpy path's cost is the per-call
overhead (~1-3 µs per array call, ~100 µs per step), not the arithmetic.
``test_kernels.py`` checks that a compiled trial follows the reference step by step.

Same equations, term by term:

* point kinematics (multibody module docstring): a point with link offsets ``(a_j, b_j)`` on
  its path lies at ``p = r_h + Σ_j R(θ_j)(a_j, b_j)``, ``R(θ)(a, b) = (a c + b s, b c - a s)``;
  ``∂x/∂θ_j = b c - a s``, ``∂z/∂θ_j = -a c - b s``; ``J̇q̇ = -Σ_j R(θ_j)(a_j, b_j) ω_j²``;
* contact (seed ch. 4.3-4.4): spring-damper normal force with the damping faded in over
  ``damping_ramp``, elasto-plastic stick spring, slide at ``|F_t| > μ_s F_n`` with the
  Stribeck law ``μ(v) = μ_d + (μ_s - μ_d) exp(-(v/v_s)²)`` (``F_x = -μ F_n``);
* linearly implicit Euler (seed (4.1) in floating-base form, integrator module docstring):
  ``(M/h + Σ_c J_cᵀ(C_c + h K_c)J_c + Bᵀ(K_d + h K_p)B) Δv = Σ_i J_iᵀ m_i(g - J̇_i q̇)
  + Σ_c J_cᵀ(F_c - h K_c J_c v) + Bᵀ(τ - h K_p B v) + Q_ext``, solved by Cholesky
  (the matrix is symmetric positive definite), ``v⁺ = v + Δv``, ``q⁺ = q + h v⁺``.

Layouts (all float64, C order):

* ``kin`` (P + 2, KIN_COLS) from :func:`kinematics`: rows 0..6 link COMs, 7..P-1 sole points
  (left foot first), row P the whole-body COM, row P+1 ``[mean x of the left sole points,
  of the right]``; columns 0-1 position, 2-3 velocity, 4-5 J̇q̇, 6-12 ∂x/∂θ, 13-19 ∂z/∂θ.
* the gait controller's torque law (:meth:`gait_sim.core.controller.GaitController.torques`,
  seed ch. 4.2.2 / 6.7) as :func:`gait_torques`, the same expressions in the same order;
* ``state`` (7, 9) from :func:`implicit_step`: v⁺, q⁺, Δv/h, ``[normal load left, right]``,
  and the ground truth's per-foot sums (:func:`foot_sums`).
* ``cont`` (2n, CONT_COLS): force x/z, stiffness x/z, damping x/z, in contact, sliding, μ_s,
  μ_d, applied force x/z.

The numba cache lives next to this file (``__pycache__``) or, when that is not writable,
in numba's user-wide cache (``NUMBA_CACHE_DIR`` overrides both); :func:`warm_up` compiles or
loads the kernels once (the batch mode calls it before forking its workers).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
F = TypeVar("F", bound=Callable[..., Any])

GRAVITY = 9.81
KIN_COLS = 20
CONT_COLS = 12
(C_FX, C_FZ, C_KX, C_KZ, C_DX, C_DZ, C_TOUCH, C_SLIDE, C_MUS, C_MUD, C_AX, C_AZ) = range(12)


def _njit(fn: F) -> F:
    """``numba.njit(cache=True)`` with the function's own type for mypy."""
    return cast(F, numba.njit(cache=True)(fn))


@_njit
def kinematics(q: Array, v: Array, oa: Array, ob: Array, com_w: Array,
               n_sole: int) -> Array:
    """Positions, velocities, J̇q̇ and angle Jacobians of all points (``kin`` layout).

    Args:
        q: generalized coordinates (9,).
        v: generalized velocities (9,).
        oa: forward link-frame offsets (P, 7) of each point's path (zero off the path).
        ob: upward offsets (P, 7).
        com_w: link masses / total mass (7,) (rows 0..6 are the link COMs).
        n_sole: sole points per foot (rows 7.. 7 + 2 n_sole).
    """
    npts = oa.shape[0]
    c = np.empty(7)
    s = np.empty(7)
    for j in range(7):
        c[j] = math.cos(q[2 + j])
        s[j] = math.sin(q[2 + j])
    kin = np.zeros((npts + 2, KIN_COLS))
    for k in range(npts):
        x = 0.0
        z = 0.0
        vx = 0.0
        vz = 0.0
        bx = 0.0
        bz = 0.0
        for j in range(7):
            a = oa[k, j]
            b = ob[k, j]
            if a == 0.0 and b == 0.0:
                continue
            px = a * c[j] + b * s[j]
            pz = b * c[j] - a * s[j]
            w = v[2 + j]
            x += px
            z += pz
            vx += pz * w           # ∂x/∂θ = b c - a s = pz
            vz -= px * w           # ∂z/∂θ = -a c - b s = -px
            w2 = w * w
            bx -= px * w2
            bz -= pz * w2
            kin[k, 6 + j] = pz
            kin[k, 13 + j] = -px
        kin[k, 0] = q[0] + x
        kin[k, 1] = q[1] + z
        kin[k, 2] = v[0] + vx
        kin[k, 3] = v[1] + vz
        kin[k, 4] = bx
        kin[k, 5] = bz
    # whole-body COM: the mass-weighted link COMs (offsets from the hip weighted, then + r_h)
    cx = 0.0
    cz = 0.0
    cvx = 0.0
    cvz = 0.0
    for i in range(7):
        w = com_w[i]
        cx += w * (kin[i, 0] - q[0])
        cz += w * (kin[i, 1] - q[1])
        cvx += w * (kin[i, 2] - v[0])
        cvz += w * (kin[i, 3] - v[1])
        kin[npts, 4] += w * kin[i, 4]
        kin[npts, 5] += w * kin[i, 5]
        for j in range(14):
            kin[npts, 6 + j] += w * kin[i, 6 + j]
    kin[npts, 0] = q[0] + cx
    kin[npts, 1] = q[1] + cz
    kin[npts, 2] = v[0] + cvx
    kin[npts, 3] = v[1] + cvz
    # mean x of each foot's sole points (the controller's ankle_x)
    for f in range(2):
        sx = 0.0
        for k in range(n_sole):
            sx += kin[7 + f * n_sole + k, 0]
        kin[npts + 1, f] = sx / n_sole
    return kin


@_njit
def floor_friction(x: float, mu0: Array, patches: Array) -> tuple[float, float]:
    """Static and dynamic friction at floor position x (the last matching patch wins).

    Args:
        x: world x [m].
        mu0: default ``[μ_s, μ_d]``.
        patches: (m, 4) rows ``[x_min, x_max, μ_s, μ_d]``.
    """
    mus = mu0[0]
    mud = mu0[1]
    for i in range(patches.shape[0]):
        if x >= patches[i, 0] and x < patches[i, 1]:
            mus = patches[i, 2]
            mud = patches[i, 3]
    return mus, mud


@_njit
def contact_law(kin: Array, first: int, count: int, cpar: Array, mu0: Array, patches: Array,
                anchor: Array, sliding: BoolArray, slide_dir: Array, cont: Array) -> None:
    """Floor forces and their linearisation on the sole points; updates the contact modes.

    Args:
        kin: point kinematics (``kin`` layout); the sole points are rows first..first+count.
        first: first sole row of ``kin``.
        count: number of sole points (both feet).
        cpar: ``[k_n, c_n, 1 / damping_ramp, k_t, c_t, 1 / v_stribeck, v_stick]``.
        mu0: default floor ``[μ_s, μ_d]``.
        patches: floor patches (m, 4).
        anchor: stick anchors (count,), NaN off the floor (updated).
        sliding: slide mode per point (updated).
        slide_dir: sign of the sliding velocity per point (updated).
        cont: output (count, CONT_COLS), written in full.
    """
    kn = cpar[0]
    cn_full = cpar[1]
    ramp_inv = cpar[2]
    kt = cpar[3]
    ct = cpar[4]
    vs_inv = cpar[5]
    v_stick = cpar[6]
    kt_inv = 1.0 / kt
    for k in range(count):
        row = first + k
        x = kin[row, 0]
        z = kin[row, 1]
        vx = kin[row, 2]
        vz = kin[row, 3]
        mus, mud = floor_friction(x, mu0, patches)
        for col in range(CONT_COLS):
            cont[k, col] = 0.0
        cont[k, C_MUS] = mus
        cont[k, C_MUD] = mud
        pen = -z
        if not pen > 0.0:
            anchor[k] = math.nan
            sliding[k] = False
            continue
        cont[k, C_TOUCH] = 1.0
        r = pen * ramp_inv
        cn = (r if r < 1.0 else 1.0) * cn_full
        fn = kn * pen - cn * vz
        if fn < 0.0:
            fn = 0.0
        loaded = fn > 0.0
        a = anchor[k]
        if a != a:
            a = x
            anchor[k] = x
        trial = -kt * (x - a) - ct * vx
        sl = sliding[k]
        if sl:
            sl = vx * slide_dir[k] > v_stick
        limit = mus * fn
        if not sl and abs(trial) > limit:
            if abs(vx) > 1e-6:
                slide_dir[k] = 1.0 if vx > 0.0 else -1.0
            else:
                slide_dir[k] = -1.0 if trial > 0.0 else (1.0 if trial < 0.0 else 0.0)
            sl = True
        sliding[k] = sl
        if sl:
            y = vx * vs_inv
            mu = mud + (mus - mud) * math.exp(-(y * y))
            ft = -slide_dir[k] * mu * fn
            anchor[k] = x + ft * kt_inv
            cont[k, C_SLIDE] = 1.0
        else:
            ft = trial if trial < limit else limit
            if ft < -limit:
                ft = -limit
            if loaded:
                cont[k, C_KX] = kt
                cont[k, C_DX] = ct
        cont[k, C_FX] = ft
        cont[k, C_FZ] = fn
        if loaded:
            cont[k, C_KZ] = kn
            cont[k, C_DZ] = cn


@_njit
def _add_row(A: Array, Q: Array, kin: Array, row: int, axis: int, w: float,
             gval: float) -> None:
    """A += w r rᵀ, Q += r g for the Jacobian row r of point ``row`` along ``axis`` (0 x, 1 z)."""
    r = np.empty(9)
    r[0] = 1.0 if axis == 0 else 0.0
    r[1] = 1.0 - r[0]
    base = 6 + 7 * axis
    for j in range(7):
        r[2 + j] = kin[row, base + j]
    if w != 0.0:
        for a in range(9):
            wa = w * r[a]
            if wa != 0.0:
                for b in range(a, 9):
                    A[a, b] += wa * r[b]
    if gval != 0.0:
        for a in range(9):
            Q[a] += r[a] * gval


@_njit
def cholesky_solve(A: Array, b: Array) -> Array:
    """Solve A x = b for a symmetric positive definite A given by its upper triangle.

    Returns NaNs when A is not positive definite (the caller rejects non-finite updates).
    """
    n = A.shape[0]
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            acc = A[j, i]                 # upper triangle: A[j, i] with j <= i
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i == j:
                if not acc > 0.0:
                    return np.full(n, math.nan)
                L[i, i] = math.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    y = np.empty(n)
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]
    return x


@_njit
def implicit_step(q: Array, v: Array, kin: Array, tau: Array, kp: Array, kd: Array,
                  q_ext: Array, h: float, mass: Array, inertia: Array, B: Array,
                  n_sole: int, cpar: Array, mu0: Array, patches: Array, anchor: Array,
                  sliding: BoolArray, slide_dir: Array, shoe_x: Array, shoe_z: Array,
                  heel_pt: Array) -> tuple[Array, Array]:
    """One linearly implicit Euler step with the contact law (module docstring).

    Args:
        q: generalized coordinates (9,) at the start of the step.
        v: generalized velocities (9,) at the start of the step.
        kin: :func:`kinematics` of (q, v).
        tau: joint torques (6,).
        kp: joint stiffness whose PD part is taken implicitly (6,).
        kd: joint damping (6,).
        q_ext: extra generalized force (9,).
        h: step [s].
        mass: link masses (7,).
        inertia: link pitch inertias (7,).
        B: joint matrix (6, 9).
        n_sole: sole points per foot.
        cpar: contact constants (see :func:`contact_law`).
        mu0: default floor friction.
        patches: floor patches (m, 4).
        anchor: stick anchors of the 2 n_sole points (updated).
        sliding: slide modes (updated).
        slide_dir: slide directions (updated).
        shoe_x: shoe-frame x of each sole point of one foot (n_sole,).
        shoe_z: shoe-frame z of each sole point (n_sole,).
        heel_pt: 1 for the points behind the heel/forefoot F/T split, else 0 (n_sole,).

    Returns:
        ``state`` (7, 9) and ``cont`` (2 n_sole, CONT_COLS) (module docstring; rows 4-6 of
        ``state`` are the ground truth's per-step sums, :func:`foot_sums`).
    """
    count = 2 * n_sole
    cont = np.empty((count, CONT_COLS))
    contact_law(kin, 7, count, cpar, mu0, patches, anchor, sliding, slide_dir, cont)
    A = np.zeros((9, 9))
    Q = np.zeros(9)
    inv_h = 1.0 / h
    for i in range(7):
        m = mass[i]
        _add_row(A, Q, kin, i, 0, m * inv_h, -m * kin[i, 4])
        _add_row(A, Q, kin, i, 1, m * inv_h, -m * kin[i, 5] - m * GRAVITY)
        A[2 + i, 2 + i] += inertia[i] * inv_h
    gc = np.empty((count, 2))
    wc = np.empty((count, 2))
    for k in range(count):
        row = 7 + k
        for ax in range(2):
            w = cont[k, C_DX + ax] + h * cont[k, C_KX + ax]
            g = cont[k, C_FX + ax] - h * cont[k, C_KX + ax] * kin[row, 2 + ax]
            wc[k, ax] = w
            gc[k, ax] = g
            _add_row(A, Q, kin, row, ax, w, g)
    # joint PD: A += Bᵀ diag(K_d + h K_p) B, Q += Bᵀ (τ - h K_p B v)
    for r in range(6):
        bv = 0.0
        for a in range(9):
            bv += B[r, a] * v[a]
        w = kd[r] + h * kp[r]
        g = tau[r] - h * kp[r] * bv
        for a in range(9):
            ba = B[r, a]
            if ba != 0.0:
                Q[a] += ba * g
                for b in range(a, 9):
                    A[a, b] += w * ba * B[r, b]
    for a in range(9):
        Q[a] += q_ext[a]
    dv = cholesky_solve(A, Q)
    state = np.zeros((7, 9))
    for a in range(9):
        state[0, a] = v[a] + dv[a]
        state[1, a] = q[a] + h * state[0, a]
        state[2, a] = dv[a] * inv_h
    # the forces the step applied: F - h K (J v + J Δv) - C J Δv = gc - wc J Δv
    for k in range(count):
        row = 7 + k
        for ax in range(2):
            jdv = dv[ax]
            base = 6 + 7 * ax
            for j in range(7):
                jdv += kin[row, base + j] * dv[2 + j]
            cont[k, C_AX + ax] = gc[k, ax] - wc[k, ax] * jdv
        state[3, k // n_sole] += cont[k, C_AZ]
    foot_sums(q, kin, cont, n_sole, shoe_x, shoe_z, heel_pt, state)
    return state, cont


@_njit
def foot_sums(q: Array, kin: Array, cont: Array, n_sole: int, shoe_x: Array, shoe_z: Array,
              heel_pt: Array, state: Array) -> None:
    """Per-step load sums of both feet for the ground truth (Trial._foot_sums, same order).

    Writes ``state[4 + foot] = [Σ F_z, Σ F_z x, Σ F_z z, heel load, Σ loaded F_z,
    Σ loaded F_z ẋ, Σ F_x world, Σ F_z world, most loaded point]`` (F_z in shoe axes,
    ``F_x sin θ + F_z cos θ`` with the foot pitch θ at the start of the step; loaded:
    F_z > 1 N) and ``state[6] = [touching left, right, heel height left, right, μ_s left,
    μ_d left, μ_s right, μ_d right (under the most loaded point), Σ F_z x_world]``.
    """
    zmp_num = 0.0
    for f in range(2):
        theta = q[2 + _FOOT[f]]
        c = math.cos(theta)
        s = math.sin(theta)
        fn = 0.0
        mx = 0.0
        mz = 0.0
        heel = 0.0
        ls = 0.0
        lv = 0.0
        tx = 0.0
        tz = 0.0
        best = -math.inf
        idx = 0
        touch = 0.0
        lo = f * n_sole
        for k in range(n_sole):
            fxw = cont[lo + k, C_AX]
            fzw = cont[lo + k, C_AZ]
            fz = fxw * s + fzw * c
            fn += fz
            mx += fz * shoe_x[k]
            mz += fz * shoe_z[k]
            if heel_pt[k] > 0.5:
                heel += fz
            if fz > 1.0:
                ls += fz
                lv += fz * kin[7 + lo + k, 2]
            tx += fxw
            tz += fzw
            if fz > best:
                best = fz
                idx = k
            if cont[lo + k, C_TOUCH] > 0.5:
                touch = 1.0
            zmp_num += fzw * kin[7 + lo + k, 0]
        if best <= 1.0:
            idx = 0
        row = state[4 + f]
        row[0] = fn
        row[1] = mx
        row[2] = mz
        row[3] = heel
        row[4] = ls
        row[5] = lv
        row[6] = tx
        row[7] = tz
        row[8] = idx
        state[6, f] = touch
        state[6, 2 + f] = kin[7 + lo, 1]
        state[6, 4 + 2 * f] = cont[lo + idx, C_MUS]
        state[6, 5 + 2 * f] = cont[lo + idx, C_MUD]
    state[6, 8] = zmp_num


# GaitParams fields read by :func:`gait_torques`, in the order of its ``par`` vector
CONTROL_FIELDS = (
    "hat_lean", "kp_torso", "kd_torso", "kp_swing_hip", "kd_swing_hip", "kp_knee", "kd_knee",
    "kp_knee_stance", "kd_knee_stance", "kp_ankle", "kd_ankle", "kp_ankle_swing",
    "kd_ankle_swing", "c_d", "c_v", "d_ref", "reaction_gain", "max_torque",
    "reaction_lift_time", "reaction_hip_torque", "swing_lead", "clearance_knee",
    "clearance_width", "retraction", "retraction_slope", "retraction_min", "clearance_ankle",
    "kp_knee_preswing", "kd_knee_preswing", "kp_ankle_preswing", "kd_ankle_preswing",
    "preswing_ramp", "step_lift_knee", "step_knee", "step_kp_hip", "step_kd_hip",
    "reaction_knee_flexion", "preswing_phase_rate", "ds_transfer", "ds_transfer_gain",
    "ds_transfer_shape", "ds_transfer_plateau", "ds_transfer_bw", "retraction_start",
    "ds_transfer_knee")
(P_HAT_LEAN, P_KP_TORSO, P_KD_TORSO, P_KP_SWING_HIP, P_KD_SWING_HIP, P_KP_KNEE, P_KD_KNEE,
 P_KP_KNEE_ST, P_KD_KNEE_ST, P_KP_ANKLE, P_KD_ANKLE, P_KP_ANKLE_SW, P_KD_ANKLE_SW, P_C_D, P_C_V,
 P_D_REF, P_REACTION_GAIN, P_MAX_TORQUE, P_LIFT_TIME, P_REACTION_HIP, P_SWING_LEAD,
 P_CLEAR_KNEE, P_CLEAR_WIDTH, P_RETRACTION, P_RETRACTION_SLOPE, P_RETRACTION_MIN,
 P_CLEAR_ANKLE, P_KP_KNEE_PRE, P_KD_KNEE_PRE, P_KP_ANKLE_PRE, P_KD_ANKLE_PRE,
 P_PRESWING_RAMP, P_STEP_LIFT_KNEE, P_STEP_KNEE, P_STEP_KP_HIP,
 P_STEP_KD_HIP, P_REACTION_KNEE, P_PRESWING_RATE, P_DS_TRANSFER, P_DS_GAIN,
 P_DS_SHAPE, P_DS_PLATEAU, P_DS_BW, P_RETRACTION_START,
 P_DS_KNEE) = range(len(CONTROL_FIELDS))
# controller state vector ``st`` of :func:`gait_torques`
(S_T, S_T_HS, S_PERIOD, S_V_CMD, S_AMP, S_LEAD, S_SWING_L, S_SWING_R, S_REACTING,
 S_REACTION_START, S_ANKLE_L, S_ANKLE_R, S_LOAD_L, S_LOAD_R, S_THIGH_MEAN, S_GAIN_SCALE,
 S_LEG_LENGTH, S_STEP_X, S_THIGH_LEN, S_SHANK_LEN, S_TOE_A, S_TOE_B, S_BODY_WEIGHT,
 S_DS_FORCE_L, S_DS_FORCE_R, S_DS_OFF) = range(26)
STATE_SIZE = 26
# reference channels of ``tables``
TAB_KNEE, TAB_ANKLE, TAB_THIGH = range(3)
# link indices (multibody): HAT, thigh, shank, foot per side
_THIGH = (1, 4)
_SHANK = (2, 5)
_FOOT = (3, 6)


@_njit
def _ref_angle(tables: Array, ch: int, phase: float) -> tuple[float, float]:
    """GaitReference.angle: linear interpolation in the table of one Fourier channel."""
    size = tables.shape[2] - 1
    x = (phase % 1.0) * size
    i = int(x)
    if i >= size:
        i = size - 1
    f = x - i
    v0 = tables[ch, 0, i]
    d0 = tables[ch, 1, i]
    return v0 + f * (tables[ch, 0, i + 1] - v0), d0 + f * (tables[ch, 1, i + 1] - d0)


@_njit
def gait_torques(q: Array, v: Array, com: Array, com_vel: Array, st: Array, par: Array,
                 tables: Array) -> Array:
    """GaitController.torques as a kernel: rows [τ, k_p, k_d] (3, 6) (same law, same order).

    Args:
        q: generalized coordinates (9,).
        v: generalized velocities (9,).
        com: whole-body COM position (2,).
        com_vel: whole-body COM velocity (2,).
        st: controller state (STATE_SIZE,), ``S_*`` indices: time, lead heel-strike time,
            stride time, commanded speed, thigh amplitude scale, lead side (0 left, 1 right),
            swing flags, reacting side (-1 none), reaction start, ankle x and normal load per
            side, reference thigh mean, gain scale, leg length, compensatory step target x,
            thigh and shank length, the toe point (a, b) in the foot frame, body weight,
            integral weight-transfer force per side, 1 when the lead foot slips (no
            weight transfer).
        par: gains in CONTROL_FIELDS order.
        tables: reference tables (3 channels knee/ankle/thigh, value/rate, TABLE_SIZE + 1).
    """
    out = np.zeros((3, 6))
    t = st[S_T]
    T = st[S_PERIOD]
    rate = 1.0 / T
    v_cmd = st[S_V_CMD]
    amp = st[S_AMP]
    lead = int(st[S_LEAD])
    reacting = int(st[S_REACTING])
    thigh_mean = st[S_THIGH_MEAN]
    torso = par[P_KP_TORSO] * (par[P_HAT_LEAN] - q[2]) - par[P_KD_TORSO] * v[2]
    swing_hip_total = 0.0
    pull_back = np.zeros(2)
    base = (t - st[S_T_HS]) / T
    for side in range(2):
        swing = st[S_SWING_L + side] > 0.5
        hip_i = 3 * side
        knee_i = hip_i + 1
        ankle_i = hip_i + 2
        th_thigh = q[2 + _THIGH[side]]
        om_thigh = v[2 + _THIGH[side]]
        phi = base if side == lead else base + 0.5
        pre_rate = 1.0
        ds_knee = 0.0
        ds_ankle = 0.0
        if swing:
            ph = phi + par[P_SWING_LEAD]
            if ph > 1.0:
                ph = 1.0
        elif side != lead and phi > 0.5 and par[P_PRESWING_RATE] != 1.0:
            pre_rate = par[P_PRESWING_RATE]
            ph = 0.5 + pre_rate * (phi - 0.5)
        else:
            ph = phi
        knee_d, knee_r = _ref_angle(tables, TAB_KNEE, ph)
        ankle_d, ankle_r = _ref_angle(tables, TAB_ANKLE, ph)
        if pre_rate != 1.0:
            knee_r *= pre_rate
            ankle_r *= pre_rate
        thigh_d, thigh_r = _ref_angle(tables, TAB_THIGH, ph)
        thigh_d = thigh_mean + amp * (thigh_d - thigh_mean)
        thigh_r *= amp
        knee = q[2 + _SHANK[side]] - th_thigh
        knee_v = v[2 + _SHANK[side]] - om_thigh
        ankle = q[2 + _SHANK[side]] - q[2 + _FOOT[side]]
        ankle_v = v[2 + _SHANK[side]] - v[2 + _FOOT[side]]
        if swing:
            bump = (ph - 0.6) / par[P_CLEAR_WIDTH]
            bump = min(max(bump, 0.0), 1.0)
            knee_d += par[P_CLEAR_KNEE] * math.sin(math.pi * bump)
            if ph > 0.62:
                ankle_d = max(ankle_d, par[P_CLEAR_ANKLE])
                ankle_r = 0.0
            stance_side = 1 - side
            d = com[0] - st[S_ANKLE_L + stance_side]
            target = thigh_d - par[P_C_D] * (d - par[P_D_REF]) - par[P_C_V] * (com_vel[0] - v_cmd)
            retraction = max(par[P_RETRACTION] + par[P_RETRACTION_SLOPE] * (v_cmd - 1.2),
                             par[P_RETRACTION_MIN])
            target += retraction * min(max((phi - par[P_RETRACTION_START]) / 0.1, 0.0), 1.0)
            kp_h = par[P_KP_SWING_HIP]
            kd_h = par[P_KD_SWING_HIP]
            if reacting == stance_side:
                reach = (st[S_STEP_X] - q[0]) / (0.95 * st[S_LEG_LENGTH])
                step_target = -math.asin(min(max(reach, -0.9), 0.9))
                g = par[P_REACTION_GAIN]
                target = g * step_target + (1.0 - g) * target
                lift = t - st[S_REACTION_START] < par[P_LIFT_TIME]
                knee_d = par[P_STEP_LIFT_KNEE] if lift else par[P_STEP_KNEE]
                knee_r = 0.0
                ankle_d = 0.2
                ankle_r = 0.0
                thigh_r = 0.0
                kp_h = par[P_STEP_KP_HIP]
                kd_h = par[P_STEP_KD_HIP]
            hip_tau = -(kp_h * (target - th_thigh) + kd_h * (thigh_r * rate - om_thigh))
            swing_hip_total += hip_tau
            out[0, hip_i] = hip_tau
            kp_a = par[P_KP_ANKLE_SW]
            kd_a = par[P_KD_ANKLE_SW]
            kp_k = par[P_KP_KNEE]
            kd_k = par[P_KD_KNEE]
        else:
            kp_a = par[P_KP_ANKLE]
            kd_a = par[P_KD_ANKLE]
            kp_k = par[P_KP_KNEE_ST]
            kd_k = par[P_KD_KNEE_ST]
            if lead != side:
                r = min(max((phi - 0.5) / par[P_PRESWING_RAMP], 0.0), 1.0)
                if par[P_KP_KNEE_PRE] > 0.0:
                    kp_k += r * (par[P_KP_KNEE_PRE] - kp_k)
                    kd_k += r * (par[P_KD_KNEE_PRE] - kd_k)
                if par[P_KP_ANKLE_PRE] > 0.0:
                    kp_a += r * (par[P_KP_ANKLE_PRE] - kp_a)
                    kd_a += r * (par[P_KD_ANKLE_PRE] - kd_a)
                if (par[P_DS_TRANSFER] > 0.0 and reacting < 0 and st[S_DS_OFF] < 0.5
                        and st[S_LOAD_L + side] > 0.0):
                    # double-stance weight transfer (GaitController._weight_transfer)
                    s_ds = min(max((phi - 0.5) / par[P_DS_TRANSFER], 0.0), 1.0)
                    ds_total = st[S_LOAD_L] + st[S_LOAD_R]
                    share = 1.0 - s_ds
                    if par[P_DS_SHAPE] != 1.0:
                        share = share ** par[P_DS_SHAPE]
                    share = min(share, par[P_DS_PLATEAU])
                    w_bw = par[P_DS_BW]
                    ds_load = (1.0 - w_bw) * ds_total + w_bw * st[S_BODY_WEIGHT]
                    f_ds = (par[P_DS_GAIN] * (share * ds_load - st[S_LOAD_L + side])
                            + st[S_DS_FORCE_L + side])
                    f_ds = min(max(f_ds, -ds_total), ds_total)
                    x_knee = q[0] - st[S_THIGH_LEN] * math.sin(th_thigh)
                    x_ankle = x_knee - st[S_SHANK_LEN] * math.sin(q[2 + _SHANK[side]])
                    th_foot = q[2 + _FOOT[side]]
                    x_p = (x_ankle + st[S_TOE_A] * math.cos(th_foot)
                           + st[S_TOE_B] * math.sin(th_foot))
                    gs = st[S_GAIN_SCALE]
                    ds_knee = par[P_DS_KNEE] * f_ds * (x_p - x_knee) / gs
                    ds_ankle = -f_ds * (x_p - x_ankle) / gs
            if reacting == side:
                knee_d = knee_d + par[P_REACTION_KNEE] * par[P_REACTION_GAIN]
                knee_r = 0.0
                pull_back[side] = par[P_REACTION_HIP] * par[P_REACTION_GAIN]
        out[0, knee_i] = kp_k * (knee_d - knee) + kd_k * (knee_r * rate - knee_v) + ds_knee
        out[0, ankle_i] = (kp_a * (ankle_d - ankle) + kd_a * (ankle_r * rate - ankle_v)
                           + ds_ankle)
        out[1, knee_i] = kp_k
        out[2, knee_i] = kd_k
        out[1, ankle_i] = kp_a
        out[2, ankle_i] = kd_a
    need = torso - swing_hip_total
    total = 0.0
    for side in range(2):
        if st[S_SWING_L + side] <= 0.5:
            total += max(st[S_LOAD_L + side], 1.0)
    for side in range(2):
        if st[S_SWING_L + side] <= 0.5:
            w = max(st[S_LOAD_L + side], 1.0)
            out[0, 3 * side] = w / total * need - pull_back[side]
    g = st[S_GAIN_SCALE]
    lim = par[P_MAX_TORQUE] * g
    for j in range(6):
        out[0, j] = min(max(out[0, j] * g, -lim), lim)
        out[1, j] *= g
        out[2, j] *= g
    return out


def warm_up() -> None:
    """Compile (or load from the cache) every kernel once, on a tiny 1-point-per-foot model."""
    q = np.zeros(9)
    q[1] = 0.9
    v = np.zeros(9)
    oa = np.zeros((9, 7))
    ob = np.zeros((9, 7))
    ob[:, 0] = -0.1
    kin = kinematics(q, v, oa, ob, np.full(7, 1.0 / 7.0), 1)
    implicit_step(q, v, kin, np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(9), 1e-3,
                  np.ones(7), np.ones(7), np.zeros((6, 9)), 1,
                  np.array([6e4, 1e3, 333.0, 1.5e5, 600.0, 100.0, 0.004]),
                  np.array([1.05, 0.75]), np.zeros((0, 4)), np.full(2, math.nan),
                  np.zeros(2, dtype=np.bool_), np.zeros(2), np.zeros(1), np.zeros(1),
                  np.zeros(1))
    st = np.zeros(STATE_SIZE)
    st[S_PERIOD] = 1.0
    st[S_REACTING] = -1.0
    gait_torques(q, v, np.zeros(2), np.zeros(2), st, np.ones(len(CONTROL_FIELDS)),
                 np.zeros((3, 2, 3)))


__all__ = ["CONTROL_FIELDS", "CONT_COLS", "KIN_COLS", "STATE_SIZE", "contact_law",
           "floor_friction", "gait_torques", "implicit_step", "kinematics", "warm_up"]
