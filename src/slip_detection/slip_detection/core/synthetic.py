"""Synthetic walking with optional heel slips: exact IMU signals of a prescribed leg motion.

A test and benchmark fixture that is independent of the EKF model: it prescribes the motion
of a rigid heel-foot / shank / thigh chain and computes what each IMU of Fig. 5.2(b) measures
(rates and specific forces in the LegImu frames) by rigid-body kinematics, with analytic
derivatives (periodic cubic splines and closed forms), never with (5.3)-(5.13).

Motion per stride of period T (heel strike at phase 0):
* shank rate w_s from keyframes (early-stance peak at heel strike, mid-swing trough), the
  shank angle its exact antiderivative; heel angle psi from keyframes (toe up at heel strike,
  foot flat, heel rise after heel off); periodic C2 splines;
* heel contact point fixed on the floor from heel strike until it has risen (plus the slip
  x_s), then a quintic transfer to the next footprint with a sin^2 lift;
* hip moving forward at the constant speed v: the thigh angle q2 solves
  ``x_hip - x_heel = p_f(psi) + L_s sin q1 + L_t sin q2`` with its derivatives in closed form.
* a slip (chosen strides) slides the heel by a minimum-jerk x_s(tau) of amplitude D over
  duration Ts after heel strike, and rotates the shank back by ``kappa x_s``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from slip_detection.core.slip_model import GRAVITY, FloatArray

# shank rate keyframes: (phase, deg/s); heel-strike peak at 0, mid-swing trough near 0.76
_SHANK_RATE = [
    (0.00, 85.0), (0.04, 55.0), (0.12, 40.0), (0.30, 50.0), (0.42, 80.0), (0.52, 160.0),
    (0.58, 230.0), (0.63, 120.0), (0.68, -150.0), (0.76, -330.0), (0.86, -200.0),
    (0.93, -60.0), (0.97, 40.0),
]
# heel (foot) angle keyframes: (phase, deg), clockwise (toes down) positive
_HEEL_ANGLE = [
    (0.00, -18.0), (0.03, -10.0), (0.08, 0.0), (0.40, 0.0), (0.45, 0.0), (0.52, 12.0),
    (0.62, 45.0), (0.72, 30.0), (0.85, -5.0), (0.94, -18.0),
]
HEEL_OFF_PHASE = 0.45
HEEL_TRANSFER_PHASE = 0.52  # the heel starts to travel forward once it has risen
TOE_OFF_PHASE = 0.62


@dataclass(frozen=True)
class SyntheticLeg:
    """Geometry of the synthetic leg (defaults: config/subject.yaml)."""

    shank: float = 0.4305
    thigh: float = 0.429
    foot_x: float = 0.05  # heel to ankle along the sole
    foot_y: float = 0.0683  # ankle height
    s1_from_knee: float = 0.08
    s2_from_knee: float = 0.33
    t1_from_hip: float = 0.08
    t2_from_hip: float = 0.33
    heel_imu_x: float = 0.03
    heel_imu_height: float = 0.04


@dataclass(frozen=True)
class SlipSpec:
    """A heel slip after heel strike: amplitude D [m] over Ts [s] (minimum jerk)."""

    distance: float = 0.15
    duration: float = 0.3
    kappa: float = 1.5  # [rad/m] backward shank rotation per metre of slip


@dataclass
class SyntheticWalk:
    """Output of :func:`synthetic_walk`."""

    data: FloatArray  # (N, 14) in detector.COLUMNS order
    t: FloatArray
    heel_strikes: FloatArray  # [s] true heel strike times
    heel_offs: FloatArray
    x_s: FloatArray  # [m] true heel slip since the last heel strike (0 when not slipping)
    q1: FloatArray  # true shank angle
    q2: FloatArray  # true thigh angle
    slips: dict[int, SlipSpec] = field(default_factory=dict)


def _periodic_spline(keys: list[tuple[float, float]], scale: float) -> CubicSpline:
    ph = [k[0] for k in keys] + [1.0]
    val = [k[1] * scale for k in keys] + [keys[0][1] * scale]
    return CubicSpline(ph, val, bc_type="periodic")


def _quintic(u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Minimum-jerk 10u^3 - 15u^4 + 6u^5 on [0, 1] (clamped) and its u-derivatives."""
    inside = (u > 0.0) & (u < 1.0)
    uc = np.clip(u, 0.0, 1.0)
    s = 10 * uc**3 - 15 * uc**4 + 6 * uc**5
    ds = np.where(inside, 30 * uc**2 - 60 * uc**3 + 30 * uc**4, 0.0)
    dds = np.where(inside, 60 * uc - 180 * uc**2 + 120 * uc**3, 0.0)
    return s, ds, dds


def synthetic_walk(
    n_strides: int = 6,
    rate_hz: float = 1000.0,
    period: float = 1.05,
    speed: float = 1.15,
    q2_at_heel_strike_deg: float = -24.0,
    slips: Mapping[int, SlipSpec] | None = None,
    gyro_noise: float = 0.0,
    accel_noise: float = 0.0,
    seed: int = 0,
    leg: SyntheticLeg | None = None,
    t0: float = 0.3,
) -> SyntheticWalk:
    """Generate ``n_strides`` strides (the first heel strike at ``t0``) of one leg.

    Args:
        n_strides: number of strides (each starts with a heel strike).
        rate_hz: IMU sample rate.
        period: stride time T [s].
        speed: constant hip speed v [m/s].
        q2_at_heel_strike_deg: thigh angle at heel strike (sets the hip-heel distance).
        slips: stride index -> slip after that stride's heel strike.
        gyro_noise: [rad/s] white noise std added to the rates.
        accel_noise: [m/s^2] white noise std added to the specific forces.
        seed: noise seed.
        leg: geometry.
        t0: time of the first heel strike (the walk starts at phase 0.6 before it).
    """
    leg = leg or SyntheticLeg()
    slips = dict(slips or {})
    w_spline = _periodic_spline(_SHANK_RATE, math.radians(1.0))
    # periodic angle: remove the mean rate (its integral over a stride must vanish)
    mean_rate = float(w_spline.integrate(0.0, 1.0))
    q1_spline = w_spline.antiderivative()
    psi_spline = _periodic_spline(_HEEL_ANGLE, math.radians(1.0))
    q1_hs = math.radians(-14.0)

    dt = 1.0 / rate_hz
    t_start = t0 - 0.4 * period
    n = round((n_strides * period + 0.4 * period) / dt)
    t: FloatArray = t_start + dt * np.arange(n, dtype=np.float64)
    k = np.floor((t - t0) / period)
    ph = (t - t0) / period - k  # phase in [0, 1)
    tau = ph * period  # time since the heel strike of stride k

    # shank angle and derivatives (phase derivative -> time: / period)
    w_ph = w_spline(ph) - mean_rate
    q1 = q1_hs + period * (q1_spline(ph) - q1_spline(0.0) - mean_rate * ph)
    w1 = w_ph
    a1 = w_spline(ph, 1) / period
    psi = psi_spline(ph)
    wpsi = psi_spline(ph, 1) / period
    apsi = psi_spline(ph, 2) / period**2

    # heel path: fixed from heel strike to heel off, quintic transfer to the next footprint
    stride_len = speed * period
    u = (ph - HEEL_TRANSFER_PHASE) / (1.0 - HEEL_TRANSFER_PHASE)
    s, ds, dds = _quintic(u)
    ts = (1.0 - HEEL_TRANSFER_PHASE) * period
    xh = k * stride_len + stride_len * s
    vxh = stride_len * ds / ts
    axh = stride_len * dds / ts**2
    lift = 0.08
    inside = (u > 0.0) & (u < 1.0)
    # heel height lift * sin^2(pi u): only its acceleration enters the IMU signals
    ayh = np.where(inside, lift * 2 * np.pi**2 * np.cos(2 * np.pi * u) / ts**2, 0.0)

    # slips: heel slides, shank rotates back
    x_s = np.zeros_like(t)
    for idx, spec in slips.items():
        d = spec.distance
        m = (k == idx) & (ph < HEEL_TRANSFER_PHASE)
        sl, dsl, ddsl = _quintic(tau[m] / spec.duration)
        x_s[m] = d * sl
        xh[m] += d * sl
        vxh[m] += d * dsl / spec.duration
        axh[m] += d * ddsl / spec.duration**2
        q1[m] -= spec.kappa * d * sl
        w1[m] -= spec.kappa * d * dsl / spec.duration
        a1[m] -= spec.kappa * d * ddsl / spec.duration**2
        # the transfer to the next footprint starts from the slid heel and shank angle
        m = (k == idx) & (ph >= HEEL_TRANSFER_PHASE)
        rest = 1.0 - s[m]
        xh[m] += d * rest
        vxh[m] -= d * ds[m] / ts
        axh[m] -= d * dds[m] / ts**2
        q1[m] -= spec.kappa * d * rest
        w1[m] += spec.kappa * d * ds[m] / ts
        a1[m] += spec.kappa * d * dds[m] / ts**2

    # hip at constant speed: x_hip - x_heel = p_f + L_s sin q1 + L_t sin q2
    fx, fy = leg.foot_x, leg.foot_y
    pf = fx * np.cos(psi) + fy * np.sin(psi)
    dpf_dpsi = -fx * np.sin(psi) + fy * np.cos(psi)
    pf_d = dpf_dpsi * wpsi
    pf_dd = dpf_dpsi * apsi - pf * wpsi**2
    # offset chosen so that q2 = q2_at_heel_strike at every (non-slip) heel strike
    pf_hs = fx * math.cos(psi_spline(0.0)) + fy * math.sin(psi_spline(0.0))
    x0 = pf_hs + leg.shank * math.sin(q1_hs) + leg.thigh * math.sin(
        math.radians(q2_at_heel_strike_deg)) - speed * t0
    X = x0 + speed * t - xh
    Xd = speed - vxh
    Xdd = -axh
    uu = (X - pf - leg.shank * np.sin(q1)) / leg.thigh
    if np.any(np.abs(uu) >= 0.99):
        raise ValueError("synthetic gait geometry out of reach: change speed/period")
    q2 = np.arcsin(uu)
    c2 = np.cos(q2)
    ud = (Xd - pf_d - leg.shank * np.cos(q1) * w1) / leg.thigh
    udd = (Xdd - pf_dd - leg.shank * (np.cos(q1) * a1 - np.sin(q1) * w1**2)) / leg.thigh
    w2 = ud / c2
    a2 = (udd + np.sin(q2) * w2**2) / c2

    def perp(v: tuple[FloatArray, FloatArray]) -> tuple[FloatArray, FloatArray]:
        # d/dt of a body-fixed vector is rate * perp(v) (clockwise rotation by 90 deg)
        return v[1], -v[0]

    def point_acc(
        base: tuple[FloatArray, FloatArray], r: tuple[FloatArray, FloatArray], w: FloatArray,
        a: FloatArray,
    ) -> tuple[FloatArray, FloatArray]:
        jr = perp(r)
        return base[0] + a * jr[0] - w**2 * r[0], base[1] + a * jr[1] - w**2 * r[1]

    ex_f = (np.cos(psi), -np.sin(psi))  # foot anterior
    ey_f = (-np.sin(psi), -np.cos(psi))  # foot inferior
    up_f = (np.sin(psi), np.cos(psi))
    heel_acc = (axh, ayh)
    r_ankle = (fx * ex_f[0] + fy * up_f[0], fx * ex_f[1] + fy * up_f[1])
    ankle_acc = point_acc(heel_acc, r_ankle, wpsi, apsi)
    r_himu = (leg.heel_imu_x * ex_f[0] + leg.heel_imu_height * up_f[0],
              leg.heel_imu_x * ex_f[1] + leg.heel_imu_height * up_f[1])
    himu_acc = point_acc(heel_acc, r_himu, wpsi, apsi)
    ex1 = (np.sin(q1), np.cos(q1))
    ey1 = (np.cos(q1), -np.sin(q1))
    ex2 = (np.sin(q2), np.cos(q2))
    ey2 = (np.cos(q2), -np.sin(q2))

    def along(e: tuple[FloatArray, FloatArray], d: float) -> tuple[FloatArray, FloatArray]:
        return e[0] * d, e[1] * d

    s1_acc = point_acc(ankle_acc, along(ex1, leg.shank - leg.s1_from_knee), w1, a1)
    s2_acc = point_acc(ankle_acc, along(ex1, leg.shank - leg.s2_from_knee), w1, a1)
    knee_acc = point_acc(ankle_acc, along(ex1, leg.shank), w1, a1)
    t1_acc = point_acc(knee_acc, along(ex2, leg.thigh - leg.t1_from_hip), w2, a2)
    t2_acc = point_acc(knee_acc, along(ex2, leg.thigh - leg.t2_from_hip), w2, a2)

    def sf(acc: tuple[FloatArray, FloatArray], ex: tuple[FloatArray, FloatArray],
           ey: tuple[FloatArray, FloatArray]) -> tuple[FloatArray, FloatArray]:
        fx_w, fy_w = acc[0], acc[1] + GRAVITY
        return fx_w * ex[0] + fy_w * ex[1], fx_w * ey[0] + fy_w * ey[1]

    cols = [t, w1, w2, wpsi, *sf(s1_acc, ex1, ey1), *sf(s2_acc, ex1, ey1),
            *sf(t1_acc, ex2, ey2), *sf(t2_acc, ex2, ey2), *sf(himu_acc, ex_f, ey_f)]
    data = np.column_stack(cols)
    if gyro_noise > 0.0 or accel_noise > 0.0:
        rng = np.random.default_rng(seed)
        data[:, 1:4] += rng.normal(0.0, gyro_noise, (len(t), 3))
        data[:, 4:] += rng.normal(0.0, accel_noise, (len(t), 10))
    hs = t0 + period * np.arange(n_strides, dtype=np.float64)
    return SyntheticWalk(
        data=data, t=t, heel_strikes=hs, heel_offs=hs + HEEL_OFF_PHASE * period, x_s=x_s,
        q1=q1, q2=q2, slips=slips,
    )
