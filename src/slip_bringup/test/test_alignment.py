import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from slip_bringup.core.alignment import (
    REJECT_BACKWARDS,
    REJECT_DUPLICATE,
    REJECT_NON_FINITE,
    AlignmentError,
    AlignmentTiming,
    StampAligner,
    validate_timing,
)

MS = 1_000_000
SENSORS = ("a", "b", "c")


def make(tol=MS // 2, wait=20 * MS, reset=1000 * MS):
    return StampAligner(SENSORS, tolerance_ns=tol, max_wait_ns=wait, time_jump_reset_ns=reset)


def feed(al, events):
    frames = []
    for sensor, stamp, value in events:
        frames += al.push(sensor, stamp, (sensor, stamp), (value,))
    return frames


def test_complete_frames_in_any_arrival_order():
    al = make()
    ev = []
    for k in range(10):
        for s, jitter in zip(SENSORS, (0, 100_000, -200_000), strict=True):
            ev.append((s, 10 * MS + k * MS + jitter, 1.0))
    # sensors deliver in bursts: all of a, then b, then c
    ev.sort(key=lambda e: (SENSORS.index(e[0]), e[1]))
    frames = feed(al, ev)
    assert len(frames) == 10
    assert [f.stamp_ns for f in frames] == sorted(f.stamp_ns for f in frames)
    for k, f in enumerate(frames):
        assert all(abs(t - (10 * MS + k * MS)) <= 200_000 for t, _ in f.samples.values())
        assert f.max_skew_ns <= MS // 2


def test_bad_samples_are_rejected_with_reason_and_never_used():
    al = make()
    frames = feed(al, [("a", 10 * MS, math.nan), ("a", 10 * MS, 1.0), ("a", 10 * MS, 1.0),
                       ("a", 9 * MS, 1.0), ("b", 10 * MS, math.inf), ("b", 10 * MS, 1.0),
                       ("c", 10 * MS, 1.0)])
    assert len(frames) == 1
    assert al.stats["a"].rejected == {REJECT_NON_FINITE: 1, REJECT_DUPLICATE: 1,
                                      REJECT_BACKWARDS: 1}
    assert al.stats["b"].rejected == {REJECT_NON_FINITE: 1}
    assert frames[0].samples["a"][1] == ("a", 10 * MS)


def test_silent_sensor_blocks_frames_and_is_reported():
    al = make()
    ev = [(s, k * MS, 1.0) for k in range(1, 100) for s in ("a", "b")]
    frames = feed(al, ev)
    assert frames == []
    assert al.pending() <= 2 * 21  # nothing older than max_wait is kept
    assert al.stats["a"].unmatched > 70
    silent = dict(al.silent_sensors(al.newest_stamp_ns, 50 * MS))
    assert set(silent) == {"c"} and math.isinf(silent["c"])
    assert "no partner sample from c" in al.rejections[-1].reason
    # c comes back: frames resume
    frames = feed(al, [(s, 100 * MS, 1.0) for s in SENSORS])
    assert len(frames) == 1


def test_time_reset_on_looped_bag():
    al = make()
    first = feed(al, [(s, (5000 + k) * MS, 1.0) for k in range(5) for s in SENSORS])
    again = feed(al, [(s, (10 + k) * MS, 1.0) for k in range(5) for s in SENSORS])
    assert len(first) == 5
    assert len(again) >= 4  # at most the frame at the jump is lost, and it is counted
    assert all(al.stats[s].time_resets == 1 for s in SENSORS)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(SENSORS), st.integers(0, 200), st.booleans()),
                max_size=200))
def test_invariants_under_arbitrary_input(events):
    al = make(tol=MS, wait=5 * MS)
    ev = [(s, t * MS // 2, math.nan if bad else 1.0) for s, t, bad in events]
    frames = feed(al, ev)
    stamps = [f.stamp_ns for f in frames]
    assert stamps == sorted(set(stamps))  # strictly increasing
    used = set()
    for f in frames:
        ts = sorted(t for t, _ in f.samples.values())
        centre = ts[(len(ts) - 1) // 2]
        assert all(abs(t - centre) <= MS for t in ts)
        for s, (t, payload) in f.samples.items():
            assert payload == (s, t)
            assert (s, t) not in used  # each sample at most once
            used.add((s, t))
    nan_samples = {(s, t * MS // 2) for s, t, bad in events if bad}
    assert not (used & nan_samples) or any(
        (s, t * MS // 2) in used and not bad for s, t, bad in events)


def test_timing_validation():
    assert validate_timing(AlignmentTiming(0.0005, 0.02, 0.1, 1.0)) is None
    assert "max_wait" in validate_timing(AlignmentTiming(0.05, 0.02, 0.1, 1.0))
    assert "finite" in validate_timing(AlignmentTiming(math.nan, 0.02, 0.1, 1.0))
    with pytest.raises(AlignmentError):
        StampAligner(("a", "a"), 1, 2, 3)


def test_a_topic_delivered_late_loses_nothing_within_max_wait():
    # replayed backlog: a, b deliver 200 samples (200 ms of stamps) within 5 ms of receive
    # time while c's samples are held back (a reliable retransmission), then c catches up
    al = make(wait=500 * MS)
    frames = []
    for k in range(200):
        for s in ("a", "b"):
            frames += al.push(s, k * MS, (s, k * MS), (1.0,), received_ns=k * 25_000)
    assert frames == [] and al.stats["a"].unmatched == 0
    for k in range(200):
        frames += al.push("c", k * MS, ("c", k * MS), (1.0,), received_ns=40 * MS + k * 25_000)
    assert len(frames) == 200
    assert all(al.stats[s].unmatched == 0 for s in SENSORS)


def test_waiting_longer_than_max_wait_in_receive_time_drops():
    al = make(wait=20 * MS)
    for k in range(10):
        for s in ("a", "b"):
            al.push(s, k * MS, (s, k * MS), (1.0,), received_ns=k * 5 * MS)
    # a and b waited up to 45 ms of receive time for c: the ones older than 20 ms are gone
    assert al.stats["a"].unmatched == 5 and al.pending() == 10


def test_one_sensor_jittered_late_still_makes_its_frame():
    # spread 0.8 ms > tolerance 0.5 ms, but every sample is within 0.5 ms of the median
    al = make()
    frames = feed(al, [("a", 10 * MS, 1.0), ("b", 10 * MS + 100_000, 1.0),
                       ("c", 10 * MS - 300_000, 1.0), ("c", 11 * MS, 1.0)])
    assert len(frames) == 1 and al.stats["c"].unmatched == 0
    frames = feed(al, [("a", 11 * MS + 450_000, 1.0), ("b", 11 * MS + 200_000, 1.0)])
    assert len(frames) == 1


def test_a_lost_sample_loses_only_its_frame():
    al = make()
    ev = [(s, k * MS, 1.0) for k in range(1, 6) for s in SENSORS if not (s == "b" and k == 3)]
    frames = feed(al, ev)
    assert [f.stamp_ns for f in frames] == [1 * MS, 2 * MS, 4 * MS, 5 * MS]
    assert al.stats["a"].unmatched == 1 and al.stats["c"].unmatched == 1
