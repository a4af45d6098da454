"""Scoring of slip detections against gait_sim ground truth (no ROS; used by the benches).

Definitions (stated here once; the bench and slip_bringup's ``slip_eval`` use them):

* **True stance**: a ground-truth HEEL_STRIKE of the leg (``/ground_truth/{side}/gait_event``);
  duplicates within 20 ms are one stance. Its window is [hs, min(hs + 0.4 s, next hs)).
* **Slide**: an entry of gait_sim's slip list (bag metadata ``gait_sim_result``): the heel
  slid with |xdot_s| > 0.1 m/s over at least 1 cm under >= 150 N. The 1-4 mm heel-strike
  micro-slips of normal walking are never in this list.
* **Slip stance**: a slide of this leg starts in the window (from 10 ms before the heel
  strike) that lasts at least ``min_duration`` (30 ms) and covers at least ``slip_distance``
  (2 cm, either direction).
* **Normal stance**: no slide of this leg at all that lasts ``min_duration`` and covers
  ``normal_distance`` (5 mm) starts in the window. Stances between both are *ambiguous*
  (reported, not scored).
* **After the first slip**: once the trial's first slip (a slip-stance slide of either leg)
  has started, the walker reacts (compensatory steps) or falls; later stances are not
  walking. They are not scored as slips or as normal stances; their slides are reported as
  *secondary slips* with their own detection count. The same holds after a smaller first
  perturbation: a slide of either leg that lasts ``min_duration`` and covers
  ``normal_distance`` but not ``slip_distance`` (say 1.7 cm on the patch) starts the reaction
  too (seed 4247: the walker fell 1.3 s later, and its reaction steps had been scored as
  "normal" stances and its fall slides as the first slip). Such a trial has no scored slip.
* A detection (heel strike stamp, detection stamp) belongs to the true stance whose heel
  strike is nearest to the detector's heel strike, with the detection stamp within
  [hs - 30 ms, hs + 450 ms]; a detection in no stance window is *outside* (counted as false
  when it happens before the first slip).
* **x_s error**: over [hs, hs + 100 ms] of each slip (and normal) stance, ended early at the
  foot's first true lift-off after a 20 ms touch-down de-bounce (a hop of the sliding foot: the
  truth's x_s restarts at the next contact, the EKF's does not), the detector's x_s
  where the EKF of this stance runs (its heel strike within 50 ms of the true one) and 0 (no
  slip estimated) where it does not: a late or missing EKF start counts as error, not as a gap.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from slip_detection.core.detector import ReplayResult
from slip_detection.core.gait_events import HEEL_STRIKE

if TYPE_CHECKING:
    from slip_detection.bag_data import LegData

SLIP_ONSET = 4  # slip_msgs/GaitEvent SLIP_ONSET


@dataclass
class StanceEval:
    """One true stance of one leg."""

    bag: str
    side: str
    hs: float
    is_slip: bool
    is_normal: bool
    max_slip: float
    onset: float
    patch: bool = False  # the slide runs on a low-friction patch (mu_dynamic < 0.5)
    after_patch: bool = False  # after the trial's first slip (reaction / fall): not scored
    secondary_slip: bool = False  # a slip-sized slide after the first slip (reported only)
    detection: float = math.nan
    xs_rms_100ms: float = math.nan
    xs_err_max_100ms: float = math.nan


@dataclass
class Totals:
    """Pooled results of several legs."""

    stances: list[StanceEval] = field(default_factory=list)
    outside: int = 0  # detections in no true stance, before the first slip
    outside_after: int = 0  # detections in no true stance, after the first slip
    runs: list[tuple[LegData, ReplayResult, list[StanceEval]]] = field(default_factory=list)


def _sustained(sl: dict[str, float], distance: float, min_duration: float) -> bool:
    return (sl.get("end", 0.0) - sl.get("onset", 0.0) >= min_duration
            and abs(sl.get("distance", 0.0)) >= distance)


def first_slip_onset(
    slips: Sequence[dict[str, float]], slip_distance: float, min_duration: float = 0.03
) -> float:
    """Onset of the trial's first slip (both legs' slide lists), inf without one."""
    ons = [sl["onset"] for sl in slips
           if "onset" in sl and _sustained(sl, slip_distance, min_duration)]
    return min(ons, default=math.inf)


def evaluate_leg(
    bag: str, leg: LegData, r: ReplayResult, slip_distance: float, normal_distance: float,
    min_duration: float = 0.03,
) -> tuple[list[StanceEval], int]:
    """Match the detections of one leg replay to its true stances (see the module docstring).

    Returns:
        The stances and the number of detections outside any stance before the first slip.
    """
    sts, outside, _ = evaluate_leg_full(bag, leg, r, slip_distance, normal_distance,
                                        min_duration)
    return sts, outside


def evaluate_leg_full(
    bag: str, leg: LegData, r: ReplayResult, slip_distance: float, normal_distance: float,
    min_duration: float = 0.03,
) -> tuple[list[StanceEval], int, int]:
    """:func:`evaluate_leg` plus the outside detections after the first slip."""
    tr = leg.truth
    hs_true: list[float] = []
    for t in sorted(t for k, t in tr.events if k == HEEL_STRIKE):
        if not hs_true or t - hs_true[-1] > 0.02:
            hs_true.append(t)
    onsets = sorted(t for k, t in tr.events if k == SLIP_ONSET)
    both = list(tr.all_slips) if tr.all_slips else list(tr.slips)
    t_first = first_slip_onset(both, slip_distance, min_duration)
    # the reaction starts with the first perturbation, a slip or a smaller sustained slide
    t_first = min(t_first, first_slip_onset(both, normal_distance, min_duration))
    if not tr.slips and not tr.all_slips and tr.t.size:
        # no slip list: first slip from the x_s ground truth (|x_s| >= slip_distance)
        big = np.nonzero(np.abs(tr.x_s) >= slip_distance)[0]
        t_first = float(tr.t[big[0]]) if big.size else math.inf
    out: list[StanceEval] = []
    for i, hs in enumerate(hs_true):
        nxt = hs_true[i + 1] if i + 1 < len(hs_true) else math.inf
        end = min(hs + 0.4, nxt)
        near = [sl for sl in tr.slips if hs - 0.01 <= sl.get("onset", -1.0) < end]
        sustained = [sl for sl in near if _sustained(sl, slip_distance, min_duration)]
        if tr.slips or not tr.t.size:
            max_slip = max((abs(sl.get("distance", 0.0)) for sl in sustained), default=0.0)
            is_slip = bool(sustained)
            is_normal = not any(_sustained(sl, normal_distance, min_duration) for sl in near)
        else:  # no slip list: from the x_s ground truth
            m = (tr.t >= hs) & (tr.t <= end) & (tr.in_contact > 0)
            max_slip = float(np.max(np.abs(tr.x_s[m]))) if m.any() else 0.0
            is_slip, is_normal = max_slip >= slip_distance, max_slip < normal_distance
        ons = sorted(sl["onset"] for sl in (sustained or near))
        if not ons:
            ons = [t for t in onsets if hs - 1e-3 <= t < end]
        onset = ons[0] if ons else math.nan
        patch = any(sl.get("mu_dynamic", 1.0) < 0.5 for sl in sustained)
        # the first slip itself is scored; everything starting after it is a reaction step
        first = is_slip and math.isfinite(onset) and abs(onset - t_first) < 1e-6
        after = hs > t_first - 0.01 and not first
        out.append(StanceEval(bag, leg.side, hs, is_slip and not after, is_normal and not after,
                              max_slip, onset, patch, after, secondary_slip=is_slip and after))
    outside = outside_after = 0
    for det_hs, det_t in r.detections:
        cands = [s for s in out if s.hs - 0.03 <= det_t <= s.hs + 0.45]
        if not cands:
            if det_t < t_first:
                outside += 1
            else:
                outside_after += 1
            continue
        s = min(cands, key=lambda c: abs(c.hs - det_hs))
        if math.isnan(s.detection):
            s.detection = det_t
    if tr.t.size:
        for s in out:
            if s.is_slip or s.is_normal:
                _xs_error(s, r, tr.t, tr.x_s, tr.in_contact)
    return out, outside, outside_after


#: touch-down bounces within this time of the heel strike are part of its contact [s]
LIFT_OFF_DEBOUNCE = 0.02


def _xs_error(s: StanceEval, r: ReplayResult, t_truth: np.ndarray, x_truth: np.ndarray,
              contact: np.ndarray) -> None:
    """x_s error of stance ``s`` over [hs, min(hs + 100 ms, first lift-off)).

    The window ends where the foot first leaves the floor (after a 20 ms touch-down
    de-bounce): a sliding foot that hops lands with a new contact, where gait_sim's truth
    x_s restarts at 0 while the EKF (its model has the foot on the floor) runs on; the slide
    of this contact has ended there (its SLIP_END), so what comes after is not heel slip.
    """
    end = s.hs + 0.1
    off = (t_truth > s.hs + LIFT_OFF_DEBOUNCE) & (t_truth <= end) & (contact <= 0)
    if off.any():
        m = (r.t >= s.hs) & (r.t < float(t_truth[off][0]))
    else:
        m = (r.t >= s.hs) & (r.t <= end)
    if m.sum() < 2:
        return
    mine = (r.ekf_active[m] > 0.5) & (np.abs(r.heel_strike_stamp[m] - s.hs) < 0.05)
    est = np.where(mine, np.nan_to_num(r.x_s[m]), 0.0)
    err = est - np.interp(r.t[m], t_truth, x_truth)
    s.xs_rms_100ms = float(np.sqrt(np.mean(err**2)))
    s.xs_err_max_100ms = float(np.max(np.abs(err)))


def distribution(values: Sequence[float], scale: float = 1.0) -> tuple[int, float, float, float,
                                                                      float]:
    """(n, median, p90, max, min) of the finite values times ``scale`` (NaNs if none)."""
    a = np.array([x for x in values if math.isfinite(x)], dtype=np.float64) * scale
    if a.size == 0:
        return 0, math.nan, math.nan, math.nan, math.nan
    p50, p90 = np.percentile(a, [50, 90])
    return int(a.size), float(p50), float(p90), float(a.max()), float(a.min())


def _dist(name: str, v: Sequence[float], unit: str, scale: float = 1.0) -> str:
    n, p50, p90, mx, mn = distribution(v, scale)
    if n == 0:
        return f"{name}: none"
    return f"{name}: n={n} median {p50:.1f} p90 {p90:.1f} max {mx:.1f} min {mn:.1f} {unit}"


def report_lines(tot: Totals, title: str, details: int = 10) -> list[str]:
    """The figures of the issue's "Must show" list, as text lines."""
    st = tot.stances
    slips = [s for s in st if s.is_slip]
    normal = [s for s in st if s.is_normal]
    found = [s for s in slips if math.isfinite(s.detection)]
    false = [s for s in normal if math.isfinite(s.detection)]
    patch = [s for s in slips if s.patch]
    after = [s for s in st if s.after_patch]
    sec = [s for s in st if s.secondary_slip]
    n_patch = sum(math.isfinite(s.detection) for s in patch)
    n_false = len(false) + tot.outside
    per_1000 = 1000.0 * n_false / len(normal) if normal else math.nan
    lines = [
        f"== {title}",
        f"slips detected: {len(found)}/{len(slips)} ({n_patch}/{len(patch)} on a patch)   "
        f"false detections: {len(false)} in {len(normal)} normal stances + {tot.outside} "
        f"outside any stance = {per_1000:.1f} per 1000 normal steps",
        f"  not scored: {len(after)} stances after the first slip ({len(sec)} secondary slips, "
        f"{sum(math.isfinite(s.detection) for s in sec)} of them detected; "
        f"{sum(math.isfinite(s.detection) for s in after)} flagged in all; "
        f"{tot.outside_after} detections outside any stance), "
        f"{len(st) - len(slips) - len(normal) - len(after)} ambiguous",
        "  " + _dist("latency after true heel strike", [s.detection - s.hs for s in found],
                     "ms", 1e3),
        "  " + _dist("latency after true slip onset", [s.detection - s.onset for s in found],
                     "ms", 1e3),
        "  " + _dist("true slip onset after heel strike", [s.onset - s.hs for s in slips],
                     "ms", 1e3),
        "  " + _dist("latency after true heel strike, slips starting <= 20 ms after it",
                     [s.detection - s.hs for s in found if s.onset - s.hs <= 0.02], "ms", 1e3),
        "  " + _dist("x_s RMS error, first 100 ms", [s.xs_rms_100ms for s in slips], "mm",
                     1e3),
        "  " + _dist("x_s max error, first 100 ms", [s.xs_err_max_100ms for s in slips], "mm",
                     1e3),
        "  " + _dist("x_s RMS error in normal stances, first 100 ms",
                     [s.xs_rms_100ms for s in normal], "mm", 1e3),
        "  " + _dist("true slide distance of the slips", [s.max_slip for s in slips], "mm",
                     1e3),
    ]
    missed = [s for s in slips if not math.isfinite(s.detection)]
    lines += [f"  missed: {s.bag} {s.side} hs {s.hs:.3f} s, slide {s.max_slip * 1e3:.0f} mm"
              for s in missed[:details]]
    lines += [f"  false: {s.bag} {s.side} hs {s.hs:.3f} s, detected {s.detection:.3f} s"
              for s in false[:details]]
    return lines
