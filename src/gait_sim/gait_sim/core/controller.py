"""Human-like gait controller of the 7-link walker (seed ch. 4.2.2, 4.3.3, 6.7).

A phase-based tracking controller in the spirit of the seed's gait-profile tracking, made
robust with SIMBICON-style balance feedback (Yin, Loken, van de Panne, SIGGRAPH 2007):

* Gait clock: the leg that struck last is the *lead* leg, its phase is φ = t_HS / T
  (T stride time at the commanded speed), the other leg's phase is φ + 0.5. The reference
  curves (knee flexion, ankle dorsiflexion, thigh pitch) are the Fourier fits to the
  Fukuchi et al. 2018 walking data (:mod:`gait_sim.core.gait_reference`).
* Stance leg: knee and ankle track the reference by joint PD; the stance hip does not track,
  it keeps the HAT upright: ``τ_hip,stance = τ_torso - τ_hip,swing`` (shared by load in double
  stance), with ``τ_torso = k_p (θ_HAT,d - θ_HAT) - k_d θ̇_HAT``.
* Swing leg: the hip tracks the *world* thigh pitch of the reference plus foot-placement
  feedback ``θ_d = θ_ref(φ) - c_d (x_COM - x_ankle,stance - d_ref) - c_v (ẋ_COM - v_d)``.
  Toe-off happens when the trailing leg's phase reaches ``toe_off_phase``; the swing ends
  at the detected heel strike (normal load) and roles swap. Over late swing the thigh
  retracts by ``retraction`` beyond the reference (swing-leg retraction), so the heel meets
  the floor slowly forwards (0.17-0.6 m/s at 1.0-1.7 m/s, a 1-2 mm heel-strike skid on the
  dry floor; fast enough that a soap-patch slip starts at the heel strike).
* Stance ankle: stiff enough (``kp_ankle``) to hold the shank over the foot in mid/late
  stance, so the heel rises and the ankle plantarflexes in push-off instead of the body
  falling onto the leading leg (which gave a ~2.3 BW impact at heel strike).
* Pre-swing (the other foot has struck, the trailing leg still on the floor): the trailing
  knee and ankle yield (``kp_knee_preswing``, ``kp_ankle_preswing``), so the weight passes to
  the leading leg during double stance instead of the two stiff legs fighting (which
  bounced the leading foot off the floor at ~10 % of stance).
* Double stance (weight-transfer law, ``ds_transfer``): after the other heel strike the
  trailing leg's toe carries a falling share of the body weight (a PI on its load, realised
  by the ankle through the Jacobian transpose), so it hands the weight over instead of
  rolling off; with the earlier swing retraction, 27.9 % double stance at 1.2 m/s (the
  seed's 28 %, ch. 4.3; docs/gait_sim.md "Double stance", session 7).
* Slip reaction (ch. 6.7): ``reaction_delay`` after the slip onset the CNS reacts: the
  slipping leg's hip extends and knee flexes to pull the foot back under the body, the
  other leg makes a fast compensatory step (late-swing targets with placement ahead of the
  COM); a too late or too weak reaction ends in a fall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gait_sim.core.gait_reference import GaitReference

try:
    from gait_sim.core import kernels
except ImportError:   # pragma: no cover - numba is a pinned dependency (Integrator checks)
    kernels = None    # type: ignore[assignment]
from gait_sim.core.multibody import FOOT, HAT, SHANK, THIGH

Array = NDArray[np.float64]
SIDES = ("left", "right")
OTHER = {"left": "right", "right": "left"}
JOINT_INDEX = {"left": (0, 1, 2), "right": (3, 4, 5)}


@dataclass(frozen=True)
class GaitParams:
    """Gains and gait shape of the controller (SI units)."""

    speed: float = 1.2                 # [m/s] commanded walking speed
    hat_lean: float = 0.04             # [rad] HAT forward lean target
    kp_torso: float = 1500.0
    kd_torso: float = 150.0
    kp_swing_hip: float = 500.0
    kd_swing_hip: float = 40.0
    kp_knee: float = 250.0             # swing knee
    kd_knee: float = 16.0              # swing knee damping (late-swing extension timing)
    kp_knee_stance: float = 2000.0
    kd_knee_stance: float = 80.0
    kp_ankle: float = 600.0            # stance ankle (controlled dorsiflexion, push-off)
    kd_ankle: float = 18.0
    kp_ankle_swing: float = 150.0
    kd_ankle_swing: float = 6.0
    c_d: float = 0.4                   # [rad/m] foot placement on COM position
    c_v: float = 0.25                  # [rad s/m] foot placement on COM velocity
    d_ref: float = 0.0                 # [m] nominal COM-ahead-of-ankle at mid-swing
    heel_strike_load: float = 30.0     # [N] normal load that marks a heel strike
    min_swing_fraction: float = 0.4   # [-] of the stride before a new heel strike counts
    toe_off_phase: float = 0.64        # [-] trailing-leg toe-off phase (<= 0: the reference's)
    reaction_delay: float = 0.2        # [s] slip onset to reaction (ch. 6.7)
    reaction_gain: float = 1.0         # [-] 0 disables the slip reaction
    max_torque: float = 300.0          # [N m] joint torque saturation
    reaction_lift_time: float = 0.06   # [s] knee-flexed lift phase of the compensatory step
    reaction_hip_torque: float = 60.0  # [N m] hip extension of the slipping leg on reaction
    reaction_knee_flexion: float = 0.15  # [rad] extra knee flexion of the slipping leg
    reaction_latch: bool = True        # the reaction follows a confirmed slip onset even when
    # the slide ended within the delay, if it slid reaction_min_slide (False: only a slip
    # still sliding after the delay gets a reaction)
    reaction_min_slide: float = 0.05   # [m] a stopped slide this long still gets its reaction
    # (slip classes: microslip < 3 cm unnoticed, slip <= 8-10 cm recovered by instinctive
    # postural control, slide > 10 cm likely loss of balance; Perkins 1978, Leamon & Li 1990)
    reaction_max_slide: float = 0.2    # [m] a slide this long at the reaction onset overwhelms
    # the response (the step comes too late, ch. 6.5 / Fig. 6.8c): no step, the slip is a fall
    step_lift_knee: float = 0.6        # [rad] swing knee flexion over the step's lift phase
    step_knee: float = 0.15            # [rad] swing knee flexion while reaching to touch down
    step_length_scale: float = 1.0     # [-] x the compensatory step length d_csl of ch. 6.4
    step_swing_time: float = 0.0       # [s] COM travel over the step in its target (Δt_2 of
    # ch. 6.5 is 0.16 s; 0: the target is d_csl beyond the lift-off point in the world, which
    # is what keeps the benchmark outcomes: 0.16 made the recovered trials fall)
    step_kp_hip: float = 900.0         # [N m/rad] swing hip gain of the compensatory step
    step_kd_hip: float = 60.0
    step_keeps_lead: bool = True       # the slipped leg stays the lead stance leg after the
    # compensatory touch-down and the stepping leg steps again from pre-swing (ch. 6.5:
    # S3 -> S4 -> S2 -> S1); False: the stepping leg becomes the lead leg
    reaction_refractory: float = 0.8   # [s] no new reaction this long after a reaction onset
    harness_max_force: float = 60.0    # [N] saturation of the hip guide force (0: off)
    harness_k: float = 300.0           # [N/m]
    harness_c: float = 200.0           # [N s/m]
    swing_lead: float = 0.05           # [-] swing targets run this much phase ahead (lag)
    clearance_knee: float = 0.15       # [rad] extra swing knee flexion at mid-swing
    clearance_width: float = 0.35      # [-] phase span of the clearance bump from 0.6
    retraction: float = 0.16           # [rad] extra swing-thigh retraction over late swing at
    retraction_slope: float = 0.3      # 1.2 m/s, plus this [rad s/m] per m/s faster (less
    retraction_min: float = 0.1        # when slower, down to retraction_min [rad])
    retraction_start: float = 0.83     # [-] swing phase where the retraction ramp (0.1 long) starts
    # (session 7 defaults, with the weight-transfer law below; before: 0.12 rad from 0.85,
    # SESSION5_GAIT; the session-6 preset WEIGHT_TRANSFER_GAIT uses 0.16, 0.5, 0.835)
    clearance_ankle: float = 0.1       # [rad] minimum swing ankle dorsiflexion after toe-off
    kp_knee_preswing: float = 100.0    # trailing stance knee after the other heel strike (0: off)
    kd_knee_preswing: float = 10.0
    kp_ankle_preswing: float = 300.0   # trailing stance ankle after the other heel strike (0: off)
    kd_ankle_preswing: float = 10.0
    preswing_ramp: float = 0.03        # [-] phase over which the pre-swing gains fade in
    preswing_phase_rate: float = 1.0   # [-] rate at which the trailing stance leg's knee/ankle
    # reference runs through pre-swing (phase > 0.5): < 1 delays the toe-off posture (1: the
    # reference's timing, the default)
    ds_transfer: float = 0.17          # [-] phase span over which the trailing leg hands its
    # share of the body weight to the leading leg after the other heel strike (double-stance
    # weight-transfer law, in the spirit of the seed's double-stance controller (4.3)-(4.4));
    # 0: off (the trailing foot rolls off when it reaches its toe-off posture; the default
    # before session 7, SESSION5_GAIT)
    ds_transfer_gain: float = 1.0      # [N/N] virtual floor force per N of trailing-load error
    ds_transfer_shape: float = 1.0     # [-] trailing share of the load (1 - s)^shape, s: 0 -> 1
    ds_transfer_plateau: float = 0.55  # [-] ... capped at this share: min(plateau, (1 - s)^shape)
    ds_transfer_bw: float = 1.0        # [-] load the share applies to: (1 - w) x the total
    # vertical floor load + w x body weight (0: the total; 1: body weight)
    ds_transfer_ki: float = 300.0      # [1/s] integral gain on the trailing-load error
    ds_transfer_knee: float = 0.0      # [-] x the knee part of J_pᵀ f (0: the ankle alone pushes)

    scale_with_speed: bool = True      # scale the thigh excursion with sqrt(v / v_ref)
    dynamic_similarity: bool = True    # scale stride time and excursion with the leg length
    reference_leg_length: float = 0.9278  # [m] leg the gait was tuned for (config/subject.yaml)
    start_speed: float = 1.1           # [m/s] the trial starts at this speed ...
    speed_ramp_time: float = 3.0       # [s] ... and ramps linearly to ``speed``

    def commanded_speed(self, t: float) -> float:
        """Speed command at time t (ramp from start_speed to speed)."""
        v0 = min(self.start_speed, self.speed)
        if t >= self.speed_ramp_time or self.speed_ramp_time <= 0.0:
            return self.speed
        return v0 + (self.speed - v0) * max(t, 0.0) / self.speed_ramp_time

    def stride_time(self, ref: GaitReference, speed: float | None = None) -> float:
        """Stride time at a speed (stride length grows with sqrt(speed))."""
        v = self.speed if speed is None else speed
        return ref.stride_time * math.sqrt(ref.speed / v)


#: The session-6 variant "L4" of the weight-transfer gait (docs/gait_sim.md, "Double
#: stance"): the default's law and retraction, but retracting from phase 0.835 and 0.5 rad per
#: m/s faster instead of 0.3: 27.8 % double stance at 1.2 m/s too, but the heel lands slower
#: as the speed rises (0.14-0.27 m/s at 1.5 m/s against 0.31-0.42), so soap-patch slips drawn at
#: 1.2-1.5 m/s start up to ~115 ms after heel strike, and the sliding foot of fast mu 0.05 slips
#: leaves the floor more often.
#: ``GaitParams(**WEIGHT_TRANSFER_GAIT)`` or ``gait_sim trial --gait retraction_start=0.835
#: --gait retraction_slope=0.5``.
WEIGHT_TRANSFER_GAIT: dict[str, float] = {
    "ds_transfer": 0.17, "retraction_start": 0.835, "retraction": 0.16,
    "retraction_slope": 0.5}

#: The default gait before session 7 (23.0 % double stance at 1.2 m/s): no weight-transfer
#: law, the later and smaller swing retraction. ``GaitParams(**SESSION5_GAIT)`` or
#: ``gait_sim trial --gait ds_transfer=0 --gait retraction_start=0.85 --gait retraction=0.12``.
SESSION5_GAIT: dict[str, float] = {
    "ds_transfer": 0.0, "retraction_start": 0.85, "retraction": 0.12}


@dataclass
class ControllerState:
    """Mutable gait-clock and reaction state."""

    lead: str = "left"
    t_hs: float = 0.0                      # time of the lead leg's heel strike
    swing: dict[str, bool] = field(default_factory=lambda: {"left": False, "right": True})
    slip_onset: dict[str, float] = field(default_factory=lambda: {"left": -1.0, "right": -1.0})
    reacting: str = ""                     # side whose slip triggered a reaction
    reaction_start: float = -1.0
    toe_off_x: dict[str, float] = field(default_factory=lambda: {"left": 0.0, "right": 0.0})
    step_target_x: float = 0.0             # [m] touch-down x of the compensatory step
    ds_force: dict[str, float] = field(default_factory=lambda: {"left": 0.0, "right": 0.0})
    # integral part of the double-stance weight-transfer force [N] (GaitParams.ds_transfer_ki)
    ds_t: float = -1.0                     # time of its last update
    ds_off: bool = False                   # a slip was perceived: no weight transfer since


# thigh, shank length and the toe point (a, b) in the foot frame (the sole's last point) of
# the default subject (config/subject.yaml) and 0.27 m shoe; Walker passes its own
DEFAULT_SEGMENTS = (0.429, 0.4305, 0.22, -0.042081772816868535)


class GaitController:
    """Computes joint torques and the PD gains used (for the implicit integrator)."""

    def __init__(self, ref: GaitReference, params: GaitParams,
                 leg_length: float = 0.9283, body_mass: float = 75.0,
                 height: float = 1.75,
                 segments: tuple[float, float, float, float] = DEFAULT_SEGMENTS) -> None:
        """Set up the controller.

        Args:
            ref: normative joint curves.
            params: gains and gait shape.
            leg_length: hip-to-sole length of the straight leg [m].
            body_mass: [kg].
            height: body height [m].
            segments: ``(thigh length, shank length, a, b)`` with ``(a, b)`` the foot-frame
                toe point (the lever of the double-stance weight-transfer law,
                :attr:`GaitParams.ds_transfer`).
        """
        self.ref = ref
        self.segments = tuple(float(x) for x in segments)
        self.body_weight = body_mass * 9.81
        self.leg_length = leg_length
        self.height = height
        self.gain_scale = body_mass * leg_length / (75.0 * 0.9283)
        self.toe_off_phase = (ref.stance_fraction if params.toe_off_phase <= 0.0
                              else params.toe_off_phase)
        self.p = params
        # dynamic similarity (Froude number v² / (g L), Alexander 1989): a subject of leg
        # length L walking at v moves like the reference subject (L_0) at v sqrt(L_0 / L),
        # with its times scaled by sqrt(L / L_0); identity for L = L_0
        size = leg_length / params.reference_leg_length if params.dynamic_similarity else 1.0
        self._speed_factor = 1.0 / math.sqrt(size)
        self._time_factor = math.sqrt(size)
        self.T = self.stride_time(params.commanded_speed(0.0))
        self.state = ControllerState()
        self._thigh_mean = float(ref.coefficients["thigh"][0])
        self._kernel_par: Array | None = None

    def equivalent_speed(self, speed: float) -> float:
        """The reference subject's speed with the same Froude number as ``speed``."""
        return speed * self._speed_factor

    def stride_time(self, speed: float) -> float:
        """Stride time of this subject at ``speed`` (reference stride time scaled)."""
        return self.p.stride_time(self.ref, self.equivalent_speed(speed)) * self._time_factor

    def excursion_scale(self, speed: float) -> float:
        """Thigh excursion scale: stride length grows with sqrt(equivalent speed)."""
        if not self.p.scale_with_speed:
            return 1.0
        return max(1.0, math.sqrt(self.equivalent_speed(speed) / self.ref.speed))
        self._kernel_tables: Array | None = None

    def torques_compiled(self, t: float, q: Array, v: Array, com: Array, com_vel: Array,
                         ankle_x: tuple[float, float],
                         normal_load: tuple[float, float]) -> Array:
        """:meth:`torques` through the compiled kernel: rows ``[τ, k_p, k_d]`` (3, 6).

        ``kernels.gait_torques`` is the same law in the same operation order (the tests
        check it against :meth:`torques`); ankle_x and normal_load are (left, right).
        """
        p, st = self.p, self.state
        if self._kernel_par is None:
            self._kernel_par = np.array([float(getattr(p, f)) for f in kernels.CONTROL_FIELDS])
            tabs = self.ref._tables  # type: ignore[attr-defined]
            self._kernel_tables = np.array([tabs["knee"], tabs["ankle"], tabs["thigh"]],
                                           dtype=float)
        v_cmd = p.commanded_speed(t)
        amp = self.excursion_scale(v_cmd)
        state = np.array([
            t, st.t_hs, self.T, v_cmd, amp, 0.0 if st.lead == "left" else 1.0,
            1.0 if st.swing["left"] else 0.0, 1.0 if st.swing["right"] else 0.0,
            -1.0 if not st.reacting else (0.0 if st.reacting == "left" else 1.0),
            st.reaction_start, ankle_x[0], ankle_x[1], normal_load[0], normal_load[1],
            self._thigh_mean, self.gain_scale, self.leg_length, st.step_target_x,
            *self.segments, self.body_weight, st.ds_force["left"], st.ds_force["right"],
            1.0 if st.ds_off else 0.0])
        assert self._kernel_tables is not None
        out: Array = kernels.gait_torques(q, v, com, com_vel, state, self._kernel_par,
                                          self._kernel_tables)
        return out

    def phase(self, side: str, t: float) -> float:
        """Gait phase of ``side`` (0 = its heel strike), may exceed 1 in a late swing."""
        base = (t - self.state.t_hs) / self.T
        return base if side == self.state.lead else base + 0.5

    def compensatory_step_length(self, speed: float) -> float:
        """Compensatory step length d_csl of ch. 6.4 (the seed's fit of [123]).

        ``d_csl = h_h (0.9003 ẋ_1 / sqrt(g h_h) - 0.0622)`` with the body height h_h and
        the COM speed ẋ_1 (here the commanded walking speed): 0.35 m for 1.75 m at 1.2 m/s.
        """
        h = self.height
        return max(h * (0.9003 * speed / math.sqrt(9.81 * h) - 0.0622), 0.0)

    def update_events(self, t: float, normal_load: dict[str, float],
                      slipping: dict[str, bool],
                      slip_onset: dict[str, float] | None = None,
                      ankle_x: tuple[float, float] | None = None,
                      slip_distance: dict[str, float] | None = None) -> list[tuple[str, str]]:
        """Advance the gait state machine; returns controller events (side, name).

        Args:
            t: time [s].
            normal_load: normal floor load per foot [N].
            slipping: per foot, whether it slips (ground truth: the CNS's slip perception).
            slip_onset: per foot, the onset time of the current slip (the truth's, which
                confirms a slip after it started); None: the first step it is seen.
            ankle_x: (left, right) mean sole x, recorded at toe-off: the compensatory step
                lands d_csl ahead of where the stepping foot left the floor (ch. 6.4).
            slip_distance: per foot, how far the current (or last) slip of this stance slid
                [m]; a stopped slide shorter than reaction_min_slide gets no reaction, one
                longer than reaction_max_slide at the reaction onset overwhelms it. None: no
                distance checks.
        """
        st = self.state
        p = self.p
        latch = p.reaction_latch
        self.T = self.stride_time(self.p.commanded_speed(t))
        events: list[tuple[str, str]] = []
        for side in SIDES:
            phi = self.phase(side, t)
            if (not st.swing[side] and side != st.lead
                    and phi >= self.toe_off_phase and normal_load[side] < 200.0
                    and (p.ds_transfer <= 0.0 or phi >= 0.5 + p.ds_transfer
                         or normal_load[side] <= 0.0)):
                st.swing[side] = True
                events.append((side, "toe_off"))
                if ankle_x is not None:
                    st.toe_off_x[side] = ankle_x[0 if side == "left" else 1]
            compensatory = bool(st.reacting) and st.reacting != side
            if (st.swing[side] and normal_load[side] > self.p.heel_strike_load
                    and (phi > 0.5 + self.p.min_swing_fraction
                         or (compensatory and t - st.reaction_start > 0.05))):
                st.swing[side] = False
                st.t_hs = t
                events.append((side, "heel_strike"))
                if compensatory and p.step_keeps_lead:
                    # touch-down of the compensatory step (ch. 6.5): the primary response
                    # ends, the slipped leg keeps the lead (its stance restarts at phase 0) and
                    # the stepping leg is the trailing leg in pre-swing: it unloads and steps
                    # again when the body has passed over the slipped foot
                    st.slip_onset[st.reacting] = -1.0
                    st.reacting = ""
                else:
                    st.lead = side
            if slipping[side] and st.slip_onset[side] < 0.0:
                onset = slip_onset[side] if slip_onset is not None and latch else -1.0
                st.slip_onset[side] = onset if 0.0 <= onset <= t else t
            # latched (human-like): the CNS perceived the slip at its onset and the response
            # follows reaction_delay later even when the slide stopped meanwhile; a latched
            # onset that could not start a reaction (one was running) lapses
            short = (slip_distance is not None
                     and abs(slip_distance[side]) < p.reaction_min_slide)
            lapsed = (not latch or short or st.reacting == side
                      or t - st.slip_onset[side] > p.reaction_delay + 0.1)
            if (not slipping[side] and st.slip_onset[side] >= 0.0 and st.reacting != side
                    and lapsed):
                st.slip_onset[side] = -1.0
            if (st.slip_onset[side] >= 0.0 and not st.reacting and p.reaction_gain > 0.0
                    and t - st.slip_onset[side] >= p.reaction_delay
                    and (st.reaction_start < 0.0
                         or t - st.reaction_start > p.reaction_refractory)):
                if (slip_distance is not None
                        and abs(slip_distance[side]) > p.reaction_max_slide):
                    # too severe: the response cannot catch the slide (no step this time)
                    st.reaction_start = t
                    st.slip_onset[side] = -1.0
                    continue
                st.reacting = side
                st.reaction_start = t
                events.append((side, "reaction"))
                other = OTHER[side]
                if not st.swing[other]:
                    # the trailing leg leaves the floor at once for the compensatory step
                    st.swing[other] = True
                    events.append((other, "toe_off"))
                    if ankle_x is not None:
                        st.toe_off_x[other] = ankle_x[0 if other == "left" else 1]
                # a fast, short compensatory step (ch. 6.4/6.5): the swing pendulum of
                # Fig. 6.4 turns by Δθ_1 = d_csl / L_p about the COM, which moves on at ẋ_1
                # over the swing Δt_2, so in the world the foot lands
                # d_csl + ẋ_1 Δt_2 beyond its lift-off point (touch-down ~0.25-0.4 s after
                # the slip onset)
                v1 = p.commanded_speed(t)
                st.step_target_x = (st.toe_off_x[other] + p.step_length_scale
                                    * self.compensatory_step_length(v1)
                                    + v1 * p.step_swing_time)
        if st.reacting and t - st.reaction_start > p.reaction_refractory:
            st.slip_onset[st.reacting] = -1.0
            st.reacting = ""
        if p.ds_transfer > 0.0:
            # the law is the double-stance controller of normal gait (S2): from the first
            # perceived slip (the truth's confirmed slide, either foot) it is off for good, the
            # gait after a slip being the reaction's (like the harness, released at the first
            # slip, it never takes part in a recovery)
            st.ds_off = st.ds_off or slipping["left"] or slipping["right"]
            # integral part of the weight-transfer law, on the loads the torques will see
            dt = t - st.ds_t if st.ds_t >= 0.0 else 0.0
            st.ds_t = t
            for side in SIDES:
                phi = self.phase(side, t)
                if (st.swing[side] or side == st.lead or st.reacting or st.ds_off or phi <= 0.5
                        or p.ds_transfer_ki <= 0.0 or normal_load[side] <= 0.0):
                    st.ds_force[side] = 0.0
                    continue
                err, total = self._transfer_error(side, phi, normal_load)
                # anti-windup: the integral only adds push (the early surplus of the
                # trailing load, the push-off peak, is the proportional part's)
                st.ds_force[side] = min(max(st.ds_force[side] + p.ds_transfer_ki * dt * err,
                                            0.0), total)
        return events

    def _transfer_error(self, side: str, phi: float,
                        normal_load: dict[str, float]) -> tuple[float, float]:
        """Trailing-load error ``F_target - F_trail`` of the weight-transfer law, and the total."""
        p = self.p
        s = min(max((phi - 0.5) / p.ds_transfer, 0.0), 1.0)
        total = normal_load["left"] + normal_load["right"]
        share = 1.0 - s
        if p.ds_transfer_shape != 1.0:
            share = share ** p.ds_transfer_shape
        share = min(share, p.ds_transfer_plateau)
        w = p.ds_transfer_bw
        load = (1.0 - w) * total + w * self.body_weight
        return share * load - normal_load[side], total

    def _weight_transfer(self, side: str, phi: float, th: list[float], x_hip: float,
                         normal_load: dict[str, float]) -> tuple[float, float]:
        """Double-stance weight transfer: trailing knee and ankle torques (before gain scaling).

        After the other heel strike (trailing phase 0.5) the trailing leg's share of the
        total vertical floor load F (or of the body weight, or a blend: ``ds_transfer_bw``)
        follows ``min(plateau, (1 - s)^shape)``, ``s = (φ - 0.5) / ds_transfer`` going
        0 -> 1. The load error e gives a virtual vertical floor force
        ``f = gain e + k_i ∫ e dt`` (the integral kept in the controller state) at the toe
        point ``p`` of the trailing foot (the point it rolls on in pre-swing), realised through
        the Jacobian transpose of the leg below the hip: with ``z_p`` the point's height, the
        joint torques that hold a floor force f at p are ``Bᵀτ = -J_pᵀ f`` on the foot and
        shank angles, i.e. ``τ_ankle = -f (x_p - x_ankle)`` and ``τ_knee = f (x_p - x_knee)``
        (positive f pushes the foot into the floor: ankle plantarflexion, knee extension
        while the knee is ahead of the toe). The hip part is left to the stance hips' torso
        law. Returned divided by the gain scale, so that after the controller's body-size
        scaling they are the physical torques.
        """
        p = self.p
        err, total = self._transfer_error(side, phi, normal_load)
        f = p.ds_transfer_gain * err + self.state.ds_force[side]
        f = min(max(f, -total), total)
        l_thigh, l_shank, a, b = self.segments
        th_thigh, th_shank, th_foot = th[THIGH[side]], th[SHANK[side]], th[FOOT[side]]
        x_knee = x_hip - l_thigh * math.sin(th_thigh)
        x_ankle = x_knee - l_shank * math.sin(th_shank)
        x_p = x_ankle + a * math.cos(th_foot) + b * math.sin(th_foot)
        g = self.gain_scale
        return p.ds_transfer_knee * f * (x_p - x_knee) / g, -f * (x_p - x_ankle) / g

    def torques(self, t: float, q: Array, v: Array, com: Array, com_vel: Array,
                ankle_x: dict[str, float],
                normal_load: dict[str, float]) -> tuple[Array, Array, Array]:
        """Joint torques (6,), and the kp, kd (6,) whose PD part the integrator treats implicitly.

        The returned torque is the full torque; the PD part is ``kp (q_d - q) + kd (q̇_d - q̇)``.
        """
        p, st, ref = self.p, self.state, self.ref
        # Python floats inside (a numpy call costs ~1-3 us, more than the arithmetic)
        tau = [0.0] * 6
        kp = [0.0] * 6
        kd = [0.0] * 6
        th = q[2:].tolist()
        om = v[2:].tolist()
        rate = 1.0 / self.T
        amp = self.excursion_scale(p.commanded_speed(t))
        stance = [s for s in SIDES if not st.swing[s]]
        torso = p.kp_torso * (p.hat_lean - th[HAT]) - p.kd_torso * om[HAT]
        swing_hip_total = 0.0
        pull_back = {"left": 0.0, "right": 0.0}
        for side in SIDES:
            hip_i, knee_i, ankle_i = JOINT_INDEX[side]
            phi = self.phase(side, t)
            pre_rate = 1.0
            ds_knee = ds_ankle = 0.0
            if st.swing[side]:
                ph = min(phi + p.swing_lead, 1.0)
            elif side != st.lead and phi > 0.5 and p.preswing_phase_rate != 1.0:
                # pre-swing timing (virtual constraint of the trailing leg): its knee and
                # ankle run through the reference's pre-swing at this rate, so the toe-off
                # posture (and with it the lift-off) comes later and double support lasts longer
                pre_rate = p.preswing_phase_rate
                ph = 0.5 + pre_rate * (phi - 0.5)
            else:
                ph = phi
            knee_d, knee_r = ref.angle("knee", ph)
            ankle_d, ankle_r = ref.angle("ankle", ph)
            if pre_rate != 1.0:
                knee_r *= pre_rate
                ankle_r *= pre_rate
            thigh_d, thigh_r = ref.angle("thigh", ph)
            # stride length grows with sqrt(speed): scale the thigh excursion alike
            thigh_d = self._thigh_mean + amp * (thigh_d - self._thigh_mean)
            thigh_r *= amp
            knee = th[SHANK[side]] - th[THIGH[side]]
            knee_v = om[SHANK[side]] - om[THIGH[side]]
            ankle = th[SHANK[side]] - th[FOOT[side]]
            ankle_v = om[SHANK[side]] - om[FOOT[side]]
            if st.swing[side]:
                # foot clearance: a bump of extra knee flexion over mid-swing
                knee_d += p.clearance_knee * math.sin(math.pi * min(max(
                    (ph - 0.6) / p.clearance_width, 0.0), 1.0))
                if ph > 0.62:  # dorsiflex the swing foot so the toe clears the floor
                    ankle_d, ankle_r = max(ankle_d, p.clearance_ankle), 0.0
                stance_side = OTHER[side]
                d = com[0] - ankle_x[stance_side]
                target = thigh_d - p.c_d * (d - p.d_ref) - p.c_v * (com_vel[0]
                                                                       - p.commanded_speed(t))
                retraction = max(p.retraction + p.retraction_slope
                                 * (p.commanded_speed(t) - 1.2), p.retraction_min)
                target += retraction * min(max((phi - p.retraction_start) / 0.1, 0.0), 1.0)
                kp_h, kd_h = p.kp_swing_hip, p.kd_swing_hip
                if st.reacting == stance_side:
                    # compensatory step (ch. 6.4/6.7): a fast, short step that lands the foot
                    # d_csl beyond its lift-off point (step_target_x), with the thigh pitch of
                    # a nearly straight leg reaching there from the hip: x = x_hip - 0.95 L sin θ
                    reach = (st.step_target_x - q[0]) / (0.95 * self.leg_length)
                    step_target = -math.asin(min(max(reach, -0.9), 0.9))
                    g = p.reaction_gain
                    target = g * step_target + (1.0 - g) * target
                    # clear the floor first (knee flexed), then reach down to touch down
                    lift = t - st.reaction_start < p.reaction_lift_time
                    knee_d, knee_r = (p.step_lift_knee if lift else p.step_knee), 0.0
                    ankle_d, ankle_r = 0.2, 0.0
                    thigh_r = 0.0
                    kp_h, kd_h = p.step_kp_hip, p.step_kd_hip
                # hip flexion torque rotates the thigh backwards-up: θ_thigh decreases
                hip_tau = -(kp_h * (target - th[THIGH[side]])
                            + kd_h * (thigh_r * rate - om[THIGH[side]]))
                swing_hip_total += hip_tau
                tau[hip_i] = hip_tau
                kp_a, kd_a = p.kp_ankle_swing, p.kd_ankle_swing
                kp_k, kd_k = p.kp_knee, p.kd_knee
            else:
                kp_a, kd_a = p.kp_ankle, p.kd_ankle
                kp_k, kd_k = p.kp_knee_stance, p.kd_knee_stance
                if st.lead != side:
                    # pre-swing (the other foot has struck): the trailing leg yields
                    r = min(max((phi - 0.5) / p.preswing_ramp, 0.0), 1.0)
                    if p.kp_knee_preswing > 0.0:
                        kp_k += r * (p.kp_knee_preswing - kp_k)
                        kd_k += r * (p.kd_knee_preswing - kd_k)
                    if p.kp_ankle_preswing > 0.0:
                        kp_a += r * (p.kp_ankle_preswing - kp_a)
                        kd_a += r * (p.kd_ankle_preswing - kd_a)
                    if (p.ds_transfer > 0.0 and not st.reacting and not st.ds_off
                            and normal_load[side] > 0.0):
                        ds_knee, ds_ankle = self._weight_transfer(side, phi, th, float(q[0]),
                                                                  normal_load)
                if st.reacting == side:
                    # slipping leg: knee flexors and hip extensors pull the foot back
                    knee_d, knee_r = knee_d + p.reaction_knee_flexion * p.reaction_gain, 0.0
                    pull_back[side] = p.reaction_hip_torque * p.reaction_gain
            tau[knee_i] = kp_k * (knee_d - knee) + kd_k * (knee_r * rate - knee_v) + ds_knee
            tau[ankle_i] = (kp_a * (ankle_d - ankle) + kd_a * (ankle_r * rate - ankle_v)
                            + ds_ankle)
            kp[knee_i], kd[knee_i] = kp_k, kd_k
            kp[ankle_i], kd[ankle_i] = kp_a, kd_a
        # stance hips hold the HAT: their torques act +τ on the HAT pitch
        need = torso - swing_hip_total
        if stance:
            loads = [max(normal_load[s], 1.0) for s in stance]
            total = sum(loads)
            for s, w in zip(stance, loads, strict=True):
                tau[JOINT_INDEX[s][0]] = w / total * need - pull_back[s]
        # every torque term is linear in the gains: scale them with body mass x leg length
        # (the gains above are tuned for 75 kg and a 0.93 m leg)
        g = self.gain_scale
        lim = p.max_torque * g
        tau_a = np.array([min(max(x * g, -lim), lim) for x in tau])
        return tau_a, np.array(kp) * g, np.array(kd) * g
