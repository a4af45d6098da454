"""Evaluation of one recorded pipeline run against the simulator's ground truth (no ROS).

``slip_eval report`` reads a bag recorded by ``slip_bag record --all`` while a gait_sim trial
was replayed through the whole graph; :mod:`slip_bringup.slip_eval` turns its messages into
the columnar :class:`RecordedRun` below and this module computes the verdict: per true slip
(ground-truth ``SLIP_ONSET`` of ``/ground_truth/{side}/gait_event``) the true heel strike, the
pipeline's detection (``SlipState.detection_stamp``), the latencies from the heel strike and
from the true onset, estimated (EKF, (5.5)) vs true slip distance, the recovery phases of
``/balance/recovery_target`` (Fig. 4.2 / ch. 6 S1..S4), the knee assist timeline
(``/rokad/assist_command`` and ``/rokad/state``) and any safety event, fault flag or
diagnostic ERROR.

Time base: header stamps in seconds (sim time on replay), never the bag's log time.
Every section is optional: a topic missing from the bag is listed in
:attr:`RecordedRun.missing` and the sections that need it are skipped, never an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Table = dict[str, FloatArray]
"""Columnar data of one topic: ``t`` (header stamp [s]) plus one array per field."""

SIDES = ("left", "right")
HEEL_STRIKE, HEEL_OFF, TOE_OFF, SLIP_ONSET, SLIP_END = 1, 2, 3, 4, 5
EVENT_NAMES = {HEEL_STRIKE: "heel strike", HEEL_OFF: "heel off", TOE_OFF: "toe off",
               SLIP_ONSET: "slip onset", SLIP_END: "slip end"}
PHASE_NAMES = {0: "unknown", 1: "S1", 2: "S2", 3: "S3", 4: "S4"}
ROKAD_STATE_NAMES = {0: "DISARMED", 1: "ARMED", 2: "ASSISTING", 3: "FAULT", 4: "ESTOP"}
FAULT_BITS = {1: "STALE_COMMAND", 2: "STALE_STATUS", 4: "CRC", 8: "COUNTER", 16: "CAN_ERROR",
              32: "BUS_OFF", 64: "DEVICE", 128: "ESTOP", 256: "LIMIT", 512: "BAD_COMMAND"}
DIAG_ERROR = 2
MATCH_BEFORE = 0.03
"""[s] a detection this long before a true heel strike still belongs to its stance."""
MATCH_AFTER = 0.45
"""[s] ... and up to this long after it (the 400 ms slip window plus margin)."""
SLIP_WINDOW = 0.4
"""[s] true slip distance = max |x_s| within this window after the heel strike."""
TORQUE_ON = 1.0
"""[N m] |torque| above this counts as "torque at the knee"."""


def topic_names() -> dict[str, str]:
    """Topic of every section key (``slip_state/left`` -> ``/left/slip_state``)."""
    out: dict[str, str] = {}
    for s in SIDES:
        out[f"gt_slip/{s}"] = f"/ground_truth/{s}/slip"
        out[f"gt_event/{s}"] = f"/ground_truth/{s}/gait_event"
        out[f"gt_contact/{s}"] = f"/ground_truth/{s}/contact"
        out[f"gait_event/{s}"] = f"/{s}/gait_event"
        out[f"slip_state/{s}"] = f"/{s}/slip_state"
        out[f"contact_patch/{s}"] = f"/{s}/contact_patch"
    out["gt_body"] = "/ground_truth/body"
    out["recovery"] = "/balance/recovery_target"
    out["assist"] = "/rokad/assist_command"
    out["rokad_state"] = "/rokad/state"
    out["joint_states"] = "/rokad/joint_states"
    out["diagnostics"] = "/diagnostics"
    return out


@dataclass
class DiagnosticEntry:
    """One non-OK status of a DiagnosticArray."""

    t: float
    level: int
    name: str
    message: str
    count: int = 0  # ERROR reports of this status name (set by safety_summary)


@dataclass
class RecordedRun:
    """What a recorded bag holds, by section key of :func:`topic_names`.

    ``tables[key]`` is a :data:`Table`; event topics (``gt_event/*``, ``gait_event/*``) have
    columns ``t`` and ``event``. ``rokad_events`` are the distinct ``last_safety_event``
    strings of /rokad/state with their first stamp.
    """

    tables: dict[str, Table] = field(default_factory=dict)
    diagnostics: list[DiagnosticEntry] = field(default_factory=list)
    diagnostics_seen: int = 0
    rokad_events: list[tuple[float, str]] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    source: str = ""

    def has(self, key: str) -> bool:
        """The section exists with at least one row."""
        tab = self.tables.get(key)
        return tab is not None and len(tab.get("t", ())) > 0


def table(rows: list[dict[str, float]]) -> Table:
    """Rows of equal keys to a :data:`Table` (empty dict for no rows)."""
    if not rows:
        return {}
    return {k: np.array([r[k] for r in rows], dtype=np.float64) for k in rows[0]}


# ------------------------------------------------------------------------------------- slips
@dataclass
class SlipVerdict:
    """One true slip of one leg and what the pipeline made of it."""

    side: str
    heel_strike: float
    onset: float
    true_distance: float
    detection: float = math.nan
    detection_heel_strike: float = math.nan
    estimated_distance: float = math.nan
    xs_rms_100ms: float = math.nan
    first_knee_torque: float = math.nan
    first_knee_torque_after_detection: float = math.nan
    scored: bool = False  # the bag has this leg's SlipState: detection known

    @property
    def detected(self) -> bool:
        """The pipeline detected this slip."""
        return math.isfinite(self.detection)

    @property
    def latency_heel_strike(self) -> float:
        """[s] detection minus true heel strike (NaN if missed)."""
        return self.detection - self.heel_strike

    @property
    def latency_onset(self) -> float:
        """[s] detection minus true slip onset (NaN if missed)."""
        return self.detection - self.onset

    @property
    def onset_to_torque(self) -> float:
        """[s] true onset to the first knee torque (NaN if none)."""
        return self.first_knee_torque - self.onset

    @property
    def detection_to_torque(self) -> float:
        """[s] detection to the first knee torque after it (NaN if none or missed)."""
        return self.first_knee_torque_after_detection - self.detection


def events_of(tab: Table | None, kind: int) -> list[float]:
    """Stamps of one event kind of an event table, sorted."""
    if not tab or "event" not in tab:
        return []
    return sorted(float(t) for t, e in zip(tab["t"], tab["event"], strict=True) if int(e) == kind)


def detections_of(tab: Table | None) -> list[tuple[float, float]]:
    """(heel strike stamp, first detection stamp) of every detected stance of a SlipState table.

    A stance counts once: the first sample with ``slip_detected`` set and a non-zero
    ``detection_stamp`` gives it.
    """
    if not tab or "detection_stamp" not in tab:
        return []
    out: list[tuple[float, float]] = []
    seen: set[float] = set()
    for det, hs, flag in zip(tab["detection_stamp"], tab["heel_strike_stamp"],
                             tab["slip_detected"], strict=True):
        if flag > 0.5 and det > 0.0 and float(det) not in seen:
            seen.add(float(det))
            out.append((float(hs), float(det)))
    return out


def true_slips(run: RecordedRun, side: str) -> list[SlipVerdict]:
    """The true slips of one leg: first ``SLIP_ONSET`` after each true heel strike."""
    ev = run.tables.get(f"gt_event/{side}")
    hs_list = events_of(ev, HEEL_STRIKE)
    onsets = events_of(ev, SLIP_ONSET)
    gt = run.tables.get(f"gt_slip/{side}")
    out: list[SlipVerdict] = []
    for i, hs in enumerate(hs_list):
        nxt = hs_list[i + 1] if i + 1 < len(hs_list) else math.inf
        ons = [t for t in onsets if hs - 1e-3 <= t < min(nxt, hs + SLIP_WINDOW)]
        if not ons:
            continue
        dist = math.nan
        if gt:
            m = (gt["t"] >= hs) & (gt["t"] <= min(hs + SLIP_WINDOW, nxt))
            if m.any():
                dist = float(np.max(np.abs(gt["x_s"][m])))
        out.append(SlipVerdict(side, hs, ons[0], dist))
    # slip onsets without a recorded heel strike (bag cut): heel strike unknown
    for t in onsets:
        if not any(abs(t - v.onset) < 1e-9 for v in out):
            out.append(SlipVerdict(side, math.nan, t, math.nan))
    return sorted(out, key=lambda v: v.onset)


def match_detections(run: RecordedRun, side: str, slips: list[SlipVerdict]) -> list[float]:
    """Fill the detection fields of ``slips``; returns the unmatched (false) detection stamps."""
    dets = detections_of(run.tables.get(f"slip_state/{side}"))
    false: list[float] = []
    for s in slips:
        s.scored = True
    for det_hs, det in dets:
        cands = [s for s in slips if math.isfinite(s.heel_strike)
                 and s.heel_strike - MATCH_BEFORE <= det <= s.heel_strike + MATCH_AFTER]
        if not cands:
            false.append(det)
            continue
        s = min(cands, key=lambda c: abs(c.heel_strike - det_hs))
        if not s.detected:
            s.detection, s.detection_heel_strike = det, det_hs
    ss = run.tables.get(f"slip_state/{side}")
    gt = run.tables.get(f"gt_slip/{side}")
    for s in slips:
        if not ss or not math.isfinite(s.heel_strike):
            continue
        m = (ss["t"] >= s.heel_strike) & (ss["t"] <= s.heel_strike + SLIP_WINDOW)
        if ss.get("ekf_active") is not None:
            m &= ss["ekf_active"] > 0.5
        if m.any():
            s.estimated_distance = float(np.max(np.abs(ss["x_s"][m])))
        if gt and len(gt["t"]) > 1:
            m100 = m & (ss["t"] <= s.heel_strike + 0.1)
            if m100.sum() >= 5:
                err = ss["x_s"][m100] - np.interp(ss["t"][m100], gt["t"], gt["x_s"])
                s.xs_rms_100ms = float(np.sqrt(np.mean(err**2)))
    return false


# ----------------------------------------------------------------------------- recovery/knee
def phase_timeline(tab: Table | None) -> list[tuple[float, str]]:
    """(stamp, phase name) at every change of RecoveryTarget.phase."""
    if not tab or "phase" not in tab:
        return []
    out: list[tuple[float, str]] = []
    last = -1
    for t, p in zip(tab["t"], tab["phase"], strict=True):
        if int(p) != last:
            last = int(p)
            out.append((float(t), PHASE_NAMES.get(last, str(last))))
    return out


def first_above(t: FloatArray, v: FloatArray, threshold: float, after: float = -math.inf) -> float:
    """First stamp at or after ``after`` where |v| exceeds ``threshold`` (NaN if none)."""
    m = (np.abs(v) > threshold) & (t >= after) & np.isfinite(v)
    idx = np.flatnonzero(m)
    return float(t[idx[0]]) if len(idx) else math.nan


@dataclass
class KneeSummary:
    """Assist torque timeline."""

    first_engaged: float = math.nan  # first AssistCommand in MODE_IMPEDANCE with authority
    first_commanded: float = math.nan  # first |RokadState.commanded_torque| > TORQUE_ON
    first_measured: float = math.nan  # first |spring torque| > TORQUE_ON
    peak_commanded: float = math.nan
    peak_commanded_t: float = math.nan
    peak_measured: float = math.nan
    peak_measured_t: float = math.nan
    assist_phases: list[tuple[float, int]] = field(default_factory=list)
    states: list[tuple[float, str]] = field(default_factory=list)


def knee_summary(run: RecordedRun) -> KneeSummary | None:
    """Knee assist timeline from /rokad/assist_command, /rokad/state, /rokad/joint_states."""
    if not (run.has("assist") or run.has("rokad_state") or run.has("joint_states")):
        return None
    k = KneeSummary()
    a = run.tables.get("assist")
    if a and len(a["t"]):
        # a zero-authority standby (clutch pre-engaged, K = B = tau_ff = 0, phase NONE) is not
        # an engaged assist
        authority = ((a["assist_phase"] > 0.5) | (np.abs(a["feedforward_torque"]) > 0.0)
                     | (a["stiffness"] > 0.0))
        eng = np.flatnonzero((a["mode"] > 0.5) & authority)
        if len(eng):
            k.first_engaged = float(a["t"][eng[0]])
        last = -1
        for t, ph in zip(a["t"], a["assist_phase"], strict=True):
            if int(ph) != last:
                last = int(ph)
                k.assist_phases.append((float(t), last))
    st = run.tables.get("rokad_state")
    if st and len(st["t"]):
        k.first_commanded = first_above(st["t"], st["commanded_torque"], TORQUE_ON)
        i = _peak_index(st["commanded_torque"])
        if i is not None:
            k.peak_commanded = float(st["commanded_torque"][i])
            k.peak_commanded_t = float(st["t"][i])
        last = -1
        for t, s in zip(st["t"], st["state"], strict=True):
            if int(s) != last:
                last = int(s)
                k.states.append((float(t), ROKAD_STATE_NAMES.get(last, str(last))))
    meas = None
    if st and len(st["t"]):
        meas = (st["t"], st["spring_torque"])
    elif run.has("joint_states"):
        js = run.tables["joint_states"]
        meas = (js["t"], js["effort"])
    if meas is not None:
        k.first_measured = first_above(meas[0], meas[1], TORQUE_ON)
        i = _peak_index(meas[1])
        if i is not None:
            k.peak_measured, k.peak_measured_t = float(meas[1][i]), float(meas[0][i])
    return k


def _peak_index(values: np.ndarray) -> int | None:
    """Index of the largest finite ``|value|`` (None when no value is finite).

    A device reports NaN spring torque while its encoder is invalid; ``np.argmax`` would
    return such a sample as the peak.
    """
    mag = np.abs(np.asarray(values, dtype=float))
    finite = np.isfinite(mag)
    if not finite.any():
        return None
    return int(np.argmax(np.where(finite, mag, -1.0)))


def fault_names(flags: int) -> list[str]:
    """Names of the FAULT_* bits set in ``flags``."""
    return [n for b, n in FAULT_BITS.items() if flags & b]


@dataclass
class SafetySummary:
    """Safety events, fault flags and diagnostic errors of a run."""

    fault_flags: int = 0
    fault_first: float = math.nan
    #: per FAULT_* name, the (start, end) stamps of the /rokad/state runs with that bit set
    flag_spans: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    bad_states: list[tuple[float, str]] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    diagnostic_errors: list[DiagnosticEntry] = field(default_factory=list)

    @property
    def clean(self) -> bool:
        """No fault, no FAULT/ESTOP state and no diagnostic ERROR."""
        return not (self.fault_flags or self.bad_states or self.diagnostic_errors)


def safety_summary(run: RecordedRun) -> SafetySummary:
    """OR of the fault flags, FAULT/ESTOP states, safety events and diagnostic ERRORs."""
    s = SafetySummary()
    st = run.tables.get("rokad_state")
    if st and len(st["t"]):
        flags = st["fault_flags"].astype(np.int64)
        nz = np.flatnonzero(flags)
        if len(nz):
            s.fault_flags = int(np.bitwise_or.reduce(flags))
            s.fault_first = float(st["t"][nz[0]])
            t = st["t"]
            for bit, name in FAULT_BITS.items():
                on = (flags & bit) != 0
                if on.any():
                    edges = np.flatnonzero(np.diff(np.r_[0, on.astype(np.int8), 0]))
                    s.flag_spans[name] = [(float(t[a]), float(t[b - 1]))
                                          for a, b in zip(edges[::2], edges[1::2], strict=True)]
        bad = np.flatnonzero(st["state"] >= 3)
        if len(bad):
            s.bad_states.append((float(st["t"][bad[0]]),
                                 ROKAD_STATE_NAMES.get(int(st["state"][bad[0]]), "?")))
    # the driver's initial safe state ("boot: ...") is not an event of the run
    s.events = [e for e in run.rokad_events if e[1] and not e[1].startswith("boot")]
    # one entry per status name (its first ERROR), with the number of ERROR reports: a node
    # repeating an error at 1 Hz counts once
    first: dict[str, DiagnosticEntry] = {}
    for d in run.diagnostics:
        if d.level >= DIAG_ERROR:
            if d.name not in first:
                first[d.name] = DiagnosticEntry(d.t, d.level, d.name, d.message)
                s.diagnostic_errors.append(first[d.name])
            first[d.name].count += 1
    return s


def foreign_time_base(run: RecordedRun, tolerance: float = 600.0) -> dict[str, float]:
    """Sections whose stamps are not in the time base of the slip topics (offset [s]).

    The reference is the median stamp of the ground-truth and SlipState tables; a table
    whose median is more than ``tolerance`` away (e.g. wall-clock stamps of a node that runs
    without ``use_sim_time`` during a sim-time replay) cannot be aligned with the slips.
    """
    ref = [run.tables[k]["t"] for k in run.tables
           if k.startswith(("gt_slip", "gt_event", "slip_state")) and run.has(k)]
    if not ref:
        return {}
    t_ref = float(np.median(np.concatenate(ref)))
    out: dict[str, float] = {}
    for key in ("recovery", "assist", "rokad_state", "joint_states"):
        if run.has(key):
            off = float(np.median(run.tables[key]["t"])) - t_ref
            if abs(off) > tolerance:
                out[key] = off
    return out


# ----------------------------------------------------------------------------------- verdict
@dataclass
class Verdict:
    """Everything ``slip_eval report`` prints and writes."""

    slips: list[SlipVerdict]
    false_detections: dict[str, list[float]]
    phases: list[tuple[float, str]]
    knee: KneeSummary | None
    safety: SafetySummary
    missing: list[str]
    skipped: list[str]


def evaluate_run(run: RecordedRun) -> Verdict:
    """The verdict of a recorded run (sections without their topics are skipped)."""
    skipped: list[str] = []
    slips: list[SlipVerdict] = []
    false: dict[str, list[float]] = {}
    for side in SIDES:
        if not run.has(f"gt_event/{side}"):
            skipped.append(f"{side} slips: no /ground_truth/{side}/gait_event")
            continue
        sl = true_slips(run, side)
        if run.has(f"slip_state/{side}"):
            false[side] = match_detections(run, side, sl)
        else:
            skipped.append(f"{side} detection: no /{side}/slip_state")
        slips += sl
    slips.sort(key=lambda v: v.onset)
    knee = knee_summary(run)
    foreign = foreign_time_base(run)
    for key, off in foreign.items():
        skipped.append(f"time base: {topic_names()[key]} stamps are {off:+.0f} s away from the "
                       "sim time of the slip topics (a node without use_sim_time?): not "
                       "aligned with the slips")
    if knee is None:
        skipped.append("knee assist: no /rokad/assist_command, /rokad/state or joint_states")
    else:
        st = run.tables.get("rokad_state") if "rokad_state" not in foreign else None
        js = run.tables.get("joint_states") if "joint_states" not in foreign else None
        meas = (st["t"], st["spring_torque"]) if st else (js["t"], js["effort"]) if js else None
        for s in slips:
            if meas is not None:
                s.first_knee_torque = first_above(meas[0], meas[1], TORQUE_ON, after=s.onset)
                if s.detected:
                    s.first_knee_torque_after_detection = first_above(
                        meas[0], meas[1], TORQUE_ON, after=s.detection)
    phases = phase_timeline(run.tables.get("recovery"))
    if not run.has("recovery"):
        skipped.append("recovery phases: no /balance/recovery_target")
    return Verdict(slips, false, phases, knee, safety_summary(run), list(run.missing), skipped)


def _ms(x: float) -> str:
    return f"{x * 1e3:.0f} ms" if math.isfinite(x) else "n/a"


def _mm(x: float) -> str:
    return f"{x * 1e3:.1f} mm" if math.isfinite(x) else "n/a"


def _s(x: float) -> str:
    return f"{x:.3f} s" if math.isfinite(x) else "n/a"


def verdict_lines(v: Verdict) -> list[str]:
    """The short stdout verdict."""
    out: list[str] = []
    if not v.slips:
        out.append("no true slip in the ground truth" if not any(
            "slips:" in s for s in v.skipped) else "no ground truth: slips not scored")
    for s in v.slips:
        det = (f"detected at {_s(s.detection)}: {_ms(s.latency_heel_strike)} after heel strike, "
               f"{_ms(s.latency_onset)} after onset" if s.detected
               else "NOT DETECTED" if s.scored else "detection unknown (no slip_state)")
        out.append(f"{s.side} slip: heel strike {_s(s.heel_strike)}, true onset {_s(s.onset)}, "
                   f"{det}; slip distance est {_mm(s.estimated_distance)} vs true "
                   f"{_mm(s.true_distance)}")
        if math.isfinite(s.first_knee_torque):
            out.append(f"  knee torque > {TORQUE_ON:.0f} N m at {_s(s.first_knee_torque)} "
                       f"({_ms(s.onset_to_torque)} after onset, "
                       f"{_ms(s.detection_to_torque)} after the detection)")
    for side, f in v.false_detections.items():
        if f:
            out.append(f"{side}: {len(f)} false detection(s) at "
                       + ", ".join(f"{t:.3f} s" for t in f[:5]))
    if v.phases:
        out.append("recovery phases: " + " -> ".join(f"{p}@{t:.3f}" for t, p in v.phases[:12])
                   + (" ..." if len(v.phases) > 12 else ""))
    k = v.knee
    if k is not None:
        out.append(f"assist: first engaged command {_s(k.first_engaged)}, commanded torque from "
                   f"{_s(k.first_commanded)}, knee torque from {_s(k.first_measured)}; peak "
                   f"commanded {k.peak_commanded:+.1f} N m at {_s(k.peak_commanded_t)}, peak "
                   f"measured {k.peak_measured:+.1f} N m at {_s(k.peak_measured_t)}"
                   if math.isfinite(k.peak_measured) or math.isfinite(k.peak_commanded)
                   else f"assist: first engaged command {_s(k.first_engaged)}, no device state")
        if k.states:
            out.append("rokad states: " + " -> ".join(f"{n}@{t:.3f}" for t, n in k.states[:8]))
    sf = v.safety
    if sf.clean and not sf.events:
        out.append("safety: no fault, no safety event, no diagnostic ERROR")
    else:
        if sf.fault_flags:
            out.append(f"safety: fault flags {sf.fault_flags:#x} "
                       f"({', '.join(fault_names(sf.fault_flags))}) from {_s(sf.fault_first)}")
            for name, spans in sf.flag_spans.items():
                shown = ", ".join(f"{a:.3f}-{b:.3f} s" for a, b in spans[:3])
                out.append(f"  {name} set in {len(spans)} span(s): {shown}"
                           + (" ..." if len(spans) > 3 else "")
                           + f" ({sum(b - a for a, b in spans):.3f} s in all)")
        for t, n in sf.bad_states:
            out.append(f"safety: device {n} at {_s(t)}")
        for t, e in sf.events[:5]:
            out.append(f"safety event at {_s(t)}: {e}")
        for d in sf.diagnostic_errors[:8]:
            out.append(f"diagnostic ERROR at {_s(d.t)}: {d.name}: {d.message}"
                       + (f" ({d.count} ERROR reports)" if d.count > 1 else ""))
    if v.missing:
        out.append(f"missing topics ({len(v.missing)}): " + ", ".join(v.missing))
    for sk in v.skipped:
        out.append(f"skipped: {sk}")
    return out


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def verdict_metrics(v: Verdict) -> dict[str, Any]:
    """Machine-readable metrics (NaN as null)."""
    slips = [{
        "side": s.side, "heel_strike": _num(s.heel_strike), "onset": _num(s.onset),
        "detected": s.detected, "detection": _num(s.detection),
        "latency_from_heel_strike": _num(s.latency_heel_strike),
        "latency_from_onset": _num(s.latency_onset),
        "true_distance": _num(s.true_distance), "estimated_distance": _num(s.estimated_distance),
        "xs_rms_100ms": _num(s.xs_rms_100ms), "first_knee_torque": _num(s.first_knee_torque),
        "onset_to_knee_torque": _num(s.onset_to_torque),
        "detection_to_knee_torque": _num(s.detection_to_torque),
    } for s in v.slips]
    k = v.knee
    knee = None if k is None else {
        "first_engaged": _num(k.first_engaged), "first_commanded": _num(k.first_commanded),
        "first_measured": _num(k.first_measured), "peak_commanded": _num(k.peak_commanded),
        "peak_commanded_t": _num(k.peak_commanded_t), "peak_measured": _num(k.peak_measured),
        "peak_measured_t": _num(k.peak_measured_t),
        "states": [[t, n] for t, n in k.states],
        "assist_phases": [[t, p] for t, p in k.assist_phases],
    }
    sf = v.safety
    return {
        "slips": slips,
        "slips_detected": sum(1 for s in v.slips if s.detected),
        "slips_total": len(v.slips),
        "false_detections": {k_: list(f) for k_, f in v.false_detections.items()},
        "recovery_phases": [[t, p] for t, p in v.phases],
        "knee": knee,
        "safety": {
            "clean": sf.clean, "fault_flags": sf.fault_flags,
            "fault_names": fault_names(sf.fault_flags), "fault_first": _num(sf.fault_first),
            "bad_states": [[t, n] for t, n in sf.bad_states],
            "events": [[t, e] for t, e in sf.events],
            "diagnostic_errors": [{"t": d.t, "name": d.name, "message": d.message,
                                   "count": d.count}
                                  for d in sf.diagnostic_errors],
        },
        "missing_topics": v.missing,
        "skipped_sections": v.skipped,
    }
