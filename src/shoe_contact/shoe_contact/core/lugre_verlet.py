"""Second-order explicit integrator of the LuGre/beam network, compiled with numba (issue 5 s3).

Same model as :mod:`shoe_contact.core.lugre` (seed (3.1)-(3.9), Algorithm 2): beam i has tip
displacement u_i, velocity v_i and bristle deflection z_i (2D), tip mass m, and feels

* bending (3.3) and neighbour springs (3.4)-(3.6): F_s = -k_b (u_i - s) - (K u)_i;
* LuGre friction (3.7)-(3.8): ż = v - c z, c_i = σ0^i |v_i| / (g(|v_i|) f_z^i),
  f_f = σ0 z + σ1 ż + σ2 v = (σ0 - σ1 c) z + (σ1 + σ2) v;
* motion (3.1): m v̇ = F_s - f_f.

Optionally σ1 falls with the speed, σ1(v) = σ1 exp(-(|v| / v_d)^2) (the dissipative LuGre
variant of Olsson et al. 1998; ``sigma1_decay_velocity`` = v_d, None = the seed's constant σ1).
Optionally μ_S and μ_C rise with each beam's sliding distance (running-in, seed ch. 3.4.2,
:class:`RunningIn`; ``running_in`` = None, the default, is the seed's constant-coefficient
model and runs the unchanged :func:`_advance_kernel`).

One step h ("kick-drift-kick" with the damping split trapezoidally; c frozen at the mid-step
speed for the bristle):

1. v* = v + h/(2m) (F_s(u, s) - f_f(v, z))                      (explicit half kick)
2. c* = c(|v*|): u' = u + h v*, z' = e^{-c* h} z + (1 - e^{-c* h}) / c* v*   ((3.7a) exact
   for frozen c and v; keeps |z| <= μ_S f_z / σ0 like the exact flow), s' = s + h ṡ
3. v' = [v* + h/(2m) (F_s(u', s') - (σ0 - σ1 c*) z')] / (1 + h (σ1 + σ2) / (2m))
                                                                 (implicit half kick)

For the linear part this is Störmer-Verlet for the springs and the trapezoidal rule for the
damping (second order, one evaluation of K u per step). The velocity-dependent rate c enters
the end kick at its mid-step value c*, which leaves a first-order term with a small constant
(4-beam test patch sliding at 0.02 m/s: max friction error 6e-6 of the friction at
h/4 = 0.2 * 2 / ω_max, halving with the step). The scheme is stable for h ω_max < 2 with
ω_max^2 = (k_b + σ0 + λ_max(K)) / m. The step is chosen from the stiffness and the mass,
h = ``step_factor`` * 2 / ω_max (0.75 by default), and made at most (σ1 + σ2) h / m <= 1 so
that the explicit half of the damping stays monotone. The friction impulse of a step is the
trapezoid h (f_f(start) + f_f(end)) / 2.

The step bound knows the stiffness, the mass and σ1, not how fast the friction law turns
with the speed. Measured on the fingertip (docs/shoe_contact.md, "Session 3"): the seed's
constant σ1 (E = 2 MPa) is converged at the default step; the softer E = 2e5 Pa network's
first cycles need step_factor <= 0.19, and Olsson's σ1(v) with a small v_d (0.2 v_s) needs
<= 0.05 (at 0.75 it loses the cycle altogether). Check a new parameter set at h/2 and h/4.

Why this matters here: the symplectic-Euler reference of the previous sessions converged
only to first order with a large constant (fingertip cycle period 0.54 / 0.51 / 0.50 s at
dt 4 / 2 / 1 µs), because the stiff linear damping σ1 (σ1/m = 2.3e4 1/s) was evaluated at
the old velocity. With the trapezoidal damping and the mid-step rate the same cycle is
converged at h = 2.4e-5 s (docs/shoe_contact.md, "Compiled integrator").

Locally implicit friction (``implicit_friction=True``, issue 5 s5b; the running-in profile
``fingertip.running_in_setup()`` uses it). Why the scheme above needs small steps with a
heavy σ1 on a light tip (σ1/m = 7.6e4 1/s for the profile): in the kicks the damping
(σ1 + σ2) v is implicit but the bristle-rate term -σ1 c(v) z is frozen (c at the start of
the first kick, at c* in the end kick). In sliding c z ≈ v, so the frozen term cancels most
of the implicit damping, and what is left acts as an extra tip inertia of ~h σ1 / 2 (at
step factor 0.19 that is about the tip mass itself: the fingertip period came out 26 % long;
the explicit half kick also caps h at m / (σ1 + σ2)). The remedy is to take the whole local
friction law implicitly, with its exact speed dependence, in both half kicks:

1. m (v* - v) = h/2 (F_s(u, s) - f_f(v*, z)), f_f(v, z) = σ0 z + (σ1 + σ2) v - σ1 c(|v|) z
   (implicit Euler half kick; F_s and z at the start)
2. u' = u + h v*, z' = e^{-c* h} z + (1 - e^{-c* h}) / c* v* with c* = c(|v*|), s' = s + h ṡ
3. m (v' - v*) = h/2 (F_s(u', s') - f_f(v', z'))                (implicit Euler half kick)

Implicit: the damping σ1, σ2 and the speed-dependent bristle rate c(|v|) (the stiff, local
terms: their rate σ1/m is far above the stick-slip dynamics). Explicit: the springs k_b, K
(coupled, stiffness-limited as before: one K u per step, no linear solve) and the bristle
stiffness σ0 (through z, advanced exactly for the frozen c* in the drift). Each kick is
per beam: A v - β c(|v|) z = b with A = m + h (σ1 + σ2) / 2, β = h σ1 / 2,
b = m v_start + h/2 (F_s - σ0 z); for a given speed ρ it is linear (v = (b + β c(ρ) z) / A),
so it reduces to one scalar root ρ = |b + β c(ρ) z| / A, found by Newton
(:func:`_local_kicks`). The friction impulse of a step is the momentum the two kicks
exchange, h/2 (f_f(v*, z) + f_f(v', z')) = h/2 (F_s + F_s') - m (v' - v).

Step chooser: the cap m / (σ1 + σ2) is gone (the damping is implicit). The explicit springs
and σ0 keep h = step_factor * 2 / ω_max, ω_max^2 = (k_b + σ0 + λ_max(K)) / m (the bound of
an undamped sliding tip). New: :func:`implicit_step_cap`, h <= m / (σ1 (κ_max - 1) - σ2),
half the bound 2 m / (σ1 (κ_max - 1) - σ2) under which the local kick has a single root
(κ_max: the largest speed slope of the bristle term, :func:`local_kick_gain`; 2.6e-5 s for
the profile, step factor 0.4). In the limit m -> 0 the kicks slave v to the quasi-static
velocity and the scheme is explicit Euler in (u, z): first order there, second order
(Verlet) for the undamped springs. Accuracy, not stability, then sets the step (measured,
docs/shoe_contact.md "Session 5b"): each stick-slip cycle ends in a ~1.5 ms slip avalanche
with tip speeds up to ~0.3 m/s (330 ṡ); the profile's cycles agree with the small-step
reference within ~5 % at step factor 0.19 (h = 1.2e-5 s) and are 25-35 % small at 0.28-0.4.
:func:`advance_reference_implicit` is the numpy formulation (root by bisection to
convergence); :func:`_advance_kernel_implicit` the compiled one.

Session 6 (docs/shoe_contact.md "Session 6"): the implicit kernel stops its Newton loop by
a tolerance (:data:`LOCAL_NEWTON_TOLERANCE`) and starts it from linear extrapolations of the
velocity; ``kick_updates=1`` makes every kick one Newton update with the rate linearised
(:func:`_local_kick_linear`, the linearly implicit kick, steps up to half the kick cap);
``adaptive_tolerance`` chooses the step per step (:func:`_advance_kernel_implicit_adaptive`);
``edges`` with a y sign per edge carry the mirror half of :mod:`shoe_contact.core.lugre_mirror`.

Session 6b (docs/shoe_contact.md "Session 6b"): ``refine_unloaded`` gives the beams at the
load floor the slaved-bristle kick (:func:`_slaved_kicks`, numpy reference
:func:`slaved_kicks_reference`), which admits the linear kicks up to the kick cap and with
the controller (the cap's NaN was such a beam running away); it shifts the profile's cycles
(-7 % transient amplitude), so it is an option. The controller with ``kick_updates=1`` and
no ``refine_unloaded`` takes the linear kick at steps up to half the cap and the iterated
kick above. Without mirror edges the implicit kernels run the unsigned spring loop (same
bits, ~15 % cheaper K u).

:func:`advance_reference` is the numpy formulation (vectorized, K applied as a sparse matrix);
:func:`_advance_kernel` computes the same steps with scalar loops that numba compiles
(``@numba.njit(cache=True, fastmath=True, error_model="numpy")``) into vectorised per-beam
loops, with K applied edge by edge (:func:`spring_edges`) and e^-x by the polynomial
:func:`_exp_neg` (relative error < 2e-12, 0 beyond x = 40).
``test_contact_lugre_verlet.py`` checks the kernel against the reference.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar, cast

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.geometry import BoolArray, FloatArray, IntArray
from shoe_contact.core.lugre import LugreParams, classify_stick_slip

F = TypeVar("F", bound=Callable[..., Any])


def _njit(fn: F) -> F:
    """``numba.njit(cache=True)`` with the function's own type for mypy.

    ``fastmath`` and ``error_model="numpy"`` (no ZeroDivisionError branch) let LLVM
    vectorise the per-beam loops; :func:`_exp_neg` is a vectorisable exp (numba has no
    vector exp here).
    """
    return cast(F, numba.njit(cache=True, fastmath=True, error_model="numpy")(fn))


def _njit_inline(fn: F) -> F:
    """:func:`_njit`, inlined into its callers at numba's IR level.

    The kernels that call it keep their speed (measured: a per-beam *element* helper inlined
    this way slowed the running-in kernel 3x, so only whole loops are shared).
    """
    return cast(F, numba.njit(cache=True, fastmath=True, error_model="numpy",
                              inline="always")(fn))


#: _exp_neg(x) returns 0 for x >= this (e^-40 = 4e-18)
EXP_NEG_CUTOFF = 40.0


@_njit
def _exp_neg(x: float) -> float:
    """e^-x for x >= 0, relative error < 2e-12; 0 for x >= 40 (branch-free, vectorisable).

    Degree-13 Taylor polynomial of e^-y at y = min(x, 40)/64 (|y| <= 0.625, truncation
    y^14/14! < 2e-14), squared six times (error x 64).
    """
    y = min(x, EXP_NEG_CUTOFF) * (1.0 / 64.0)
    p = 1.0 / 6227020800.0
    p = p * -y + 1.0 / 479001600.0
    p = p * -y + 1.0 / 39916800.0
    p = p * -y + 1.0 / 3628800.0
    p = p * -y + 1.0 / 362880.0
    p = p * -y + 1.0 / 40320.0
    p = p * -y + 1.0 / 5040.0
    p = p * -y + 1.0 / 720.0
    p = p * -y + 1.0 / 120.0
    p = p * -y + 1.0 / 24.0
    p = p * -y + 1.0 / 6.0
    p = p * -y + 0.5
    p = p * -y + 1.0
    p = p * -y + 1.0
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p if x < EXP_NEG_CUTOFF else 0.0


def spring_edges(stiffness: sp.spmatrix) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """Split the 2N x 2N spring operator K into springs and a residual diagonal.

    K u at beam b = R_b u_b + Σ_j C_bj (u_b - u_j) with C_bj = -K_bj (the 2x2 off-diagonal
    block of the pair) and R_b = K_bb - Σ_j C_bj (zero for a pure spring network).

    Returns:
        i, j: (E,) beams of every pair (i < j); c: (E, 3) [C_xx, C_xy, C_yy];
        r: (N, 3) residual diagonal blocks [R_xx, R_xy, R_yy].
    """
    k = sp.coo_matrix(stiffness)
    n = k.shape[0] // 2
    bi, bj = k.row // 2, k.col // 2
    comp = 2 * (k.row % 2) + (k.col % 2)  # 0 xx, 1 xy, 2 yx, 3 yy
    blocks: dict[tuple[int, int], FloatArray] = {}
    for a, b, q, val in zip(bi.tolist(), bj.tolist(), comp.tolist(), k.data.tolist(),
                            strict=True):
        blk = blocks.setdefault((a, b), np.zeros(4))
        blk[q] += val
    pairs = sorted(key for key in blocks if key[0] < key[1])
    i = np.array([p[0] for p in pairs], dtype=np.int64)
    j = np.array([p[1] for p in pairs], dtype=np.int64)
    c = np.zeros((len(pairs), 3))
    for e, key in enumerate(pairs):
        blk = -blocks[key]
        c[e] = (blk[0], 0.5 * (blk[1] + blk[2]), blk[3])
    r = np.zeros((n, 3))
    for b in range(n):
        d = blocks.get((b, b))
        if d is not None:
            r[b] = (d[0], 0.5 * (d[1] + d[2]), d[3])
    np.add.at(r, i, -c)
    np.add.at(r, j, -c)
    r[np.abs(r) < 1e-9 * max(float(np.abs(c).max()) if c.size else 0.0, 1e-300)] = 0.0
    return i, j, c, r


@_njit
def _spring_force(u: FloatArray, s_x: float, s_y: float, k_b: float, ei: IntArray,
                  ej: IntArray, ec: FloatArray, rd: FloatArray, out: FloatArray) -> None:
    """Write -k_b (u - s) - K u into ``out``; u, out (2, N), ec (3, E), rd (3, N) rows."""
    n = u.shape[1]
    for b in range(n):
        ux = u[0, b]
        uy = u[1, b]
        out[0, b] = -k_b * (ux - s_x) - (rd[0, b] * ux + rd[1, b] * uy)
        out[1, b] = -k_b * (uy - s_y) - (rd[1, b] * ux + rd[2, b] * uy)
    for e in range(ei.shape[0]):
        a = ei[e]
        b = ej[e]
        dx = u[0, a] - u[0, b]
        dy = u[1, a] - u[1, b]
        fx = ec[0, e] * dx + ec[1, e] * dy
        fy = ec[1, e] * dx + ec[2, e] * dy
        out[0, a] -= fx
        out[1, a] -= fy
        out[0, b] += fx
        out[1, b] += fy


@_njit_inline
def _closing_kick(v: FloatArray, z: FloatArray, fs: FloatArray, c_mid: FloatArray,
                  s1_mid: FloatArray, s0: float, s2: float, h2m: float, hh: float,
                  impulse: FloatArray) -> None:
    """The second half kick of the two explicit-damping kernels, in place.

    Damping implicit, the bristle rate and σ1 at their mid-step values, impulse accumulated.
    """
    for b in range(v.shape[1]):
        s1b = s1_mid[b]
        kz = s0 - s1b * c_mid[b]
        kv = s1b + s2
        vx = (v[0, b] + h2m * (fs[0, b] - kz * z[0, b])) / (1.0 + h2m * kv)
        vy = (v[1, b] + h2m * (fs[1, b] - kz * z[1, b])) / (1.0 + h2m * kv)
        v[0, b] = vx
        v[1, b] = vy
        impulse[0, b] += hh * (kz * z[0, b] + kv * vx)
        impulse[1, b] += hh * (kz * z[1, b] + kv * vy)


@_njit
def _advance_kernel(u: FloatArray, v: FloatArray, z: FloatArray, s: FloatArray,
                    s_dot: FloatArray, h: float, steps: int, ei: IntArray, ej: IntArray,
                    ec: FloatArray, rd: FloatArray, f_z: FloatArray, params: FloatArray,
                    impulse: FloatArray) -> None:
    """``steps`` steps of the module's scheme, in place (u, v, z, s, impulse).

    u, v, z, impulse are (2, N) (x row, y row); ``params`` = [m, k_b, σ0, σ1, σ2, μ_S, μ_C,
    v_s, α, v_d] (v_d <= 0: constant σ1). Only α = 2 (the seed's Table 3.2): the class uses
    the numpy reference for any other α (a general power would stop the vectorisation).
    """
    m, k_b, s0, s1, s2, mu_s, mu_c, v_s, _alpha, v_d = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6],
        params[7], params[8], params[9])
    n = f_z.shape[0]
    h2m = 0.5 * h / m
    hh = 0.5 * h
    dmu = mu_s - mu_c
    inv_vs2 = 1.0 / (v_s * v_s)
    inv_vd2 = 1.0 / (v_d * v_d) if v_d > 0.0 else 0.0  # 0: e^0 = 1, constant σ1
    s0_fz = np.empty(n)
    for b in range(n):
        s0_fz[b] = s0 / f_z[b]
    fs = np.empty((2, n))
    c_mid = np.empty(n)
    s1_mid = np.empty(n)
    _spring_force(u, s[0], s[1], k_b, ei, ej, ec, rd, fs)
    for _ in range(steps):
        for b in range(n):
            vx = v[0, b]
            vy = v[1, b]
            q = vx * vx + vy * vy
            x = q * inv_vs2
            c = s0_fz[b] * math.sqrt(q) / (mu_c + dmu * _exp_neg(x))
            s1b = s1 * _exp_neg(q * inv_vd2)
            kz = s0 - s1b * c
            kv = s1b + s2
            fx = kz * z[0, b] + kv * vx
            fy = kz * z[1, b] + kv * vy
            impulse[0, b] += hh * fx
            impulse[1, b] += hh * fy
            vx += h2m * (fs[0, b] - fx)
            vy += h2m * (fs[1, b] - fy)
            v[0, b] = vx
            v[1, b] = vy
            q = vx * vx + vy * vy
            x = q * inv_vs2
            c = s0_fz[b] * math.sqrt(q) / (mu_c + dmu * _exp_neg(x))
            ch = c * h
            a = _exp_neg(ch)
            # (1 - e^-ch) / c, by its series where the quotient would cancel
            phi = h * (1.0 - 0.5 * ch + ch * ch * (1.0 / 6.0)) if ch < 1e-3 else (
                (1.0 - a) / max(c, 1e-300))
            c_mid[b] = c
            s1_mid[b] = s1 * _exp_neg(q * inv_vd2)
            u[0, b] += h * vx
            u[1, b] += h * vy
            z[0, b] = a * z[0, b] + phi * vx
            z[1, b] = a * z[1, b] + phi * vy
        s[0] += h * s_dot[0]
        s[1] += h * s_dot[1]
        _spring_force(u, s[0], s[1], k_b, ei, ej, ec, rd, fs)
        _closing_kick(v, z, fs, c_mid, s1_mid, s0, s2, h2m, hh, impulse)



@_njit
def _advance_kernel_running_in(u: FloatArray, v: FloatArray, z: FloatArray, s: FloatArray,
                                s_dot: FloatArray, h: float, steps: int, ei: IntArray,
                                ej: IntArray, ec: FloatArray, rd: FloatArray, f_z: FloatArray,
                                params: FloatArray,
                                impulse: FloatArray, dist: FloatArray,
                                run_in: FloatArray) -> None:
    """:func:`_advance_kernel` with running-in friction (:class:`RunningIn`), in place.

    Same arguments plus ``dist`` (N,), the sliding distances d_i = ∫|v_i| dt (advanced by
    h |v*| at the mid-step speed), and ``run_in`` = [μ_S0, μ_C0, 1/d_c]; params[5:7] are
    μ_S∞, μ_C∞. μ_S(d_i), μ_C(d_i) are frozen over a step at the start-of-step distance.
    A separate kernel, not a branch of :func:`_advance_kernel`: a run-time branch in the
    per-beam loop stopped its vectorisation (4.5x slower with the option off).
    """
    m, k_b, s0, s1, s2, mu_s, mu_c, v_s, _alpha, v_d = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6],
        params[7], params[8], params[9])
    mu_s0, mu_c0, inv_dc = run_in[0], run_in[1], run_in[2]
    n = f_z.shape[0]
    h2m = 0.5 * h / m
    hh = 0.5 * h
    inv_vs2 = 1.0 / (v_s * v_s)
    inv_vd2 = 1.0 / (v_d * v_d) if v_d > 0.0 else 0.0  # 0: e^0 = 1, constant σ1
    s0_fz = np.empty(n)
    for b in range(n):
        s0_fz[b] = s0 / f_z[b]
    fs = np.empty((2, n))
    c_mid = np.empty(n)
    s1_mid = np.empty(n)
    _spring_force(u, s[0], s[1], k_b, ei, ej, ec, rd, fs)
    for _ in range(steps):
        for b in range(n):
            # (running-in) μ_S(d), μ_C(d) frozen over the step at the start-of-step distance
            w = _exp_neg(dist[b] * inv_dc)
            muc = mu_c - (mu_c - mu_c0) * w
            dmub = (mu_s - (mu_s - mu_s0) * w) - muc
            vx = v[0, b]
            vy = v[1, b]
            q = vx * vx + vy * vy
            x = q * inv_vs2
            c = s0_fz[b] * math.sqrt(q) / (muc + dmub * _exp_neg(x))
            s1b = s1 * _exp_neg(q * inv_vd2)
            kz = s0 - s1b * c
            kv = s1b + s2
            fx = kz * z[0, b] + kv * vx
            fy = kz * z[1, b] + kv * vy
            impulse[0, b] += hh * fx
            impulse[1, b] += hh * fy
            vx += h2m * (fs[0, b] - fx)
            vy += h2m * (fs[1, b] - fy)
            v[0, b] = vx
            v[1, b] = vy
            q = vx * vx + vy * vy
            x = q * inv_vs2
            c = s0_fz[b] * math.sqrt(q) / (muc + dmub * _exp_neg(x))
            dist[b] += h * math.sqrt(q)
            ch = c * h
            a = _exp_neg(ch)
            # (1 - e^-ch) / c, by its series where the quotient would cancel
            phi = h * (1.0 - 0.5 * ch + ch * ch * (1.0 / 6.0)) if ch < 1e-3 else (
                (1.0 - a) / max(c, 1e-300))
            c_mid[b] = c
            s1_mid[b] = s1 * _exp_neg(q * inv_vd2)
            u[0, b] += h * vx
            u[1, b] += h * vy
            z[0, b] = a * z[0, b] + phi * vx
            z[1, b] = a * z[1, b] + phi * vy
        s[0] += h * s_dot[0]
        s[1] += h * s_dot[1]
        _spring_force(u, s[0], s[1], k_b, ei, ej, ec, rd, fs)
        _closing_kick(v, z, fs, c_mid, s1_mid, s0, s2, h2m, hh, impulse)


#: Newton iterations of the local implicit kicks (:func:`_local_kick`): the loop stops when
#: the largest Newton update of the patch is below ``LOCAL_NEWTON_TOLERANCE`` of the speed
#: (+ 1e-3 v_s), after at most ``LOCAL_NEWTON_MAX_ITERATIONS`` updates. Newton converges
#: quadratically, so the root after an update of 1e-4 is good to ~1e-8 or better: measured,
#: the kernel equals the bisection reference to 5e-12 on a 10 ms fast drag at 1e-4, 1e-6 and
#: 1e-10 alike (2.0, 2.1 and 3.0 updates per kick). Session 5b ran a fixed 3. Passed as
#: arguments (a global would be frozen into numba's cache).
LOCAL_NEWTON_TOLERANCE = 1e-3
LOCAL_NEWTON_MAX_ITERATIONS = 8
#: ``refine_unloaded``: beams with f_z <= this fraction of the largest load get their linear
#: kick iterated (:func:`_local_kick_linear` ``refine``). The fingertip's four corner beams
#: sit at the load floor (1e-9 of the peak: the Fig. 3.4 polynomial is clipped at 0 there);
#: the next-lightest beams carry 1e-3 of it.
UNLOADED_LOAD_FRACTION = 1e-6


@_njit
def _local_kick(bv: FloatArray, z: FloatArray, rho: FloatArray, a_m: float, beta: float,
                s0_fz: FloatArray, muc: FloatArray, dmu: FloatArray, inv_vs2: float,
                v: FloatArray, c_out: FloatArray, tol: float, v_floor: float,
                max_iterations: int) -> int:
    """Solve A v_i - β c_i(|v_i|) z_i = b_i for every beam (one implicit kick); iterations.

    c(ρ) = σ0 ρ / (f_z g(ρ)), g(ρ) = μ_C + (μ_S - μ_C) e^{-(ρ/v_s)^2} (α = 2). For a given
    speed ρ = |v| the equation is linear, v = w(ρ) / A with w = b + β c(ρ) z, so it reduces
    to the scalar φ(ρ) = A ρ - |w(ρ)| = 0, solved by Newton from ``rho`` (the caller's
    predictor; overwritten with the root). φ(0) = -|b| <= 0 and φ' >= A - β κ_max > 0 under
    the step cap of :func:`implicit_step_cap`: one root. The Newton loop writes ``rho`` only
    and stops when max_i |Δρ_i| / (ρ_i + ``v_floor``) <= ``tol`` over the whole patch (the
    beam loop stays innermost and branch-free: LLVM vectorises it); then v = w(ρ)/A and
    ``c_out`` = c(ρ), the rate the drift freezes. ``bv``, ``z``, ``v`` are (2, N) rows.
    Returns the number of Newton updates.
    """
    n = rho.shape[0]
    done = 0
    for _ in range(max_iterations):
        worst = 0.0
        for b in range(n):
            r = rho[b]
            e = _exp_neg(r * r * inv_vs2)
            g = muc[b] + dmu[b] * e
            ig = 1.0 / g
            c = s0_fz[b] * r * ig
            # dc/dρ = σ0/f_z (g - ρ g') / g^2, g' = -2 ρ/v_s^2 (μ_S - μ_C) e^{-(ρ/v_s)^2}
            dc = s0_fz[b] * (g + 2.0 * r * r * inv_vs2 * dmu[b] * e) * ig * ig
            zx = z[0, b]
            zy = z[1, b]
            wx = bv[0, b] + beta * c * zx
            wy = bv[1, b] + beta * c * zy
            wn = math.sqrt(wx * wx + wy * wy)
            # Newton step -φ/φ' with φ' = A - β dc (w·z)/|w|, both scaled by |w| (one
            # division), φ' floored at 0.05 A; |w| = 0: the step to ρ = 0
            den = max(a_m * wn - beta * dc * (wx * zx + wy * zy), 0.05 * a_m * wn)
            rn = max(r - (a_m * r - wn) * wn / den, 0.0) if den > 0.0 else 0.0
            rho[b] = rn
            # scratch: > 0 where the update exceeds the tolerance
            c_out[b] = abs(rn - r) - tol * (rn + v_floor)
        # the stop test in its own loop: a max-reduction inside the Newton loop stopped its
        # vectorisation (measured 3.5x slower per iteration)
        for b in range(n):
            worst = max(worst, c_out[b])
        done += 1
        if worst <= 0.0:
            break
    inv_a = 1.0 / a_m
    for b in range(n):
        r = rho[b]
        c = s0_fz[b] * r / (muc[b] + dmu[b] * _exp_neg(r * r * inv_vs2))
        c_out[b] = c
        v[0, b] = (bv[0, b] + beta * c * z[0, b]) * inv_a
        v[1, b] = (bv[1, b] + beta * c * z[1, b]) * inv_a
    return done


@_njit
def _local_kick_linear(bv: FloatArray, z: FloatArray, rho: FloatArray, a_m: float,
                       beta: float, s0_fz: FloatArray, muc: FloatArray, dmu: FloatArray,
                       inv_vs2: float, v: FloatArray, c_out: FloatArray,
                       inv_a_bound: float, inv_mu_s: float) -> int:
    """The implicit kick by one Newton update from the predictor ``rho`` (linearly implicit).

    One update of :func:`_local_kick`'s Newton iteration, with the rate of the kick's
    velocity and of the drift linearised at the predictor, c(ρ1) ≈ c(ρ0) + c'(ρ0) (ρ1 - ρ0),
    floored at σ0 ρ1 / (f_z μ_S,max) (``inv_mu_s`` = 1 / μ_S,max; then the drift keeps
    |z| within the bristle's reach like the exact flow). The kick's error is that of one
    Newton step, O((ρ0 - ρ*)^2), with ρ0 the linear extrapolation of the tip speed (error
    O(h^2 v̈)). The update is clipped to [0, ρ_max], ρ_max = (|b_x| + |b_y|)
    ``inv_a_bound``, ``inv_a_bound`` = 1 / (A - β μ_S/μ_C) (a bound of the root:
    A ρ* = |w(ρ*)| <= |b| + β ρ* μ_S/μ_C for |z| within its reach); without the clip the
    single update went NaN at step factor 0.3. One exponential and two divisions per beam,
    no stop test (no reduction), no final evaluation. Returns 1.

    """
    n = rho.shape[0]
    for b in range(n):
        # _local_kick's Newton update, written out again on purpose: shared through an inlined
        # helper (session 7) the fastmath code changed and the cached run's transient went
        # 5.97 -> 5.77 N; the figures' orbit depends on such bits (docs "Session 7")
        r = rho[b]
        e = _exp_neg(r * r * inv_vs2)
        g = muc[b] + dmu[b] * e
        ig = 1.0 / g
        c = s0_fz[b] * r * ig
        dc = s0_fz[b] * (g + 2.0 * r * r * inv_vs2 * dmu[b] * e) * ig * ig
        zx = z[0, b]
        zy = z[1, b]
        bx = bv[0, b]
        by = bv[1, b]
        wx = bx + beta * c * zx
        wy = by + beta * c * zy
        wn = math.sqrt(wx * wx + wy * wy)
        den = max(a_m * wn - beta * dc * (wx * zx + wy * zy), 0.05 * a_m * wn)
        rn = r - (a_m * r - wn) * wn / den if den > 0.0 else 0.0
        rn = min(max(rn, 0.0), (abs(bx) + abs(by)) * inv_a_bound)
        rho[b] = rn
        # floored at σ0 ρ1 / (f_z μ_S,max) <= c(ρ1) (g <= μ_S): the drift then keeps
        # |z| within μ_S,max f_z / σ0 like the exact flow
        c_out[b] = max(c + dc * (rn - r), s0_fz[b] * rn * inv_mu_s)
    inv_a = 1.0 / a_m
    for b in range(n):
        c = c_out[b]
        v[0, b] = (bv[0, b] + beta * c * z[0, b]) * inv_a
        v[1, b] = (bv[1, b] + beta * c * z[1, b]) * inv_a
    return 1


@_njit
def _slaved_kicks(slaved: IntArray, bv: FloatArray, rho: FloatArray, a_slaved: float,
                  s0_fz: FloatArray, muc: FloatArray, dmu: FloatArray, inv_vs2: float,
                  v: FloatArray, c_out: FloatArray) -> None:
    """The kicks of the beams ``slaved`` with their bristle slaved to the speed (session 6b).

    Overwrites what :func:`_local_kick_linear` wrote for them. A near-unloaded beam (f_z at
    the load floor, :data:`UNLOADED_LOAD_FRACTION`) has the bristle rate c = σ0 ρ / (f_z g)
    ~1e14 1/s at the tip speeds of the run, so c h ~ 1e9: over a step the bristle sits on
    its sliding value z = v / c (σ0 z = f_z g v̂, (3.7a) at ż = 0) and σ1 ż = 0. Then the
    kick A v - β c(|v|) z = b, with z = v_0 / c(|v_0|) along v, is A v - β v = b:
    v = b / (A - β) = b / (m + h σ2 / 2) (``a_slaved`` = A - β), linear and exact in that
    limit; the rate returned for the drift is the exact c(|v|). The single Newton update
    of the linear kick is not damped on such a beam: measured, at step factor 0.4 a corner
    beam of f_z = 3.3e-9 N went from 0.37 to 10 m/s in two steps and the run went NaN.
    """
    inv_a = 1.0 / a_slaved
    for k in range(slaved.shape[0]):
        b = slaved[k]
        vx = bv[0, b] * inv_a
        vy = bv[1, b] * inv_a
        r = math.sqrt(vx * vx + vy * vy)
        rho[b] = r
        c_out[b] = s0_fz[b] * r / (muc[b] + dmu[b] * _exp_neg(r * r * inv_vs2))
        v[0, b] = vx
        v[1, b] = vy


@_njit
def _spring_force_signed(u: FloatArray, s_x: float, s_y: float, k_b: float, ei: IntArray,
                         ej: IntArray, ec: FloatArray, es: FloatArray, rd: FloatArray,
                         out: FloatArray) -> None:
    """-k_b (u - s) - K u like :func:`_spring_force`, with a y sign per edge (mirror ghosts).

    Edge e couples beam a = ei[e] to beam b = ej[e] or, for es[e] = -1, to b's mirror image
    R u_b (R = diag(1, -1)): d = u_a - R u_b, f = C d, F_a -= f, F_b += R f
    (:mod:`shoe_contact.core.lugre_mirror`). es = 1 everywhere is the ordinary network.
    """
    n = u.shape[1]
    for b in range(n):
        ux = u[0, b]
        uy = u[1, b]
        out[0, b] = -k_b * (ux - s_x) - (rd[0, b] * ux + rd[1, b] * uy)
        out[1, b] = -k_b * (uy - s_y) - (rd[1, b] * ux + rd[2, b] * uy)
    for e in range(ei.shape[0]):
        a = ei[e]
        b = ej[e]
        sg = es[e]
        dx = u[0, a] - u[0, b]
        dy = u[1, a] - sg * u[1, b]
        fx = ec[0, e] * dx + ec[1, e] * dy
        fy = ec[1, e] * dx + ec[2, e] * dy
        out[0, a] -= fx
        out[1, a] -= fy
        out[0, b] += fx
        out[1, b] += sg * fy


@_njit
def _spring_forces(u: FloatArray, s_x: float, s_y: float, k_b: float, ei: IntArray,
                   ej: IntArray, ec: FloatArray, es: FloatArray, rd: FloatArray,
                   out: FloatArray, signed: bool) -> None:
    """:func:`_spring_force_signed` if ``signed``, else :func:`_spring_force` (es all 1)."""
    if signed:
        _spring_force_signed(u, s_x, s_y, k_b, ei, ej, ec, es, rd, out)
    else:
        _spring_force(u, s_x, s_y, k_b, ei, ej, ec, rd, out)


@_njit_inline
def _running_in_mu(wrun: FloatArray, mu_s: float, mu_c: float, mu_s0: float, mu_c0: float,
                   muc: FloatArray, dmu: FloatArray) -> None:
    """(running-in) μ_C(d) and μ_S(d) - μ_C(d) of every beam into ``muc``, ``dmu``.

    Frozen over the step at the start-of-step distance, weight ``wrun`` = e^{-d/d_c}
    (constant friction: μ_S0 = μ_S and μ_C0 = μ_C).
    """
    for b in range(wrun.shape[0]):
        w = wrun[b]
        mc = mu_c - (mu_c - mu_c0) * w
        muc[b] = mc
        dmu[b] = (mu_s - (mu_s - mu_s0) * w) - mc


@_njit_inline
def _implicit_drift(u: FloatArray, v: FloatArray, z: FloatArray, s: FloatArray,
                    s_dot: FloatArray, h: float, hdc: float, rho: FloatArray,
                    cst: FloatArray, dist: FloatArray, wrun: FloatArray, k_b: float,
                    ei: IntArray, ej: IntArray, ec: FloatArray, es: FloatArray,
                    rd: FloatArray, fs: FloatArray, signed: bool) -> None:
    """The drift of the implicit kernels, in place, and the spring force at its end.

    Slid distance d += h ρ and the running-in weight times e^{-h ρ / d_c} (3-term series),
    u' = u + h v*, z' exact for the kick's rate c(|v*|) frozen, s' = s + h ṡ, then F_s(u').
    """
    n = rho.shape[0]
    for b in range(n):
        sp_ = rho[b]
        dist[b] += h * sp_
        x = hdc * sp_
        wrun[b] *= 1.0 - x * (1.0 - x * (0.5 - x * (1.0 / 6.0)))
    for b in range(n):
        c = cst[b]
        vx = v[0, b]
        vy = v[1, b]
        ch = c * h
        a = _exp_neg(ch)
        phi = h * (1.0 - 0.5 * ch + ch * ch * (1.0 / 6.0)) if ch < 1e-3 else (
            (1.0 - a) / max(c, 1e-300))
        u[0, b] += h * vx
        u[1, b] += h * vy
        z[0, b] = a * z[0, b] + phi * vx
        z[1, b] = a * z[1, b] + phi * vy
    s[0] += h * s_dot[0]
    s[1] += h * s_dot[1]
    _spring_forces(u, s[0], s[1], k_b, ei, ej, ec, es, rd, fs, signed)


@_njit
def _advance_kernel_implicit(u: FloatArray, v: FloatArray, z: FloatArray, s: FloatArray,
                             s_dot: FloatArray, h: float, steps: int, ei: IntArray,
                             ej: IntArray, ec: FloatArray, es: FloatArray, rd: FloatArray,
                             f_z: FloatArray, params: FloatArray, impulse: FloatArray,
                             dist: FloatArray, run_in: FloatArray, tol: float,
                             max_iterations: int, pv: FloatArray,
                             refine: IntArray) -> int:
    """``steps`` steps of the locally implicit friction kicks, in place; Newton updates.

    :class:`VerletLugreNetwork` with ``implicit_friction=True``. u, v, z, impulse (2, N)
    rows, edges as :func:`_spring_force_signed`, ``params`` as :func:`_advance_kernel`,
    ``run_in`` = [μ_S0, μ_C0, 1/d_c] ([μ_S, μ_C, 0]: constant; ``dist`` then only
    accumulates), ``tol`` / ``max_iterations`` of the Newton loop (:func:`_local_kick`),
    ``pv`` (2, N) the v* of the previous step (predictor; updated, carried over calls).
    Returns the total Newton updates of the 2 ``steps`` kicks.

    Per step: implicit half kick (spring force and bristle z at the start), drift
    u' = u + h v*, z' exact for c(|v*|) frozen, s' = s + h ṡ; spring force at u'; implicit
    half kick at (F_s(u'), z'). Friction impulse h/2 (f_f(v*, z) + f_f(v', z')), the momentum
    the two kicks exchange. The running-in weight e^{-d/d_c} is carried per beam and
    multiplied by e^{-h ρ / d_c} every step (a 3-term series: h ρ / d_c < 1e-3 here, error
    < 1e-13 of the weight) instead of one exponential of d per beam and step. The drift
    freezes the rate c(ρ*) the kick returns (ρ* = |v*| to the Newton tolerance). Newton
    predictors (linear extrapolation: the two half kicks of a step change v by about the
    same): the first kick starts from |2 v' - v*| of the previous step, the second from
    |2 v* - v|.
    """
    m, k_b, s0, s1, s2 = params[0], params[1], params[2], params[3], params[4]
    mu_s, mu_c, v_s = params[5], params[6], params[7]
    mu_s0, mu_c0, inv_dc = run_in[0], run_in[1], run_in[2]
    n = f_z.shape[0]
    hh = 0.5 * h
    a_m = m + hh * (s1 + s2)  # A = m + h/2 (σ1 + σ2)
    beta = hh * s1  # β = h/2 σ1
    # 1 / (A - β max μ_S/μ_C): the bound of the kick's root (:func:`_local_kick_linear`)
    inv_a_bound = 1.0 / max(a_m - beta * max(mu_s / mu_c, mu_s0 / mu_c0), 1e-3 * a_m)
    inv_mu_s = 1.0 / max(mu_s, mu_s0)
    inv_vs2 = 1.0 / (v_s * v_s)
    v_floor = 1e-3 * v_s  # speed below which the Newton stop counts |Δρ| absolutely
    hdc = h * inv_dc
    s0_fz = np.empty(n)
    wrun = np.empty(n)
    for b in range(n):
        s0_fz[b] = s0 / f_z[b]
        wrun[b] = math.exp(-dist[b] * inv_dc)
    fs = np.empty((2, n))
    bv = np.empty((2, n))
    vn = np.empty((2, n))
    rho = np.empty(n)
    rp = np.empty(n)  # predictor of the second kick
    cst = np.empty(n)
    muc = np.empty(n)
    dmu = np.empty(n)
    updates = 0
    # no mirror ghost edge: the unsigned spring loop (15 % cheaper; the same bits, the
    # sign 1.0 multiplies exactly)
    signed = False
    for e in range(es.shape[0]):
        if es[e] != 1.0:
            signed = True
    _spring_forces(u, s[0], s[1], k_b, ei, ej, ec, es, rd, fs, signed)
    for _ in range(steps):
        _running_in_mu(wrun, mu_s, mu_c, mu_s0, mu_c0, muc, dmu)
        for b in range(n):
            bv[0, b] = m * v[0, b] + hh * (fs[0, b] - s0 * z[0, b])
            bv[1, b] = m * v[1, b] + hh * (fs[1, b] - s0 * z[1, b])
            px = v[0, b] + (v[0, b] - pv[0, b])
            py = v[1, b] + (v[1, b] - pv[1, b])
            rho[b] = math.sqrt(px * px + py * py)
        if max_iterations == 1:
            updates += _local_kick_linear(bv, z, rho, a_m, beta, s0_fz, muc, dmu, inv_vs2, vn,
                                          cst, inv_a_bound, inv_mu_s)
            if refine.shape[0] > 0:
                _slaved_kicks(refine, bv, rho, a_m - beta, s0_fz, muc, dmu, inv_vs2, vn,
                              cst)
        else:
            updates += _local_kick(bv, z, rho, a_m, beta, s0_fz, muc, dmu, inv_vs2, vn, cst,
                                   tol, v_floor, max_iterations)
        for b in range(n):
            vx = vn[0, b]
            vy = vn[1, b]
            # friction of this kick, f_f(v*, z) = F_s - 2 m (v* - v) / h: its impulse h/2 f_f
            impulse[0, b] += hh * fs[0, b] - m * (vx - v[0, b])
            impulse[1, b] += hh * fs[1, b] - m * (vy - v[1, b])
            px = 2.0 * vx - v[0, b]
            py = 2.0 * vy - v[1, b]
            rp[b] = math.sqrt(px * px + py * py)
            v[0, b] = vx
            v[1, b] = vy
            pv[0, b] = vx
            pv[1, b] = vy
        _implicit_drift(u, v, z, s, s_dot, h, hdc, rho, cst, dist, wrun, k_b, ei, ej, ec, es,
                        rd, fs, signed)
        for b in range(n):
            bv[0, b] = m * v[0, b] + hh * (fs[0, b] - s0 * z[0, b])
            bv[1, b] = m * v[1, b] + hh * (fs[1, b] - s0 * z[1, b])
            rho[b] = rp[b]
        if max_iterations == 1:
            updates += _local_kick_linear(bv, z, rho, a_m, beta, s0_fz, muc, dmu, inv_vs2, vn,
                                          cst, inv_a_bound, inv_mu_s)
            if refine.shape[0] > 0:
                _slaved_kicks(refine, bv, rho, a_m - beta, s0_fz, muc, dmu, inv_vs2, vn,
                              cst)
        else:
            updates += _local_kick(bv, z, rho, a_m, beta, s0_fz, muc, dmu, inv_vs2, vn, cst,
                                   tol, v_floor, max_iterations)
        for b in range(n):
            impulse[0, b] += hh * fs[0, b] - m * (vn[0, b] - v[0, b])
            impulse[1, b] += hh * fs[1, b] - m * (vn[1, b] - v[1, b])
            v[0, b] = vn[0, b]
            v[1, b] = vn[1, b]
    return updates


@_njit
def _advance_kernel_implicit_adaptive(u: FloatArray, v: FloatArray, z: FloatArray,
                                      s: FloatArray, s_dot: FloatArray, duration: float,
                                      ctl: FloatArray, pv: FloatArray, ei: IntArray,
                                      ej: IntArray, ec: FloatArray, es: FloatArray,
                                      rd: FloatArray, f_z: FloatArray, params: FloatArray,
                                      impulse: FloatArray, dist: FloatArray,
                                      run_in: FloatArray, tol: float,
                                      max_iterations: int, stats: FloatArray,
                                      h_linear: float, refine: IntArray) -> int:
    """:func:`_advance_kernel_implicit` with a step-size controller; returns the step count.

    The same step (kick, drift, kick) at a step h_n chosen per step. ``ctl`` = [h_next,
    h_prev, h_lo, h_hi, η v_ref] (h_next, h_prev updated in place, carried over calls), ``pv``
    (2, N) the previous step's v* (the predictor, carried over calls), ``stats`` += [steps,
    Newton updates, Σ h^2 ... unused 0]. Integrates exactly ``duration`` (the last step is
    shortened; a remainder below 2 h is split in two equal steps). Kick per step (session
    6b): a step h <= ``h_linear`` takes the linearly implicit kicks
    (:func:`_local_kick_linear`), a larger one the kicks iterated to the stop test
    (``tol``, ``max_iterations``); ``h_linear`` = 0: always iterated (the session-6 option),
    half :func:`implicit_step_cap`: the linear kick wherever it is admitted.

    Error indicator (free: it reuses the Newton predictors): the first kick's predictor
    v + (h_n / h_{n-1}) (v - v*_{n-1}) and the second's 2 v* - v extrapolate the velocity
    linearly; e_n = max_i max(|v*_i - p1_i|, |v'_i - p2_i|) is the second difference of the
    velocity over the half kicks, O(h^2 v̈) in smooth motion and large where the velocity
    turns within a step (the slip avalanche, the stiff relaxation of the creeping tips).
    Controller (elementary, no rejection; the onset of an avalanche grows over many steps):
    h_{n+1} = clip(h_n min(1.2, 0.9 sqrt(η v_ref / e_n)), h_lo, h_hi).
    """
    m, k_b, s0, s1, s2 = params[0], params[1], params[2], params[3], params[4]
    mu_s, mu_c, v_s = params[5], params[6], params[7]
    mu_s0, mu_c0, inv_dc = run_in[0], run_in[1], run_in[2]
    n = f_z.shape[0]
    h_next, h_prev, h_lo, h_hi, tol_v = ctl[0], ctl[1], ctl[2], ctl[3], ctl[4]
    inv_vs2 = 1.0 / (v_s * v_s)
    v_floor = 1e-3 * v_s
    inv_mu_s = 1.0 / max(mu_s, mu_s0)
    s0_fz = np.empty(n)
    wrun = np.empty(n)
    for b in range(n):
        s0_fz[b] = s0 / f_z[b]
        wrun[b] = math.exp(-dist[b] * inv_dc)
    fs = np.empty((2, n))
    bv = np.empty((2, n))
    vn = np.empty((2, n))
    pr = np.empty((2, n))  # the predictor of the current kick
    rho = np.empty(n)
    cst = np.empty(n)
    muc = np.empty(n)
    dmu = np.empty(n)
    updates = 0
    steps = 0
    left = duration
    signed = False  # as in :func:`_advance_kernel_implicit`
    for e in range(es.shape[0]):
        if es[e] != 1.0:
            signed = True
    _spring_forces(u, s[0], s[1], k_b, ei, ej, ec, es, rd, fs, signed)
    while left > 0.0:
        h = min(h_next, left)
        if left - h < 1e-9 * h:
            h = left
        elif left < 2.0 * h:
            h = 0.5 * left
        hh = 0.5 * h
        a_m = m + hh * (s1 + s2)  # A = m + h/2 (σ1 + σ2)
        beta = hh * s1  # β = h/2 σ1
        inv_a_bound = 1.0 / max(a_m - beta * max(mu_s / mu_c, mu_s0 / mu_c0), 1e-3 * a_m)
        hdc = h * inv_dc
        ratio = h / h_prev
        _running_in_mu(wrun, mu_s, mu_c, mu_s0, mu_c0, muc, dmu)
        for b in range(n):
            bv[0, b] = m * v[0, b] + hh * (fs[0, b] - s0 * z[0, b])
            bv[1, b] = m * v[1, b] + hh * (fs[1, b] - s0 * z[1, b])
            px = v[0, b] + ratio * (v[0, b] - pv[0, b])
            py = v[1, b] + ratio * (v[1, b] - pv[1, b])
            pr[0, b] = px
            pr[1, b] = py
            rho[b] = math.sqrt(px * px + py * py)
        if h <= h_linear:
            updates += _local_kick_linear(bv, z, rho, a_m, beta, s0_fz, muc, dmu, inv_vs2, vn,
                                          cst, inv_a_bound, inv_mu_s)
            if refine.shape[0] > 0:
                _slaved_kicks(refine, bv, rho, a_m - beta, s0_fz, muc, dmu, inv_vs2, vn,
                              cst)
        else:
            updates += _local_kick(bv, z, rho, a_m, beta, s0_fz, muc, dmu, inv_vs2, vn, cst,
                                   tol, v_floor, max_iterations)
        err = 0.0
        for b in range(n):
            err = max(err, abs(vn[0, b] - pr[0, b]) + abs(vn[1, b] - pr[1, b]))
        for b in range(n):
            vx = vn[0, b]
            vy = vn[1, b]
            impulse[0, b] += hh * fs[0, b] - m * (vx - v[0, b])
            impulse[1, b] += hh * fs[1, b] - m * (vy - v[1, b])
            px = 2.0 * vx - v[0, b]
            py = 2.0 * vy - v[1, b]
            pr[0, b] = px
            pr[1, b] = py
            v[0, b] = vx
            v[1, b] = vy
            pv[0, b] = vx
            pv[1, b] = vy
        _implicit_drift(u, v, z, s, s_dot, h, hdc, rho, cst, dist, wrun, k_b, ei, ej, ec, es,
                        rd, fs, signed)
        for b in range(n):
            bv[0, b] = m * v[0, b] + hh * (fs[0, b] - s0 * z[0, b])
            bv[1, b] = m * v[1, b] + hh * (fs[1, b] - s0 * z[1, b])
            px = pr[0, b]
            py = pr[1, b]
            rho[b] = math.sqrt(px * px + py * py)
        if h <= h_linear:
            updates += _local_kick_linear(bv, z, rho, a_m, beta, s0_fz, muc, dmu, inv_vs2, vn,
                                          cst, inv_a_bound, inv_mu_s)
            if refine.shape[0] > 0:
                _slaved_kicks(refine, bv, rho, a_m - beta, s0_fz, muc, dmu, inv_vs2, vn,
                              cst)
        else:
            updates += _local_kick(bv, z, rho, a_m, beta, s0_fz, muc, dmu, inv_vs2, vn, cst,
                                   tol, v_floor, max_iterations)
        for b in range(n):
            err = max(err, abs(vn[0, b] - pr[0, b]) + abs(vn[1, b] - pr[1, b]))
        for b in range(n):
            impulse[0, b] += hh * fs[0, b] - m * (vn[0, b] - v[0, b])
            impulse[1, b] += hh * fs[1, b] - m * (vn[1, b] - v[1, b])
            v[0, b] = vn[0, b]
            v[1, b] = vn[1, b]
        left -= h
        steps += 1
        if h >= 0.5 * h_next:  # a shortened last step does not steer the controller
            grow = min(1.2, 0.9 * math.sqrt(tol_v / max(err, 1e-300)))
            h_next = min(max(h * grow, h_lo), h_hi)
        h_prev = h
    ctl[0] = h_next
    ctl[1] = h_prev
    stats[0] += steps
    stats[1] += updates
    return steps


@dataclass(frozen=True)
class RunningIn:
    """Friction coefficients that rise (or fall) with the sliding distance: running-in.

    Seed ch. 3.4.2 (last two paragraphs): the measured stick-slip amplitude grows from 6.5 N
    at ~5 s to 8 N at ~17 s and the mean friction rises slowly, which the seed's model with
    constant coefficients "cannot capture"; the seed proposes sliding-distance dependent
    Stribeck parameters. Here every beam i carries its sliding distance
    d_i = ∫ |u̇_i| dt (the LuGre relative tip speed of (3.7a)) and

        μ_k(d_i) = μ_k∞ - (μ_k∞ - μ_k0) e^{-d_i / d_c},  k = S, C,

    with μ_S∞, μ_C∞ the network's ``LugreParams.mu_s``, ``mu_c`` (Table 3.1) and the Stribeck
    curve (3.8) g = μ_C(d) + (μ_S(d) - μ_C(d)) e^{-(v / v_s)^α}. The exponential approach to
    a steady friction over a characteristic sliding distance is the usual running-in curve
    (Blau, "On the nature of running-in", Tribol. Int. 38 (2005) 1007-1012). Both
    coefficients share the weight e^{-d/d_c}, so μ_C(d) <= μ_S(d) for every d. With
    ``RunningIn.proportional`` both start at the same fraction λ0 of their final value: the
    friction of an adhesive rubber contact is proportional to its real contact area, which
    grows while the surface runs in (the static and kinetic levels scale together).
    """

    mu_s0: float  # μ_S at d = 0
    mu_c0: float  # μ_C at d = 0
    distance: float  # [m] d_c, the sliding distance over which 63 % of the change is done

    @classmethod
    def proportional(cls, params: LugreParams, ratio: float, distance: float) -> RunningIn:
        """μ_S0 = λ0 μ_S∞ and μ_C0 = λ0 μ_C∞ (``ratio`` = λ0)."""
        return cls(ratio * params.mu_s, ratio * params.mu_c, distance)

    def validate(self) -> str | None:
        """Return an error message, or None when valid."""
        vals = (self.mu_s0, self.mu_c0, self.distance)
        if not all(np.isfinite(x) and x > 0.0 for x in vals):
            return f"running-in mu_s0, mu_c0 and distance must be > 0, got {vals}"
        if self.mu_c0 > self.mu_s0:
            return f"running-in needs mu_c0 <= mu_s0, got {self.mu_c0} > {self.mu_s0}"
        return None

    def coefficients(self, distance: FloatArray,
                     params: LugreParams) -> tuple[FloatArray, FloatArray]:
        """(μ_S(d), μ_C(d)) per beam for the sliding distances ``distance`` [m]."""
        w = np.exp(-np.asarray(distance, dtype=float) / self.distance)
        mu_s: FloatArray = params.mu_s - (params.mu_s - self.mu_s0) * w
        mu_c: FloatArray = params.mu_c - (params.mu_c - self.mu_c0) * w
        return mu_s, mu_c


def _rate_and_damping(v: FloatArray, f_z: FloatArray, p: LugreParams, v_d: float,
                      mu_s: FloatArray | float | None = None,
                      mu_c: FloatArray | float | None = None,
                      ) -> tuple[FloatArray, FloatArray]:
    """Per-beam bristle rate c = σ0 |v| / (g f_z) and σ1(|v|) (numpy).

    ``mu_s``, ``mu_c``: per-beam coefficients (running-in); None: those of ``p``.
    """
    speed = np.hypot(v[:, 0], v[:, 1])
    ms = p.mu_s if mu_s is None else mu_s
    mc = p.mu_c if mu_c is None else mu_c
    g = mc + (ms - mc) * np.exp(-((speed / p.v_s) ** p.alpha))
    c = p.sigma0 * speed / (g * f_z)
    s1 = p.sigma1 * np.exp(-((speed / v_d) ** 2)) if v_d > 0.0 else np.full(speed.shape,
                                                                               p.sigma1)
    return c, s1


def advance_reference(u: FloatArray, v: FloatArray, z: FloatArray, s: FloatArray,
                      s_dot: FloatArray, h: float, steps: int, stiffness: sp.spmatrix,
                      f_z: FloatArray, p: LugreParams, v_d: float,
                      impulse: FloatArray, dist: FloatArray | None = None,
                      running_in: RunningIn | None = None) -> None:
    """The numpy formulation of :func:`_advance_kernel` (same steps, in place).

    Arrays are (N, 2) except s, s_dot (2,) and ``dist`` (N,), the sliding distances that
    ``running_in`` (None: constant μ_S, μ_C) reads and advances; K is applied as a sparse
    matrix.
    """
    if running_in is not None and dist is None:
        raise ModelParameterError("running_in needs the sliding distances dist")
    m = p.mass
    h2m = 0.5 * h / m
    k = sp.csr_matrix(stiffness)

    def spring(uu: FloatArray, ss: FloatArray) -> FloatArray:
        out: FloatArray = -p.k_b * (uu - ss[None, :]) - (k @ uu.ravel()).reshape(-1, 2)
        return out

    fs = spring(u, s)
    mu_s: FloatArray | None = None
    mu_c: FloatArray | None = None
    for _ in range(steps):
        if running_in is not None and dist is not None:
            mu_s, mu_c = running_in.coefficients(dist, p)
        c, s1 = _rate_and_damping(v, f_z, p, v_d, mu_s, mu_c)
        f_a = (p.sigma0 - s1 * c)[:, None] * z + (s1 + p.sigma2)[:, None] * v
        v += h2m * (fs - f_a)
        c, s1 = _rate_and_damping(v, f_z, p, v_d, mu_s, mu_c)
        if running_in is not None and dist is not None:
            dist += h * np.hypot(v[:, 0], v[:, 1])
        ch = c * h
        a = np.exp(-ch)
        phi = np.where(ch > 1e-9, (1.0 - a) / np.maximum(c, 1e-300), h * (1.0 - 0.5 * ch))
        u += h * v
        z *= a[:, None]
        z += phi[:, None] * v
        s += h * s_dot
        fs = spring(u, s)
        kz = (p.sigma0 - s1 * c)[:, None]
        kv = (s1 + p.sigma2)[:, None]
        v[:] = (v + h2m * (fs - kz * z)) / (1.0 + h2m * kv)
        impulse += 0.5 * h * (f_a + kz * z + kv * v)


def local_kick_gain(ratio: float, alpha: float = 2.0) -> float:
    """κ_max = max_ρ μ_S (g - ρ g') / g^2 for g = μ_C + (μ_S - μ_C) e^{-(ρ/v_s)^α}.

    Depends on ``ratio`` = μ_S / μ_C only (scale-free in μ and v_s). It bounds the speed
    derivative of the bristle term c(ρ) |z| for |z| <= μ_S f_z / σ0: d(c |z|)/dρ <= κ_max.
    """
    x = np.linspace(0.0, 6.0, 6001)
    mu_c = 1.0 / ratio
    e = np.exp(-(x**alpha))
    g = mu_c + (1.0 - mu_c) * e
    dg = -alpha * x ** (alpha - 1.0) * (1.0 - mu_c) * e
    return float(np.max((g - x * dg) / g**2))


def implicit_step_cap(p: LugreParams, running_in: RunningIn | None) -> float:
    """Step cap of the local implicit kick (``implicit_friction``): m / (σ1 (κ_max - 1) - σ2).

    φ'(ρ) = A - β (ŵ·z) dc/dρ >= m + h/2 (σ1 + σ2) - h/2 σ1 κ_max (|z| <= μ_S f_z / σ0,
    :func:`local_kick_gain`): positive (one root) for h < 2 m / (σ1 (κ_max - 1) - σ2). The
    cap is half of that, so that φ' >= m / 2 and Newton converges in a few iterations; near
    the single-root bound the kick is ill-conditioned (the kernel and the reference part
    after a few hundred steps of fast sliding). κ_max uses the largest μ_S / μ_C the beam
    can have (the ratio is monotone in the running-in weight, so its extremes are the end
    points d = 0 and d = ∞).
    """
    ratios = [p.mu_s / p.mu_c]
    if running_in is not None:
        ratios.append(running_in.mu_s0 / running_in.mu_c0)
    kappa = max(local_kick_gain(r, p.alpha) for r in ratios)
    den = p.sigma1 * (kappa - 1.0) - p.sigma2
    return math.inf if den <= 0.0 else p.mass / den


def advance_reference_implicit(u: FloatArray, v: FloatArray, z: FloatArray, s: FloatArray,
                               s_dot: FloatArray, h: float, steps: int,
                               stiffness: sp.spmatrix, f_z: FloatArray, p: LugreParams,
                               impulse: FloatArray, dist: FloatArray,
                               run_in: FloatArray) -> None:
    """The numpy formulation of :func:`_advance_kernel_implicit` (same steps, in place).

    Arrays (N, 2) except s, s_dot (2,) and ``dist`` (N,); ``run_in`` = [μ_S0, μ_C0, 1/d_c]
    ([μ_S, μ_C, 0]: constant). The local kick A v - β c(|v|) z = b is solved per beam as a
    root of φ(ρ) = A ρ - |b + β c(ρ) z| by a safeguarded bisection-Newton iteration run to
    convergence (not the kernel's fixed count), on the bracket [0, ρ_hi] with φ(ρ_hi) > 0.
    """
    m = p.mass
    hh = 0.5 * h
    a_m = m + hh * (p.sigma1 + p.sigma2)
    beta = hh * p.sigma1
    k = sp.csr_matrix(stiffness)
    s0_fz = p.sigma0 / f_z

    def spring(uu: FloatArray, ss: FloatArray) -> FloatArray:
        out: FloatArray = -p.k_b * (uu - ss[None, :]) - (k @ uu.ravel()).reshape(-1, 2)
        return out

    def rate(rho: FloatArray, muc: FloatArray, dmu: FloatArray) -> FloatArray:
        out: FloatArray = s0_fz * rho / (muc + dmu * np.exp(-((rho / p.v_s) ** 2)))
        return out

    def kick(b: FloatArray, zz: FloatArray, muc: FloatArray, dmu: FloatArray) -> FloatArray:
        def phi(rho: FloatArray) -> FloatArray:
            w = b + beta * rate(rho, muc, dmu)[:, None] * zz
            out: FloatArray = a_m * rho - np.hypot(w[:, 0], w[:, 1])
            return out

        lo = np.zeros(b.shape[0])
        hi = np.hypot(b[:, 0], b[:, 1]) / a_m + 1e-12
        while np.any(phi(hi) <= 0.0):
            hi = np.where(phi(hi) <= 0.0, 2.0 * hi, hi)
        for _ in range(200):  # bisection: bracket [lo, hi], φ(lo) <= 0 < φ(hi)
            mid = 0.5 * (lo + hi)
            neg = phi(mid) <= 0.0
            lo = np.where(neg, mid, lo)
            hi = np.where(neg, hi, mid)
            if np.all(hi - lo <= 1e-15 * np.maximum(hi, 1e-300)):
                break
        rho = 0.5 * (lo + hi)
        out: FloatArray = (b + beta * rate(rho, muc, dmu)[:, None] * zz) / a_m
        return out

    fs = spring(u, s)
    for _ in range(steps):
        w = np.exp(-dist * run_in[2])
        muc = p.mu_c - (p.mu_c - run_in[1]) * w
        dmu = (p.mu_s - (p.mu_s - run_in[0]) * w) - muc
        v_new = kick(m * v + hh * (fs - p.sigma0 * z), z, muc, dmu)
        impulse += hh * fs - m * (v_new - v)
        v[:] = v_new
        speed = np.hypot(v[:, 0], v[:, 1])
        c = rate(speed, muc, dmu)
        dist += h * speed
        ch = c * h
        a = np.exp(-ch)
        ph = np.where(ch > 1e-9, (1.0 - a) / np.maximum(c, 1e-300), h * (1.0 - 0.5 * ch))
        u += h * v
        z *= a[:, None]
        z += ph[:, None] * v
        s += h * s_dot
        fs = spring(u, s)
        v_new = kick(m * v + hh * (fs - p.sigma0 * z), z, muc, dmu)
        impulse += hh * fs - m * (v_new - v)
        v[:] = v_new


def slaved_kicks_reference(b: FloatArray, a_slaved: float, f_z: FloatArray, sigma0: float,
                           mu_c: FloatArray, mu_s: FloatArray, v_s: float,
                           ) -> tuple[FloatArray, FloatArray]:
    """The numpy formulation of :func:`_slaved_kicks`: (v (N, 2), rate c (N,)).

    v = b / (A - β) (the kick with the bristle on its sliding value, σ1 ż = 0) and the
    bristle rate c = σ0 |v| / (f_z g(|v|)) of (3.7a), g of (3.8) with α = 2; ``b`` (N, 2)
    the kick's right-hand side m v + h/2 (F_s - σ0 z), ``mu_c``, ``mu_s`` per beam.
    """
    v: FloatArray = np.asarray(b, dtype=float) / a_slaved
    speed = np.hypot(v[:, 0], v[:, 1])
    g = mu_c + (mu_s - mu_c) * np.exp(-((speed / v_s) ** 2))
    c: FloatArray = sigma0 * speed / (f_z * g)
    return v, c


def max_spring_eigenvalue(stiffness: sp.spmatrix) -> float:
    """λ_max of the (symmetric, positive semidefinite) spring operator K."""
    k = sp.csr_matrix(stiffness)
    if k.shape[0] == 0 or k.nnz == 0:
        return 0.0
    if k.shape[0] <= 800:
        return float(np.linalg.eigvalsh(k.toarray())[-1])
    return float(spla.eigsh(k, k=1, which="LA", return_eigenvectors=False)[0])


class VerletLugreNetwork:
    """Algorithm 2 with the second-order explicit scheme of this module.

    ``implicit_friction=True``: the locally implicit friction kicks (module docstring,
    "Locally implicit friction") and their step chooser.

    Exposes the attributes of :class:`shoe_contact.core.lugre.LugreNetwork` that the
    fingertip run and the estimator read (u, v, z, s, time, friction, friction_prev,
    impulse, f_z, p, n, K, advance, take_impulse, slipping, total_friction, deformation).
    """

    def __init__(
        self,
        stiffness: sp.spmatrix,
        params: LugreParams,
        f_z: FloatArray,
        step_factor: float = 0.75,
        sigma1_decay_velocity: float | None = None,
        compiled: bool = True,
        running_in: RunningIn | None = None,
        implicit_friction: bool = False,
        edges: tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray] | None = None,
        adaptive_tolerance: float | None = None,
        adaptive_step_range: tuple[float, float] = (0.095, 0.6),
        kick_updates: int | None = None,
        refine_unloaded: bool = False,
    ) -> None:
        """Create the network at rest.

        Args:
            stiffness: 2N x 2N spring operator built with ``params.k_e``.
            params: per-beam parameters.
            f_z: (N,) [N] normal load of every beam (> 0).
            step_factor: h = step_factor * 2 / ω_max, in (0, 0.95].
            sigma1_decay_velocity: v_d [m/s] of σ1(v) = σ1 exp(-(v/v_d)^2); None: constant σ1.
            compiled: numba kernel (True; α = 2 only, else the reference) or the numpy
                reference (False).
            running_in: μ_S, μ_C rising with each beam's sliding distance (:class:`RunningIn`,
                final values ``params.mu_s``, ``mu_c``); None (default): constant.
            implicit_friction: the locally implicit kicks (class docstring, "Locally
                implicit friction"); False (default): the kick-drift-kick scheme of the
                module docstring. Constant σ1 only (``sigma1_decay_velocity`` None).
            edges: the compiled kernel's spring edges (i, j, c (E, 3), r (N, 3), y sign
                (E,)) when they are not those of ``spring_edges(stiffness)``: the mirror
                half of :mod:`shoe_contact.core.lugre_mirror` (sign -1: the edge couples
                beam i to the mirror image of beam j). ``implicit_friction`` only; the
                numpy reference applies ``stiffness`` itself.
            adaptive_tolerance: η of the step-size controller of the implicit kicks
                (:func:`_advance_kernel_implicit_adaptive`: the step is chosen so that the
                second difference of the tip velocities stays near η v_s); None (default):
                the fixed step h_max. ``implicit_friction`` and ``compiled`` only.
            kick_updates: Newton updates of every implicit kick at most
                (``implicit_friction``): None, the default, iterates to the Newton stop test
                (:data:`LOCAL_NEWTON_TOLERANCE`, at most 8); 1: the linearly implicit kick
                (:func:`_local_kick_linear`: one update from the predictor; steps up
                to half :func:`implicit_step_cap`; with ``adaptive_tolerance`` the
                controller's steps above half the cap take the iterated kick).
            adaptive_step_range: (lo, hi) step factors of the controller's steps,
                h = factor * 2 / ω_max; hi at most 0.9 of the kick's single-root bound
                (2 :func:`implicit_step_cap`).
            refine_unloaded: with ``kick_updates=1``, iterate the kicks of the near-unloaded
                beams (f_z <= :data:`UNLOADED_LOAD_FRACTION` of the largest; session 6b):
                then the linear kicks are admitted up to the kick's cap and with
                ``adaptive_tolerance`` at every step. False (default): the session-6 kicks.

        Raises:
            ModelParameterError: invalid parameters, step factor or v_d.
        """
        err = params.validate()
        if err:
            raise ModelParameterError(err)
        if not 0.0 < step_factor <= 0.95:
            raise ModelParameterError(f"step_factor must be in (0, 0.95], got {step_factor}")
        v_d = 0.0 if sigma1_decay_velocity is None else float(sigma1_decay_velocity)
        if sigma1_decay_velocity is not None and not (np.isfinite(v_d) and v_d > 0.0):
            raise ModelParameterError(
                f"sigma1_decay_velocity must be > 0 m/s or None, got {sigma1_decay_velocity}")
        if running_in is not None:
            err = running_in.validate()
            if err:
                raise ModelParameterError(err)
        if implicit_friction and (sigma1_decay_velocity is not None or params.alpha != 2.0):
            raise ModelParameterError(
                "implicit_friction needs the constant sigma1 (sigma1_decay_velocity None) "
                f"and the Stribeck exponent alpha = 2 (Table 3.2), got alpha {params.alpha}")
        self.running_in = running_in
        self.implicit_friction = bool(implicit_friction)
        self.p = params
        self.K = sp.csr_matrix(stiffness)
        self.n = self.K.shape[0] // 2
        self.v_d = v_d
        #: the kernel covers α = 2 only (Table 3.2); other α run the numpy reference
        self.compiled = compiled and params.alpha == 2.0
        if edges is None:
            self._ei, self._ej, ec, rd = spring_edges(self.K)
            self._es = np.ones(self._ei.size)
        else:
            if not self.implicit_friction:
                raise ModelParameterError("explicit spring edges need implicit_friction")
            self._ei, self._ej, ec, rd, es = edges
            self._es = np.ascontiguousarray(es, dtype=float)
        self._ec = np.ascontiguousarray(ec.T)
        self._rd = np.ascontiguousarray(rd.T)
        #: Newton updates and local kicks of the compiled implicit kernel since construction
        self.newton_updates = 0
        self.kicks = 0
        #: [m] sliding distance d_i = ∫|u̇_i| dt of every beam (advanced with ``running_in`` only)
        self.distance = np.zeros(self.n)
        self._run_in = (np.zeros(3) if running_in is None else np.array(
            [running_in.mu_s0, running_in.mu_c0, 1.0 / running_in.distance]))
        self.f_z = np.zeros(self.n)
        #: beams whose linear kick is iterated (``refine_unloaded``; set by set_normal_load)
        self.refine_unloaded = bool(refine_unloaded)
        self._refine = np.zeros(0, dtype=np.int64)
        self.set_normal_load(f_z)
        # state rows x and y ((2, N), contiguous for the kernel); u, v, z are (N, 2) views
        self._u = np.zeros((2, self.n))
        self._v = np.zeros((2, self.n))
        self._z = np.zeros((2, self.n))
        self._impulse = np.zeros((2, self.n))
        self.s = np.zeros(2)
        self.time = 0.0
        self.friction = np.zeros((self.n, 2))
        self.friction_prev = np.zeros((self.n, 2))
        p = params
        self.lambda_max = max_spring_eigenvalue(self.K)
        self.omega_max = float(np.sqrt((p.k_b + p.sigma0 + self.lambda_max) / p.mass))
        if self.implicit_friction:
            self.h_max = min(2.0 * step_factor / self.omega_max,
                             implicit_step_cap(p, running_in))
        else:
            self.h_max = min(2.0 * step_factor / self.omega_max,
                             p.mass / (p.sigma1 + p.sigma2))
        self._params = np.array([p.mass, p.k_b, p.sigma0, p.sigma1, p.sigma2, p.mu_s, p.mu_c,
                                 p.v_s, p.alpha, v_d])
        if kick_updates is None:
            kick_updates = LOCAL_NEWTON_MAX_ITERATIONS
        if not 1 <= int(kick_updates) <= 50:
            raise ModelParameterError(f"kick_updates must be in [1, 50], got {kick_updates}")
        self.kick_updates = int(kick_updates)
        self.adaptive_tolerance = adaptive_tolerance
        if (self.kick_updates == 1 and self.implicit_friction and not self.refine_unloaded
                and self.h_max > 0.5 * implicit_step_cap(p, running_in)):
            raise ModelParameterError(
                "kick_updates=1 (linearly implicit kicks) needs a step of at most half the "
                f"kick's cap ({0.5 * implicit_step_cap(p, running_in):.3g} s), got "
                f"{self.h_max:.3g} s: at the cap the single update went NaN on a near-"
                "unloaded beam (docs 'Session 6')")
        if adaptive_tolerance is not None:
            if not (self.implicit_friction and self.compiled):
                raise ModelParameterError("adaptive_tolerance needs implicit_friction and the "
                                          "compiled kernel")
            if not (np.isfinite(adaptive_tolerance) and adaptive_tolerance > 0.0):
                raise ModelParameterError(
                    f"adaptive_tolerance must be > 0, got {adaptive_tolerance}")
            lo, hi = (float(f) for f in adaptive_step_range)
            h_lo, h_hi = 2.0 * lo / self.omega_max, 2.0 * hi / self.omega_max
            cap = implicit_step_cap(p, running_in)
            if not (0.0 < lo < hi <= 0.95 and h_hi <= 1.8 * cap):
                raise ModelParameterError(
                    f"adaptive_step_range must be 0 < lo < hi <= 0.95 with hi below 0.9 of "
                    f"the kick's single-root bound ({0.9 * cap * self.omega_max:.3f}), got "
                    f"{adaptive_step_range}")
            #: controller state [h_next, h_prev, h_lo, h_hi, η v_s] and the predictor v*
            h0 = min(max(self.h_max, h_lo), h_hi)
            self._ctl = np.array([h0, h0, h_lo, h_hi, adaptive_tolerance * p.v_s])
            #: kick_updates=1 with the controller (session 6b): steps up to half the kick's
            #: cap take the linear kick, larger ones the iterated kick (it went NaN there)
            self._h_linear = (0.0 if self.kick_updates != 1 else
                              math.inf if self.refine_unloaded else 0.5 * cap)
            self._adaptive_iterations = (LOCAL_NEWTON_MAX_ITERATIONS if self.kick_updates == 1
                                         else self.kick_updates)
        #: v* of the last step of the implicit kernels (their Newton predictor), (2, N)
        self._pv = np.zeros((2, self.n))
        #: [steps, Newton updates] of the adaptive kernel since construction
        self.adaptive_stats = np.zeros(2)

    def set_normal_load(self, f_z: FloatArray) -> None:
        """Update the per-beam normal load (floored at a tiny positive value).

        The bristles are clipped to the new reach |z| <= μ_S f_z / σ0: the exact flow never
        leaves it, and a bristle left beyond it after a load drop would make the explicit
        σ1 c z term of the next kick arbitrarily large (c grows as 1 / f_z).
        """
        f = np.asarray(f_z, dtype=float)
        if f.shape != (self.n,) or not np.all(np.isfinite(f)):
            raise ModelParameterError(f"need {self.n} finite normal loads")
        self.f_z = np.maximum(f, 1e-9 * max(float(np.max(f)) if f.size else 0.0, 1e-9))
        if self.refine_unloaded:
            self._refine = np.flatnonzero(
                self.f_z <= UNLOADED_LOAD_FRACTION * float(np.max(self.f_z))).astype(np.int64)
        if hasattr(self, "_z"):
            reach = self.coefficients()[0] * self.f_z / self.p.sigma0
            mag = np.hypot(self._z[0], self._z[1])
            over = mag > reach
            if over.any():
                self._z[:, over] *= reach[over] / mag[over]

    def advance(self, duration: float, s_dot: FloatArray, max_steps: int | None = None) -> int:
        """Integrate ``duration`` seconds in equal steps <= h_max; returns the step count.

        ``max_steps`` bounds the work (steps then exceed h_max; the scheme becomes unstable
        beyond 2 / ω_max, so only use it with a duration / max_steps below that).
        """
        if duration <= 0.0:
            return 0
        steps = max(1, math.ceil(duration / self.h_max - 1e-9))
        if max_steps is not None:
            steps = min(steps, max(1, int(max_steps)))
        h = duration / steps
        sd = np.asarray(s_dot, dtype=float).reshape(2)
        if self.adaptive_tolerance is not None:
            run_in = self._run_in if self.running_in is not None else np.array(
                [self.p.mu_s, self.p.mu_c, 0.0])
            dist = self.distance if self.running_in is not None else np.zeros(self.n)
            before = float(self.adaptive_stats[1])
            steps = _advance_kernel_implicit_adaptive(
                self._u, self._v, self._z, self.s, sd, duration, self._ctl, self._pv,
                self._ei, self._ej, self._ec, self._es, self._rd, self.f_z, self._params,
                self._impulse, dist, run_in, LOCAL_NEWTON_TOLERANCE,
                self._adaptive_iterations, self.adaptive_stats, self._h_linear,
                self._refine)
            self.newton_updates += int(self.adaptive_stats[1] - before)
            self.kicks += 2 * steps
        elif self.implicit_friction:
            run_in = self._run_in if self.running_in is not None else np.array(
                [self.p.mu_s, self.p.mu_c, 0.0])
            dist = self.distance if self.running_in is not None else np.zeros(self.n)
            if self.compiled:
                self.newton_updates += _advance_kernel_implicit(
                    self._u, self._v, self._z, self.s, sd, h, steps, self._ei, self._ej,
                    self._ec, self._es, self._rd, self.f_z, self._params, self._impulse, dist,
                    run_in, LOCAL_NEWTON_TOLERANCE, self.kick_updates, self._pv,
                    self._refine)
                self.kicks += 2 * steps
            else:
                advance_reference_implicit(self.u, self.v, self.z, self.s, sd, h, steps,
                                           self.K, self.f_z, self.p, self.impulse, dist,
                                           run_in)
        elif self.compiled and self.running_in is not None:
            _advance_kernel_running_in(self._u, self._v, self._z, self.s, sd, h, steps,
                                       self._ei, self._ej, self._ec, self._rd, self.f_z,
                                       self._params, self._impulse, self.distance,
                                       self._run_in)
        elif self.compiled:
            _advance_kernel(self._u, self._v, self._z, self.s, sd, h, steps, self._ei,
                            self._ej, self._ec, self._rd, self.f_z, self._params,
                            self._impulse)
        else:
            advance_reference(self.u, self.v, self.z, self.s, sd, h, steps, self.K, self.f_z,
                              self.p, self.v_d, self.impulse, self.distance, self.running_in)
        self.time += duration
        self.friction_prev = self.friction
        self.friction = self._friction()
        return steps

    @property
    def u(self) -> FloatArray:
        """(N, 2) [m] tip displacements (a view of the state)."""
        out: FloatArray = self._u.T
        return out

    @property
    def v(self) -> FloatArray:
        """(N, 2) [m/s] tip velocities (a view of the state)."""
        out: FloatArray = self._v.T
        return out

    @property
    def z(self) -> FloatArray:
        """(N, 2) [m] bristle deflections δ_i (a view of the state)."""
        out: FloatArray = self._z.T
        return out

    @property
    def impulse(self) -> FloatArray:
        """(N, 2) [N s] ∫ f_f dt of every beam since the last ``take_impulse``."""
        out: FloatArray = self._impulse.T
        return out

    def coefficients(self) -> tuple[FloatArray, FloatArray]:
        """(μ_S, μ_C) of every beam now: constant, or by ``running_in`` at its distance."""
        if self.running_in is None:
            return np.full(self.n, self.p.mu_s), np.full(self.n, self.p.mu_c)
        return self.running_in.coefficients(self.distance, self.p)

    def _friction(self) -> FloatArray:
        """f_f of (3.7b) at the current state."""
        if self.running_in is None:
            c, s1 = _rate_and_damping(self.v, self.f_z, self.p, self.v_d)
        else:
            mu_s, mu_c = self.coefficients()
            c, s1 = _rate_and_damping(self.v, self.f_z, self.p, self.v_d, mu_s, mu_c)
        out: FloatArray = ((self.p.sigma0 - s1 * c)[:, None] * self.z
                           + (s1 + self.p.sigma2)[:, None] * self.v)
        return out

    def take_impulse(self) -> FloatArray:
        """Return ∫ f_f dt per beam since the last call and reset it."""
        out: FloatArray = self._impulse.T.copy()
        self._impulse[:] = 0.0
        return out

    def slipping(self) -> BoolArray:
        """Per-beam slip state by Remark 3.1 (between the last two ``advance`` calls).

        With ``running_in`` the kinetic level is each beam's current μ_C(d_i).
        """
        if self.running_in is None:
            return classify_stick_slip(self.friction, self.friction_prev, self.f_z,
                                       self.p.mu_c)
        return classify_stick_slip(self.friction, self.friction_prev, self.f_z,
                                   self.coefficients()[1])

    @property
    def total_friction(self) -> FloatArray:
        """[N] Σ f_f^i."""
        out: FloatArray = self.friction.sum(axis=0)
        return out

    @property
    def deformation(self) -> FloatArray:
        """[m] bending deflection l_i = u_i - s of every beam."""
        out: FloatArray = self.u - self.s[None, :]
        return out


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel on a two-beam network."""
    k = sp.csr_matrix(np.array([[1.0, 0, -1.0, 0], [0, 0, 0, 0], [-1.0, 0, 1.0, 0],
                                [0, 0, 0, 0]]))
    p = LugreParams(1e-4, 1e3, 1e4, 2.0, 1e-3, 0.76, 0.57, 0.002, 2.0, 1.0)
    VerletLugreNetwork(k, p, np.ones(2)).advance(1e-4, np.array([1e-3, 0.0]))
