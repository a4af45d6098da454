"""One leg's slip detector: gait events, v_x^Hip, EKF and slip indicator (seed Fig. 5.3).

:class:`LegSlipDetector` takes one :class:`LegSample` (the five IMUs of a leg in the LegImu
segment frames) per call and returns a :class:`SlipOutput` (the SlipState fields) plus any
gait events. :func:`replay` runs it over arrays (bags, simulations, tests).

Flow (Fig. 5.3): a heel strike (first shank-rate peak after swing, confirmed ``debounce``
later) starts the EKF at the heel-strike sample with q1^0, q2^0 from the tilt filters and
v_x^Hip from the previous non-slip stance; the samples since the heel strike are replayed
from a short buffer, so nothing between the heel strike and its confirmation is lost. Inside
the stance window (heel strike .. heel off) each sample tests S_I >= S_s; the first success
is the detection (stamped with the sample at which it is known, never earlier). The detection
flag stays set and the EKF runs ``hold_time`` (400 ms) after it; without a detection the EKF
stops at heel off and that stance's (5.9) average (xdot_s = 0) becomes the new v_x^Hip.

Bad input: a non-finite or implausible sample is dropped (counted), a duplicate stamp is
dropped, a stamp that goes back or a gap above ``max_gap`` resets everything except v_x^Hip:
the detector then waits for the next swing, so it recovers at the next valid stance and never
detects outside one.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from slip_detection.core.config import DetectorConfig
from slip_detection.core.filters import LowPass2, RunningMedian, TiltFilter
from slip_detection.core.gait_events import (
    HEEL_OFF,
    HEEL_STRIKE,
    GaitEventData,
    GaitEventDetector,
)
from slip_detection.core.slip_ekf import SlipEKF
from slip_detection.core.slip_indicator import slip_condition, slip_indicator
from slip_detection.core.slip_model import (
    GRAVITY,
    FloatArray,
    angular_acceleration,
    foot_offset,
    foot_offset_rate,
    hip_heel_angular_acceleration,
    hip_velocity_sample,
)

#: columns of the (N, 14) arrays taken by :func:`replay` (LegImu segment frames, SI units)
COLUMNS = (
    "t",  # [s] sample time
    "w_shank",  # [rad/s] shank z rate (mean of I_s1, I_s2)
    "w_thigh",  # [rad/s] thigh z rate (mean of I_t1, I_t2)
    "w_heel",  # [rad/s] heel z rate
    "a_s1x", "a_s1y", "a_s2x", "a_s2y",  # [m/s^2] shank specific forces
    "a_t1x", "a_t1y", "a_t2x", "a_t2y",  # [m/s^2] thigh specific forces
    "a_hx", "a_hy",  # [m/s^2] heel specific force
)
MAX_RATE = 50.0  # [rad/s] a gyro beyond this is a sensor fault
MAX_ACCEL = 400.0  # [m/s^2] an accelerometer beyond this is a sensor fault


@dataclass(slots=True)
class LegSample:
    """One leg's IMU data at one sample time (see :data:`COLUMNS`)."""

    t: float
    w_shank: float
    w_thigh: float
    w_heel: float
    a_s1x: float
    a_s1y: float
    a_s2x: float
    a_s2y: float
    a_t1x: float
    a_t1y: float
    a_t2x: float
    a_t2y: float
    a_hx: float
    a_hy: float

    def is_valid(self) -> bool:
        """All values finite and physically plausible."""
        rates = (self.w_shank, self.w_thigh, self.w_heel)
        accs = (self.a_s1x, self.a_s1y, self.a_s2x, self.a_s2y, self.a_t1x, self.a_t1y,
                self.a_t2x, self.a_t2y, self.a_hx, self.a_hy)
        return (
            math.isfinite(self.t)
            and all(math.isfinite(v) and abs(v) <= MAX_RATE for v in rates)
            and all(math.isfinite(v) and abs(v) <= MAX_ACCEL for v in accs)
        )


@dataclass(slots=True)
class SlipOutput:
    """Per-sample result (the fields of slip_msgs/SlipState, SI, stamps in s, NaN = none)."""

    t: float
    in_stance: bool
    ekf_active: bool
    slip_indicator: float
    slip_threshold: float
    slip_detected: bool
    detection_stamp: float
    heel_strike_stamp: float
    time_since_heel_strike: float
    x_s: float
    xdot_s: float
    q1: float
    q2: float
    covariance: FloatArray
    v_hip: float
    theta_hh_ddot: float
    heel_acceleration: float


@dataclass(slots=True)
class DetectorCounters:
    """Counters for diagnostics."""

    samples: int = 0
    invalid_samples: int = 0
    duplicate_stamps: int = 0
    time_jumps: int = 0
    gaps: int = 0
    gate_rejects: int = 0
    gate_recoveries: int = 0  # updates forced through the gate (ekf.gate_recovery_time)
    heel_strikes: int = 0
    heel_offs: int = 0
    detections: int = 0
    slide_detections: int = 0  # detections by the EKF slide rule (S_I not yet over S_s)
    v_hip_updates: int = 0


@dataclass(slots=True)
class _Buffered:
    t: float
    dt: float
    w_s: float
    w_t: float
    w_h: float
    alpha_s: float
    alpha_t: float
    a_hx_ekf: float
    a_hx_ind: float
    thdd: float
    q1_tilt: float
    q2_tilt: float
    psi_tilt: float


@dataclass(slots=True)
class _Stance:
    """Per-stance bookkeeping."""

    t_hs: float = math.nan
    psi_0: float = 0.0
    psi_rel: float = 0.0
    q1: float = 0.0
    q2: float = 0.0
    v_sum: float = 0.0
    v_n: int = 0
    detection_t: float = math.nan
    slide_since: float = math.nan  # first sample of the current EKF slide (slide rule)
    #: (5.9) hip-velocity samples of this stance by sample index since heel strike
    v_samples: list[float] = field(default_factory=list)


_NAN_COV = np.full(16, math.nan)
_STAMP_TOLERANCE = 1e-9  # [s] float roundoff of stamp differences (ns resolution)


class LegSlipDetector:
    """Streaming slip detector of one leg (events + EKF + indicator)."""

    def __init__(self, cfg: DetectorConfig) -> None:
        """Create the detector; it waits for a swing before any stance."""
        self.cfg = cfg
        self.counters = DetectorCounters()
        self.events = GaitEventDetector(cfg.events)
        self.ekf = SlipEKF(cfg.geometry, cfg.ekf)
        tau = cfg.tilt_time_constant
        self._tilt_shank = TiltFilter(tau)
        self._tilt_thigh = TiltFilter(tau)
        self._tilt_heel = TiltFilter(tau, heel=True)
        self._lp_heel = LowPass2(cfg.indicator.cutoff_hz, cfg.sample_rate_hz)
        self._lp_thigh = LowPass2(cfg.indicator.cutoff_hz, cfg.sample_rate_hz)
        n_med = round(cfg.indicator.median_window * cfg.sample_rate_hz)
        self._med_heel = RunningMedian(n_med)
        self._med_thigh = RunningMedian(n_med)
        depth = math.ceil((cfg.events.debounce + 0.05) * cfg.sample_rate_hz) + 8
        self._buffer: deque[_Buffered] = deque(maxlen=depth)
        self.v_hip = cfg.ekf.v_hip_default
        self.v_hip_from_walking = False
        #: hip-velocity profile over the sample index since heel strike and its running
        #: integral (``ekf.v_hip_profile``); empty = constant v_hip
        self.v_profile: list[float] = []
        self._v_travel: list[float] = []
        self._period = 1.0 / cfg.sample_rate_hz
        self._stance = _Stance()
        self._detected = False
        self.last_t = math.nan
        self.last_detection_t = math.nan

    def reset(self) -> None:
        """Forget the gait state and the filters (keeps v_x^Hip and the counters)."""
        self.events.reset()
        self.ekf.stop()
        for tilt in (self._tilt_shank, self._tilt_thigh, self._tilt_heel):
            tilt.reset()
        self._lp_heel.reset()
        self._lp_thigh.reset()
        self._med_heel.reset()
        self._med_thigh.reset()
        self._buffer.clear()
        self._stance = _Stance()
        self._detected = False
        self.last_t = math.nan

    # ------------------------------------------------------------------ per sample
    def process(self, s: LegSample) -> tuple[SlipOutput | None, list[GaitEventData]]:
        """Process one sample; None for a dropped sample (invalid or duplicate stamp)."""
        c = self.counters
        if not s.is_valid():
            c.invalid_samples += 1
            return None, []
        dt = 0.0
        if not math.isnan(self.last_t):
            dt = s.t - self.last_t
            if dt == 0.0:
                c.duplicate_stamps += 1
                return None, []
            if dt < 0.0:
                c.time_jumps += 1
                self.reset()
                dt = 0.0
            elif dt > self.cfg.max_gap:
                c.gaps += 1
                self.reset()
                dt = 0.0
        self.last_t = s.t
        c.samples += 1
        b = self._derive(s, dt)
        self._buffer.append(b)
        ev_det = self.events
        touchdown_before = ev_det.touchdown_stamp
        events = ev_det.update(s.t, dt, b.w_s, b.w_h, s.a_hx, s.a_hy)
        for ev in events:
            if ev.kind == HEEL_STRIKE:
                self._start_stance(ev.stamp)
            elif ev.kind == HEEL_OFF:
                c.heel_offs += 1
        touchdown = ev_det.touchdown_stamp
        if (not math.isnan(touchdown) and math.isnan(touchdown_before)
                and not events and math.isnan(self._stance.detection_t)):
            # the foot landed after a terminal-swing shank peak: restart at the touchdown
            self._start_stance(touchdown, count=False)
            return self._output(b), events
        if not math.isnan(self._stance.t_hs) and not events_has(events, HEEL_STRIKE):
            self._stance_step(b, s.t)
        self._end_of_sample(s.t, events)
        return self._output(b), events

    def _derive(self, s: LegSample, dt: float) -> _Buffered:
        geo = self.cfg.geometry
        ind = self.cfg.indicator
        w_s, w_t, w_h = s.w_shank, s.w_thigh, s.w_heel
        q1 = self._tilt_shank.update(dt, w_s, 0.5 * (s.a_s1x + s.a_s2x), 0.5 * (s.a_s1y + s.a_s2y))
        q2 = self._tilt_thigh.update(dt, w_t, 0.5 * (s.a_t1x + s.a_t2x), 0.5 * (s.a_t1y + s.a_t2y))
        psi = self._tilt_heel.update(dt, w_h, s.a_hx, s.a_hy)
        # (5.8) assumes a flat foot; the EKF output y1 removes gravity along the tilted foot
        a_hx_comp = s.a_hx + GRAVITY * math.sin(psi)
        a_hx = s.a_hx
        a_t1y = s.a_t1y
        if ind.gravity_compensation:
            a_hx = a_hx_comp
            a_t1y += GRAVITY * math.sin(q2)
        a_hx_f = self._lp_heel(self._med_heel(a_hx))
        a_t1y_f = self._lp_thigh(self._med_thigh(a_t1y))
        return _Buffered(
            t=s.t, dt=dt, w_s=w_s, w_t=w_t, w_h=w_h,
            alpha_s=angular_acceleration(s.a_s1y, s.a_s2y, geo.d_s),
            alpha_t=angular_acceleration(s.a_t1y, s.a_t2y, geo.d_t),
            a_hx_ekf=a_hx_comp, a_hx_ind=a_hx_f,
            thdd=hip_heel_angular_acceleration(a_t1y_f, a_hx_f, geo.l_hh),
            q1_tilt=q1, q2_tilt=q2, psi_tilt=psi,
        )

    def _start_stance(self, t_hs: float, count: bool = True) -> None:
        """Heel strike at t_hs: start the EKF there and replay the buffered samples."""
        if count:
            self.counters.heel_strikes += 1
        start = None
        for b in self._buffer:
            if b.t >= t_hs:
                start = b
                break
        if start is None:  # cannot happen with a buffer longer than the debounce
            return
        st = _Stance(t_hs=t_hs, psi_0=start.psi_tilt, q1=start.q1_tilt, q2=start.q2_tilt)
        self._stance = st
        self._detected = False
        self.ekf.start(start.q1_tilt, start.q2_tilt, self.v_hip)
        now = self._buffer[-1].t
        first = True
        for b in self._buffer:
            if b.t < t_hs:
                continue
            if first:
                self._stance_step(b, now, dt=0.0)
                first = False
            else:
                self._stance_step(b, now)

    def _stance_step(self, b: _Buffered, now: float, dt: float | None = None) -> None:
        """One sample of the current stance: v_x^Hip average, EKF, slip test."""
        st = self._stance
        cfg = self.cfg
        geo = cfg.geometry
        step = b.dt if dt is None else dt
        st.psi_rel += b.w_h * step
        st.q1 += b.w_s * step
        st.q2 += b.w_t * step
        psi = st.psi_0 + st.psi_rel
        foot_rate = foot_offset_rate(geo, psi, b.w_h)
        in_stance = self.events.in_stance
        if in_stance and math.isnan(st.detection_t):
            elapsed = b.t - st.t_hs
            v = hip_velocity_sample(geo, st.q1, st.q2, b.w_s, b.w_t, foot_rate)
            if cfg.ekf.v_hip_window <= 0.0 or elapsed <= cfg.ekf.v_hip_window:
                st.v_sum += v
                st.v_n += 1
            if cfg.ekf.v_hip_profile:
                st.v_samples.append(v)
        if self.ekf.active:
            foot_delta = foot_offset(geo, psi) - foot_offset(geo, st.psi_0)
            v_now: float | None = None
            travel: float | None = None
            prof = self.v_profile
            if prof:
                k = round((b.t - st.t_hs) / self._period)
                if k < len(prof):
                    v_now, travel = prof[k], self._v_travel[k]
                else:  # beyond the profile: hold its last value
                    v_now = prof[-1]
                    travel = self._v_travel[-1] + v_now * (b.t - st.t_hs
                                                           - (len(prof) - 1) * self._period)
            recoveries = self.ekf.recoveries
            accepted = self.ekf.step(
                step, b.w_s, b.w_t, b.alpha_s, b.alpha_t, b.a_hx_ekf, foot_rate, foot_delta,
                v_now, travel,
            )
            if not accepted:
                self.counters.gate_rejects += 1
            self.counters.gate_recoveries += self.ekf.recoveries - recoveries
        ind = cfg.indicator
        if not in_stance or not math.isnan(st.detection_t):
            return
        # stamps are floats: 3.56 - 3.53 is 0.0299999..., which must not fall in a 30 ms
        # blanking (at 100 Hz that moved the first test by a whole sample)
        elapsed = b.t - st.t_hs + _STAMP_TOLERANCE
        # the slide rule's hold runs through the blanking (which guards S_I against the
        # impact ring of thetaddot_HH); its detection waits for the blanking's end
        sliding = ind.slide_distance > 0.0 and self._slide(b.t, elapsed)
        if elapsed < ind.blanking_time:
            return
        if slip_condition(b.a_hx_ind, b.thdd, ind):
            self._detect(now)
        elif sliding:
            self.counters.slide_detections += 1
            self._detect(now)

    def _slide(self, t: float, elapsed: float) -> bool:
        """EKF slide rule: a forward slide of the EKF estimate, sustained (extension).

        S_I (5.12) is an exponential of thetaddot_HH, so it stays below S_s while a slide's
        hip-heel acceleration stays above gamma; slow slides pass unflagged for 100 ms and
        more although the EKF follows their x_s within millimetres. The rule flags x_s >=
        ``slide_distance`` with xdot_s >= ``slide_speed`` held for ``slide_time``, within
        ``slide_window`` of the heel strike, and only once v_x^Hip of (5.9) comes from a
        non-slip stance (the default v_x^Hip of a first stance puts the walking-speed error
        into xdot_s). Heel-strike slips are forward slides, hence the sign. The hold is
        counted on the nominal sample grid: half a sample period of tolerance, so that stamp
        jitter never costs a sample (at 100 Hz a 10 ms hold is two samples; with 0.2 ms of
        jitter their stamps can be 9.8 ms apart, and a 30 mm slide the EKF followed within
        3 mm went unflagged).
        """
        st = self._stance
        ind = self.cfg.indicator
        ekf = self.ekf
        if not (ekf.active and self.v_hip_from_walking and elapsed <= ind.slide_window):
            st.slide_since = math.nan
            return False
        x = ekf.x
        if not (x[0] >= ind.slide_distance and x[1] >= ind.slide_speed):
            st.slide_since = math.nan
            return False
        if math.isnan(st.slide_since):
            st.slide_since = t
        return t - st.slide_since + 0.5 * self._period >= ind.slide_time

    def _detect(self, now: float) -> None:
        st = self._stance
        self._detected = True
        st.detection_t = now
        self.last_detection_t = now
        self.counters.detections += 1

    def _end_of_sample(self, t: float, events: list[GaitEventData]) -> None:
        st = self._stance
        if math.isnan(st.t_hs):
            return
        stance_over = not self.events.in_stance
        if stance_over and not self._detected:
            if events_has(events, HEEL_OFF) and math.isnan(st.detection_t) and st.v_n > 10:
                v = st.v_sum / st.v_n
                if 0.0 <= v <= 4.0:
                    self.v_hip = v
                    self.v_hip_from_walking = True
                    self.counters.v_hip_updates += 1
                    if self.cfg.ekf.v_hip_profile:
                        self._update_profile(st.v_samples)
            self.ekf.stop()
            self._stance = _Stance()
        elif self._detected and t - st.detection_t > self.cfg.ekf.hold_time:
            self.ekf.stop()
            self._detected = False
            if stance_over:
                self._stance = _Stance()

    def _update_profile(self, samples: list[float]) -> None:
        """Blend this non-slip stance's (5.9) samples into the hip-velocity profile.

        The profile holds v_x^Hip per sample since heel strike (the seed's constant (5.9)
        average, resolved over the stance: the hip speed and the kinematic model's errors
        repeat from stride to stride, so the previous stance predicts the next one's
        samples better than their mean does). Samples are sample-indexed from the heel
        strike (the replayed first sample is index 0); the trapezoidal running integral
        gives the hip travel of (5.10).
        """
        if not samples:
            return
        w = self.cfg.ekf.v_hip_profile_weight
        old = self.v_profile
        new = [w * v + (1.0 - w) * old[k] if k < len(old) else v
               for k, v in enumerate(samples)]
        travel = [0.0]
        h = 0.5 * self._period
        for k in range(1, len(new)):
            travel.append(travel[-1] + h * (new[k - 1] + new[k]))
        self.v_profile = new
        self._v_travel = travel

    def _output(self, b: _Buffered) -> SlipOutput:
        st = self._stance
        ekf = self.ekf
        in_stance = self.events.in_stance
        ind = self.cfg.indicator
        if ekf.active:
            x = ekf.x
            x_s, xdot_s, q1, q2 = float(x[0]), float(x[1]), float(x[2]), float(x[3])
            cov = ekf.P.reshape(16).copy()
        else:
            x_s = xdot_s = math.nan
            q1, q2 = b.q1_tilt, b.q2_tilt
            cov = _NAN_COV
        return SlipOutput(
            t=b.t,
            in_stance=in_stance,
            ekf_active=ekf.active,
            slip_indicator=slip_indicator(b.a_hx_ind, b.thdd, ind),
            slip_threshold=ind.slip_threshold,
            slip_detected=self._detected,
            detection_stamp=st.detection_t,
            heel_strike_stamp=st.t_hs,
            time_since_heel_strike=(b.t - st.t_hs) if in_stance else math.nan,
            x_s=x_s,
            xdot_s=xdot_s,
            q1=q1,
            q2=q2,
            covariance=cov,
            v_hip=self.v_hip,
            theta_hh_ddot=b.thdd,
            heel_acceleration=b.a_hx_ind,
        )


def events_has(events: list[GaitEventData], kind: int) -> bool:
    """True if ``events`` holds an event of ``kind``."""
    return any(e.kind == kind for e in events)


@dataclass
class ReplayResult:
    """Outputs of :func:`replay`, one row per accepted sample, and the events."""

    t: FloatArray
    in_stance: FloatArray
    ekf_active: FloatArray
    slip_indicator: FloatArray
    slip_detected: FloatArray
    x_s: FloatArray
    xdot_s: FloatArray
    q1: FloatArray
    q2: FloatArray
    theta_hh_ddot: FloatArray
    heel_acceleration: FloatArray
    v_hip: FloatArray
    heel_strike_stamp: FloatArray
    events: list[GaitEventData]
    detections: list[tuple[float, float]]  # (heel strike stamp, detection stamp)
    counters: DetectorCounters


def replay(
    cfg: DetectorConfig, data: FloatArray, detector: LegSlipDetector | None = None
) -> ReplayResult:
    """Run the detector over an (N, 14) array with :data:`COLUMNS`."""
    arr = np.asarray(data, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != len(COLUMNS):
        raise ValueError(f"replay wants an (N, {len(COLUMNS)}) array, got {arr.shape}")
    det = detector if detector is not None else LegSlipDetector(cfg)
    rows: list[SlipOutput] = []
    events: list[GaitEventData] = []
    detections: list[tuple[float, float]] = []
    for row in arr.tolist():
        out, evs = det.process(LegSample(*row))
        events.extend(evs)
        if out is None:
            continue
        if out.slip_detected and (not rows or not rows[-1].slip_detected
                                  or rows[-1].detection_stamp != out.detection_stamp):
            detections.append((out.heel_strike_stamp, out.detection_stamp))
        rows.append(out)

    def col(name: str) -> FloatArray:
        return np.array([getattr(r, name) for r in rows], dtype=np.float64)

    return ReplayResult(
        t=col("t"), in_stance=col("in_stance"), ekf_active=col("ekf_active"),
        slip_indicator=col("slip_indicator"), slip_detected=col("slip_detected"),
        x_s=col("x_s"), xdot_s=col("xdot_s"), q1=col("q1"), q2=col("q2"),
        theta_hh_ddot=col("theta_hh_ddot"), heel_acceleration=col("heel_acceleration"),
        v_hip=col("v_hip"), heel_strike_stamp=col("heel_strike_stamp"),
        events=events, detections=detections, counters=det.counters,
    )
