"""Predicted single-stance slip duration (ch. 6.4) against simulator ground truth.

An episode is a slip whose onset follows a heel strike of the same leg within
``max_onset_delay``; its actual single-stance slip duration is the time from that heel strike
to the next heel strike of the other leg after that leg's toe-off (the compensatory step
touch-down, 0.51 -> 0.77 s in the seed's Fig. 6.7). The prediction uses only what the
controller would know at the heel strike: the COM velocity and the trailing leg's angle from
its hip and knee flexion (trunk taken upright, the absolute thigh angle is then -hip flexion
and the shank angle knee - hip flexion, clockwise positive as in ch. 5).
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

from balance_control.core.controller import ControllerConfig
from balance_control.core.estimator import LimbGeometry, trailing_leg_angle
from balance_control.core.lip import LipParams
from balance_control.core.phase import other_side
from balance_control.core.profiles import predict_slip_duration

HEEL_STRIKE = 1
TOE_OFF = 3
SLIP_ONSET = 4


@dataclass(frozen=True)
class BodySample:
    """Ground-truth body state at one time.

    Attributes:
        t: [s] time.
        com_x: [m] COM position (world).
        com_vx: [m/s] COM velocity.
        hip_flexion: [rad] per side.
        knee_flexion: [rad] per side.
    """

    t: float
    com_x: float
    com_vx: float
    hip_flexion: dict[str, float]
    knee_flexion: dict[str, float]


@dataclass(frozen=True)
class Episode:
    """One single-stance slip episode of the ground truth."""

    side: str
    heel_strike: float
    onset: float
    touchdown: float

    @property
    def duration(self) -> float:
        """[s] actual single-stance slip duration."""
        return self.touchdown - self.heel_strike


@dataclass(frozen=True)
class EpisodeResult:
    """Prediction of one episode."""

    episode: Episode
    predicted: float
    com_velocity: float
    trailing_angle: float

    @property
    def error(self) -> float:
        """[s] predicted minus actual."""
        return self.predicted - self.episode.duration


def find_episodes(
    events: list[tuple[float, str, int]], max_onset_delay: float = 0.2, max_duration: float = 1.5
) -> list[Episode]:
    """Single-stance slip episodes from (time, side, GaitEvent.event) ground-truth events."""
    evs = sorted(events)
    out: list[Episode] = []
    for i, (t_on, side, ev) in enumerate(evs):
        if ev != SLIP_ONSET:
            continue
        hs = [t for t, s, e in evs[: i + 1] if s == side and e == HEEL_STRIKE and t <= t_on]
        if not hs or t_on - hs[-1] > max_onset_delay:
            continue
        t_hs = hs[-1]
        other = other_side(side)
        toe_off_seen = False
        touchdown = math.nan
        for t, s, e in evs:
            if t <= t_hs or s != other:
                continue
            if e == TOE_OFF:
                toe_off_seen = True
            elif e == HEEL_STRIKE and toe_off_seen:
                touchdown = t
                break
        duplicate = bool(out) and out[-1].heel_strike == t_hs
        if math.isfinite(touchdown) and touchdown - t_hs <= max_duration and not duplicate:
            out.append(Episode(side, t_hs, t_on, touchdown))
    return out


def predict_episodes(
    episodes: list[Episode],
    body: list[BodySample],
    params: LipParams,
    config: ControllerConfig,
    geometry: LimbGeometry,
) -> list[EpisodeResult]:
    """Ch. 6.4 prediction of every episode from the body state at its heel strike."""
    results: list[EpisodeResult] = []
    times = [b.t for b in body]
    for ep in episodes:
        idx = min(range(len(times)), key=lambda k: abs(times[k] - ep.heel_strike), default=-1)
        if idx < 0 or abs(times[idx] - ep.heel_strike) > 0.02:
            continue
        b = body[idx]
        trail = other_side(ep.side)
        thigh = -b.hip_flexion[trail]
        shank = b.knee_flexion[trail] + thigh
        offset = geometry.shank * math.sin(shank) + geometry.thigh * math.sin(thigh)
        theta = trailing_leg_angle(b.com_x, b.com_x - offset, config.pendulum_length)
        pred = predict_slip_duration(
            params,
            theta,
            b.com_vx,
            config.toe_off_heel_velocity,
            config.pendulum_length,
            config.height,
        )
        results.append(EpisodeResult(ep, pred.total, b.com_vx, theta))
    return results


def error_summary(results: list[EpisodeResult]) -> dict[str, float]:
    """Mean, standard deviation, mean absolute and largest absolute error [s]."""
    errors = [r.error for r in results]
    if not errors:
        return {"n": 0.0}
    return {
        "n": float(len(errors)),
        "mean": statistics.fmean(errors),
        "std": statistics.pstdev(errors),
        "mean_abs": statistics.fmean(abs(e) for e in errors),
        "max_abs": max(abs(e) for e in errors),
        "actual_mean": statistics.fmean(r.episode.duration for r in results),
        "predicted_mean": statistics.fmean(r.predicted for r in results),
    }
