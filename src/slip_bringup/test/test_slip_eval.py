"""slip_eval report on small synthetic recorded bags with known detection vs truth."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from slip_bringup.bag_io import BagWriter
from slip_bringup.core.evaluation import evaluate_run, verdict_lines
from slip_bringup.slip_eval import load_run, main

HS, ONSET, DET, DET_HS = 1.000, 1.010, 1.060, 1.002
TORQUE_T = 1.100
FALSE_DET, NORMAL_HS = 2.200, 2.000


def _stamp(msg_stamp: object, t: float) -> None:
    ns = round(t * 1e9)
    msg_stamp.sec, msg_stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000  # type: ignore[attr-defined]


def _true_xs(t: float) -> float:
    return 0.0 if t < ONSET else min(0.4 * (t - ONSET), 0.06)


def write_bag(path: Path, *, truth: bool = True, outputs: bool = True, fault: bool = False,
              diag_error: bool = False, rokad_offset: float = 0.0) -> None:
    """A right-leg slip: true HS 1.000, onset 1.010; detection 1.060; knee torque from 1.100."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from slip_msgs.msg import AssistCommand, GaitEvent, GroundTruthSlip, RokadState, SlipState

    with BagWriter(path) as bag:
        def put(topic: str, msg: object, t: float) -> None:
            bag.write(topic, msg, log_time_ns=round(t * 1e9))

        if truth:
            for t, ev in ((HS, 1), (ONSET, 4), (NORMAL_HS, 1)):
                g = GaitEvent(side="right", event=ev, stride_time=math.nan)
                _stamp(g.header.stamp, t)
                put("/ground_truth/right/gait_event", g, t)
        for i in range(450, 1300):  # 500 Hz, 0.9 .. 2.6 s
            t = i * 2e-3
            if truth:
                s = GroundTruthSlip(side="right", in_contact=True, x_s=_true_xs(t),
                                    slipping=ONSET <= t < 1.16)
                _stamp(s.header.stamp, t)
                put("/ground_truth/right/slip", s, t)
            if not outputs:
                continue
            ss = SlipState(side="right", slip_threshold=1.57)
            _stamp(ss.header.stamp, t)
            in_stance = HS <= t < 1.6 or NORMAL_HS <= t < 2.5
            ss.in_stance = in_stance
            ss.ekf_active = DET_HS <= t < 1.46 or NORMAL_HS <= t < 2.5
            ss.x_s = _true_xs(t) + 0.002 if ss.ekf_active else 0.0
            detected = DET <= t < 1.46 or FALSE_DET <= t < 2.5
            ss.slip_detected = detected
            ss.slip_indicator = 3.0 if detected else 0.5
            if detected:
                _stamp(ss.detection_stamp, DET if t < 1.5 else FALSE_DET)
                _stamp(ss.heel_strike_stamp, DET_HS if t < 1.5 else NORMAL_HS)
            put("/right/slip_state", ss, t)
            # zero-authority standby (clutch pre-engaged) from the heel strike, assist from DET
            a = AssistCommand(side="right", mode=1 if HS <= t < 1.46 else 0,
                              feedforward_torque=20.0 if DET <= t < 1.46 else 0.0)
            _stamp(a.header.stamp, t)
            put("/rokad/assist_command", a, t)
            if i % 5 == 0:
                st = RokadState(side="right", state=2 if 1.09 <= t < 1.46 else 1)
                st.spring_torque = 20.0 if TORQUE_T <= t < 1.46 else 0.0
                st.commanded_torque = 20.0 if 1.09 <= t < 1.46 else 0.0
                if fault and t >= 1.5:
                    st.state, st.fault_flags = 3, 1 | 256
                    st.last_safety_event = "stale command"
                _stamp(st.header.stamp, t + rokad_offset)
                put("/rokad/state", st, t)
            if diag_error and i % 500 == 0:
                arr = DiagnosticArray()
                _stamp(arr.header.stamp, t)
                arr.status.append(DiagnosticStatus(level=DiagnosticStatus.ERROR,
                                                   name="slip_detector: right",
                                                   message="IMU silent"))
                put("/diagnostics", arr, t)


@pytest.fixture(scope="module")
def full_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("eval") / "recorded.mcap"
    write_bag(p)
    return p


def test_known_latencies(full_bag: Path) -> None:
    v = evaluate_run(load_run(full_bag))
    assert len(v.slips) == 1
    s = v.slips[0]
    assert s.side == "right" and s.detected
    assert s.heel_strike == pytest.approx(HS, abs=1e-9)
    assert s.onset == pytest.approx(ONSET, abs=1e-9)
    assert s.latency_heel_strike == pytest.approx(DET - HS, abs=1e-6)
    assert s.latency_onset == pytest.approx(DET - ONSET, abs=1e-6)
    # true: 0.4 m/s from 1.010 over the 400 ms window, capped at 60 mm; EKF = truth + 2 mm
    assert s.true_distance == pytest.approx(0.06, abs=1e-9)
    assert s.estimated_distance == pytest.approx(0.062, abs=1e-9)
    assert s.xs_rms_100ms == pytest.approx(0.002, abs=1e-6)
    assert s.onset_to_torque == pytest.approx(TORQUE_T - ONSET, abs=1e-6)
    assert s.detection_to_torque == pytest.approx(TORQUE_T - DET, abs=1e-6)
    assert v.false_detections["right"] == pytest.approx([FALSE_DET])
    assert v.knee is not None
    assert v.knee.first_engaged == pytest.approx(DET, abs=1e-6)
    assert v.knee.peak_measured == pytest.approx(20.0)
    assert v.safety.clean
    assert "/balance/recovery_target" in v.missing and "/left/slip_state" in v.missing
    assert any("recovery phases" in s for s in v.skipped)


def test_report_cli_writes_files(full_bag: Path, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", "--recorded", str(full_bag), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "60 ms after heel strike, 50 ms after onset" in out
    assert "1 false detection(s) at 2.200 s" in out
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["slips_detected"] == 1 and m["slips_total"] == 1
    assert m["slips"][0]["latency_from_onset"] == pytest.approx(0.05, abs=1e-6)
    assert m["plots"]["recovery phase and capture point"] is None  # topic missing
    for name in ("slip_indicator.png", "slip_distance.png", "knee_torque.png", "report.md"):
        assert (tmp_path / name).stat().st_size > 0
    assert "/balance/recovery_target" in (tmp_path / "report.md").read_text()


def test_faults_and_diagnostic_errors(tmp_path: Path) -> None:
    p = tmp_path / "fault.mcap"
    write_bag(p, fault=True, diag_error=True)
    v = evaluate_run(load_run(p))
    assert not v.safety.clean
    assert v.safety.fault_flags == 1 | 256
    assert v.safety.bad_states and v.safety.bad_states[0][1] == "FAULT"
    assert len(v.safety.diagnostic_errors) == 1  # repeated identical errors counted once
    text = "\n".join(verdict_lines(v))
    assert "STALE_COMMAND" in text and "LIMIT" in text and "IMU silent" in text
    assert "stale command" in text
    # when each flag was set: one run from 1.5 s to the last state of the bag
    ((start, end),) = v.safety.flag_spans["STALE_COMMAND"]
    assert 1.5 <= start < 1.51 and end > start + 0.1
    assert v.safety.flag_spans["LIMIT"] == v.safety.flag_spans["STALE_COMMAND"]
    assert f"STALE_COMMAND set in 1 span(s): {start:.3f}-{end:.3f} s" in text


def test_outputs_only_and_truth_from_trial(tmp_path: Path) -> None:
    rec, trial = tmp_path / "rec.mcap", tmp_path / "trial.mcap"
    write_bag(rec, truth=False)
    write_bag(trial, outputs=False)
    alone = evaluate_run(load_run(rec))
    assert alone.slips == [] and "/ground_truth/right/slip" in alone.missing
    assert "no ground truth" in verdict_lines(alone)[0]
    merged = evaluate_run(load_run(rec, trial))
    assert [s.latency_onset for s in merged.slips] == pytest.approx([DET - ONSET], abs=1e-6)


def test_truth_only_bag_never_claims_a_miss(tmp_path: Path) -> None:
    p = tmp_path / "trial.mcap"
    write_bag(p, outputs=False)
    v = evaluate_run(load_run(p))
    assert len(v.slips) == 1 and not v.slips[0].detected and v.knee is None
    assert "detection unknown" in verdict_lines(v)[0]
    assert main(["report", "--recorded", str(p), "--out", str(tmp_path / "r")]) == 0


def test_unreadable_bag(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    assert main(["report", "--recorded", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert main(["report", "--recorded", str(tmp_path / "nope.mcap"), "--out", "x"]) == 2


def test_wall_clock_device_stamps_are_not_aligned(tmp_path: Path) -> None:
    """/rokad/state stamped on the wall clock during a sim-time replay: flagged, not matched."""
    p = tmp_path / "wall.mcap"
    write_bag(p, rokad_offset=1.7e9)
    v = evaluate_run(load_run(p))
    assert v.slips[0].detected
    assert math.isnan(v.slips[0].first_knee_torque)  # torque at 1.7e9 s is not "after onset"
    assert any("time base: /rokad/state" in s for s in v.skipped)
    assert main(["report", "--recorded", str(p), "--out", str(tmp_path / "r")]) == 0


def test_knee_peak_ignores_nan_spring_torque() -> None:
    """A NaN spring torque (encoder invalid) is never reported as the peak."""
    import numpy as np
    from slip_bringup.core.evaluation import RecordedRun, knee_summary

    nan = math.nan
    state = {"t": np.array([0.0, 0.01, 0.02, 0.03]),
             "commanded_torque": np.array([0.0, nan, 12.0, -20.0]),
             "spring_torque": np.array([nan, 3.0, -9.5, nan]),
             "state": np.array([1.0, 2.0, 2.0, 2.0])}
    k = knee_summary(RecordedRun(tables={"rokad_state": state}))
    assert k is not None
    assert (k.peak_commanded, k.peak_commanded_t) == (-20.0, 0.03)
    assert (k.peak_measured, k.peak_measured_t) == (-9.5, 0.02)
    all_nan = dict(state, spring_torque=np.full(4, nan))
    k = knee_summary(RecordedRun(tables={"rokad_state": all_nan}))
    assert k is not None and math.isnan(k.peak_measured)
