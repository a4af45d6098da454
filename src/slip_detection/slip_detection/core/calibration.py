"""Calibration of gamma and S_s from normal walking, as seed ch. 5.5.3 does.

Per normal stance the indicator inputs (thetaddot_HH and the heel acceleration, the same
low-passed signals the detector uses) are taken on a common grid of time since heel strike.
P_n is the trough (the seed's "first lowest peak") of the mean thetaddot_HH profile within
``window`` after heel strike; gamma is the mean minus ``k`` standard deviations of
thetaddot_HH at P_n, and S_s the mean plus ``k`` standard deviations of xddot_s at P_n
(seed: footnote 2, k = 2; the exponent is in deg/s^2, so gamma is reported in deg/s^2).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from slip_detection.core.detector import ReplayResult
from slip_detection.core.errors import CalibrationError
from slip_detection.core.gait_events import HEEL_OFF, HEEL_STRIKE
from slip_detection.core.slip_model import FloatArray


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`."""

    gamma_deg_s2: float
    slip_threshold: float
    n_stances: int
    peak_time: float  # [s] P_n after heel strike
    theta_mean_deg_s2: float
    theta_std_deg_s2: float
    xdd_mean: float
    xdd_std: float
    grid: FloatArray  # [s] time since heel strike
    theta_profiles: FloatArray  # (n_stances, len(grid)) [rad/s^2]
    xdd_profiles: FloatArray  # (n_stances, len(grid)) [m/s^2]


def stance_profiles(
    results: Sequence[ReplayResult], window: float, step: float = 1e-3
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """thetaddot_HH and heel-acceleration profiles on [0, window] after each heel strike.

    Only stances that end with a detected heel off later than ``window`` are used.
    """
    grid = np.arange(0.0, window + 0.5 * step, step)
    th_rows: list[FloatArray] = []
    xd_rows: list[FloatArray] = []
    for r in results:
        hs = [e.stamp for e in r.events if e.kind == HEEL_STRIKE]
        ho = [e.stamp for e in r.events if e.kind == HEEL_OFF]
        for t_hs in hs:
            later = [t for t in ho if t > t_hs]
            if not later or later[0] - t_hs < window:
                continue
            m = (r.t >= t_hs) & (r.t <= t_hs + window + step)
            if m.sum() < 3:
                continue
            tt = r.t[m] - t_hs
            th_rows.append(np.interp(grid, tt, r.theta_hh_ddot[m]))
            xd_rows.append(np.interp(grid, tt, r.heel_acceleration[m]))
    if not th_rows:
        return grid, np.zeros((0, len(grid))), np.zeros((0, len(grid)))
    return grid, np.array(th_rows), np.array(xd_rows)


def calibrate(
    results: Sequence[ReplayResult], window: float = 0.15, k: float = 2.0,
    min_stances: int = 5,
) -> Calibration:
    """Derive gamma and S_s from replays of normal walking.

    Raises:
        CalibrationError: fewer than ``min_stances`` usable stances.
    """
    grid, th, xd = stance_profiles(results, window)
    if len(th) < min_stances:
        raise CalibrationError(
            f"only {len(th)} usable normal stances (need {min_stances}): record more normal "
            "walking or check that heel strikes and heel offs are detected")
    mean = th.mean(axis=0)
    # P_n: the trough of the mean profile in the window (the seed's lowest first peak)
    i_peak = int(np.argmin(mean))
    th_p = th[:, i_peak]
    xd_p = xd[:, i_peak]
    deg = 180.0 / math.pi
    th_mean, th_std = float(th_p.mean()) * deg, float(th_p.std(ddof=1)) * deg
    xd_mean, xd_std = float(xd_p.mean()), float(xd_p.std(ddof=1))
    return Calibration(
        gamma_deg_s2=th_mean - k * th_std,
        slip_threshold=max(xd_mean + k * xd_std, 1e-3),
        n_stances=len(th),
        peak_time=float(grid[i_peak]),
        theta_mean_deg_s2=th_mean,
        theta_std_deg_s2=th_std,
        xdd_mean=xd_mean,
        xdd_std=xd_std,
        grid=grid,
        theta_profiles=th,
        xdd_profiles=xd,
    )


def calibrate_envelope(
    results: Sequence[ReplayResult], slip_threshold: float, beta: float = math.e,
    k: float = 2.0, min_stances: int = 5, blanking: float = 0.0,
) -> Calibration:
    """The largest gamma that flags no calibration stance, minus k standard deviations.

    An alternative to the seed's rule for data whose normal stances have short troughs of
    thetaddot_HH (heel-strike transients) away from the mean profile's trough: inside each
    normal stance window (detected heel strike to heel off), every sample with a positive
    heel acceleration bounds gamma by ``thetaddot_deg - ln(xddot_s / S_s) / ln(beta)`` (the
    S_I >= S_s test solved for gamma); the stance's bound is the minimum over its window
    (from ``blanking`` s after heel strike, as the detector tests), and gamma is the mean of
    the bounds minus ``k`` standard deviations, never above their minimum.

    Raises:
        CalibrationError: fewer than ``min_stances`` usable stances.
    """
    deg = 180.0 / math.pi
    bounds: list[float] = []
    for r in results:
        hs = [e.stamp for e in r.events if e.kind == HEEL_STRIKE]
        ho = [e.stamp for e in r.events if e.kind == HEEL_OFF]
        for t_hs in hs:
            later = [t for t in ho if t > t_hs]
            if not later:
                continue
            m = (r.t >= t_hs + blanking) & (r.t <= later[0]) & (r.heel_acceleration > 0.0)
            if not m.any():
                bounds.append(math.inf)
                continue
            b = r.theta_hh_ddot[m] * deg - np.log(r.heel_acceleration[m] / slip_threshold) / (
                math.log(beta))
            bounds.append(float(b.min()))
    finite = np.array([b for b in bounds if math.isfinite(b)])
    if len(finite) < min_stances:
        raise CalibrationError(
            f"only {len(finite)} usable normal stances (need {min_stances}): record more "
            "normal walking or check that heel strikes and heel offs are detected")
    gamma = min(float(finite.mean() - k * finite.std(ddof=1)), float(finite.min()))
    empty = np.zeros((0, 0))
    return Calibration(
        gamma_deg_s2=gamma, slip_threshold=slip_threshold, n_stances=len(bounds),
        peak_time=math.nan, theta_mean_deg_s2=float(finite.mean()),
        theta_std_deg_s2=float(finite.std(ddof=1)), xdd_mean=math.nan, xdd_std=math.nan,
        grid=np.zeros(0), theta_profiles=empty, xdd_profiles=empty,
    )


def params_yaml(cal: Calibration, sources: Sequence[str], k: float) -> str:
    """A ROS params file setting the calibrated gamma and S_s for every slip_detector."""
    if math.isnan(cal.peak_time):
        how = (f"# envelope rule: per-stance gamma bounds {cal.theta_mean_deg_s2:.1f} +- "
               f"{cal.theta_std_deg_s2:.1f} deg/s^2; k = {k}")
    else:
        how = (f"# P_n at {cal.peak_time * 1000:.0f} ms after heel strike; thetaddot_HH there "
               f"{cal.theta_mean_deg_s2:.1f} +- {cal.theta_std_deg_s2:.1f} deg/s^2, xddot_s "
               f"{cal.xdd_mean:.3f} +- {cal.xdd_std:.3f} m/s^2; k = {k}")
    lines = [
        "# slip_detector calibration written by slip_calibrate (seed ch. 5.5.3)",
        f"# {cal.n_stances} normal stances from: {', '.join(sources)}",
        how,
        "/**/slip_detector:",
        "  ros__parameters:",
        "    indicator:",
        f"      gamma_deg_s2: {cal.gamma_deg_s2:.3f}",
        f"      slip_threshold: {cal.slip_threshold:.4f}",
        "",
    ]
    return "\n".join(lines)
