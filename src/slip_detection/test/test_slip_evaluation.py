"""Scoring against ground truth: slip / normal / after the first slip, latency, x_s error."""

from __future__ import annotations

import math

import numpy as np
import pytest
from slip_detection.bag_data import LegData, LegTruth
from slip_detection.core.config import DetectorConfig
from slip_detection.core.detector import replay
from slip_detection.core.evaluation import Totals, evaluate_leg_full, report_lines
from slip_detection.core.gait_events import HEEL_STRIKE


def _leg(hs, slips, all_slips=None):
    t = np.arange(0.0, 6.0, 1e-3)
    x_s = np.zeros_like(t)
    for sl in slips:  # a linear slide from onset to end
        m = (t >= sl["onset"]) & (t <= sl["end"])
        x_s[m] = (t[m] - sl["onset"]) / (sl["end"] - sl["onset"]) * sl["distance"]
    truth = LegTruth(t, x_s, np.zeros_like(t), np.ones_like(t), np.full_like(t, math.nan),
                     [(HEEL_STRIKE, h) for h in hs], slips, math.nan, all_slips or slips)
    return LegData("left", np.zeros((1, 14)), 0, truth, "test")


def _result(t_end=6.0, detections=(), ekf=None):
    """A replay-shaped result: no EKF unless ``ekf`` = (start, stop, x_s(t))."""
    cfg = DetectorConfig.from_values({})
    r = replay(cfg, np.zeros((0, 14)))
    r.t = np.arange(0.0, t_end, 1e-3)
    r.ekf_active = np.zeros_like(r.t)
    r.x_s = np.full_like(r.t, math.nan)
    r.heel_strike_stamp = np.full_like(r.t, math.nan)
    if ekf is not None:
        start, stop, fn = ekf
        m = (r.t >= start) & (r.t <= stop)
        r.ekf_active[m] = 1.0
        r.x_s[m] = fn(r.t[m])
        r.heel_strike_stamp[m] = start
    r.detections = list(detections)
    return r


HS = [1.0, 2.1, 3.2, 4.3, 5.4]
FIRST = {"onset": 3.2, "end": 3.5, "distance": 0.2, "mu_dynamic": 0.05}
LATER = {"onset": 4.3, "end": 4.4, "distance": -0.1, "mu_dynamic": 0.75}
SKID = {"onset": 2.1, "end": 2.108, "distance": 0.03, "mu_dynamic": 0.75}  # heel-strike skid


def test_first_slip_is_scored_later_slides_are_secondary():
    leg = _leg(HS, [SKID, FIRST, LATER])
    r = _result(detections=[(3.2, 3.222), (4.3, 4.35), (1.0, 1.02)])
    sts, outside, outside_after = evaluate_leg_full("b", leg, r, 0.02, 0.005)
    by_hs = {s.hs: s for s in sts}
    assert [h for h, s in by_hs.items() if s.is_slip] == [3.2]
    assert by_hs[3.2].patch and by_hs[3.2].detection == pytest.approx(3.222)
    # a 8 ms skid of 3 cm is neither a slip (< 30 ms) nor disqualifies a normal stance
    assert by_hs[2.1].is_normal and not by_hs[2.1].is_slip
    # the detection at 1.02 is a false detection in a normal stance
    assert by_hs[1.0].is_normal and by_hs[1.0].detection == pytest.approx(1.02)
    assert by_hs[4.3].secondary_slip and by_hs[4.3].after_patch and not by_hs[4.3].is_slip
    assert not by_hs[5.4].is_normal and by_hs[5.4].after_patch
    assert (outside, outside_after) == (0, 0)
    tot = Totals(stances=sts)
    text = "\n".join(report_lines(tot, "t"))
    assert "slips detected: 1/1" in text and "false detections: 1 in 2 normal" in text
    assert "1 secondary slips, 1 of them detected" in text


def test_missing_ekf_counts_as_x_s_error():
    leg = _leg(HS, [FIRST])
    # no EKF at all: the estimate is 0, the error the true slide (0.2 m over 0.3 s, linear)
    sts, _, _ = evaluate_leg_full("b", leg, _result(), 0.02, 0.005)
    s = next(s for s in sts if s.is_slip)
    ramp = np.arange(0.0, 0.1005, 1e-3) / 0.3 * 0.2
    assert s.xs_rms_100ms == pytest.approx(float(np.sqrt(np.mean(ramp**2))), rel=0.02)
    # an EKF that follows the truth from the heel strike: no error
    exact = _result(ekf=(3.2, 3.6, lambda t: (t - 3.2) / 0.3 * 0.2))
    sts, _, _ = evaluate_leg_full("b", leg, exact, 0.02, 0.005)
    assert next(s for s in sts if s.is_slip).xs_rms_100ms < 1e-9


def test_detection_outside_any_stance_before_the_first_slip_is_false():
    leg = _leg(HS, [FIRST])
    r = _result(detections=[(0.2, 0.25), (5.95, 5.99)])
    sts, outside, outside_after = evaluate_leg_full("b", leg, r, 0.02, 0.005)
    assert (outside, outside_after) == (1, 1)
    text = "\n".join(report_lines(Totals(stances=sts, outside=outside), "t"))
    assert "+ 1 outside any stance = 500.0 per 1000 normal steps" in text


def test_a_small_first_perturbation_ends_the_scored_walking():
    """A 1.7 cm patch slide (not a slip, not normal) starts the reaction: the stances after
    it are not normal walking and a later fall slide is not the trial's first slip."""
    small = {"onset": 2.1, "end": 2.19, "distance": 0.017, "mu_dynamic": 0.05}
    fall = {"onset": 4.3, "end": 4.39, "distance": -0.022, "mu_dynamic": 0.75}
    leg = _leg(HS, [small, fall])
    r = _result(detections=[(3.2, 3.24), (4.3, 4.35)])
    sts, outside, _ = evaluate_leg_full("b", leg, r, 0.02, 0.005)
    by_hs = {s.hs: s for s in sts}
    assert by_hs[1.0].is_normal  # before the perturbation: scored
    assert not by_hs[2.1].is_normal and not by_hs[2.1].is_slip  # the perturbation: ambiguous
    for h in (3.2, 4.3, 5.4):  # the reaction and the fall: not scored
        assert by_hs[h].after_patch and not by_hs[h].is_normal and not by_hs[h].is_slip
    assert by_hs[4.3].secondary_slip
    assert outside == 0


def test_x_s_error_window_ends_at_the_first_lift_off():
    """A slide whose foot hops: the error stops at the lift-off, touch-down bounces do not."""
    leg = _leg(HS, [FIRST])
    t = leg.truth.t
    # the foot bounces 5 ms after the heel strike (2 ms in the air), then lifts off at
    # hs + 60 ms and lands again at hs + 80 ms, where gait_sim's x_s restarts at 0
    air = ((t >= 3.205) & (t < 3.207)) | ((t >= 3.26) & (t < 3.28))
    leg.truth.in_contact[air] = 0.0
    leg.truth.x_s[(t >= 3.26)] -= np.interp(3.26, t, leg.truth.x_s)
    # an EKF exact until the lift-off that runs on through the hop and the new contact
    ekf = _result(ekf=(3.2, 3.6, lambda tt: (tt - 3.2) / 0.3 * 0.2))
    sts, _, _ = evaluate_leg_full("b", leg, ekf, 0.02, 0.005)
    s = next(s for s in sts if s.is_slip)
    assert s.xs_rms_100ms < 1e-9 and s.xs_err_max_100ms < 1e-9
    # a 10 mm EKF offset over the whole window is still an error up to the lift-off
    off = _result(ekf=(3.2, 3.6, lambda tt: (tt - 3.2) / 0.3 * 0.2 + 0.01))
    sts, _, _ = evaluate_leg_full("b", leg, off, 0.02, 0.005)
    assert next(s for s in sts if s.is_slip).xs_rms_100ms == pytest.approx(0.01, rel=1e-6)
    # without the hop the same EKF has the whole 100 ms window, and the restarted truth
    # would have counted as error
    leg.truth.in_contact[:] = 1.0
    sts, _, _ = evaluate_leg_full("b", leg, ekf, 0.02, 0.005)
    assert next(s for s in sts if s.is_slip).xs_err_max_100ms > 0.03
