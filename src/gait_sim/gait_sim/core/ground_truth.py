"""Ground truth of a simulated trial: gait events, heel slip, contact and gait phase.

Heel slip (seed ch. 4.1, q_s = [x_s, y_s]): the seed defines the slip of the stance foot as
the displacement of its rolling contact, zero for pure rolling. With the multi-point sole
the same quantity is the load-weighted mean sliding velocity of the loaded sole points,
``ẋ_s = Σ F_n,k ẋ_k / Σ F_n,k`` (rolling points have ẋ_k = 0), integrated from the heel
strike to give x_s. ``y_s`` reports the height of the heel (rear sole point) above the floor.
A slip starts when |ẋ_s| exceeds ``slip_on_speed`` and the heel then slides at least
``min_slip_distance`` before |ẋ_s| falls below ``slip_off_speed`` (shorter slides are the
micro-slips of normal walking, Perkins 1978) while carrying at least ``min_slip_load`` (a
swing foot brushing the floor is a scuff, not a slip); the onset stamp is the speed
crossing. It ends
when |ẋ_s| stays below ``slip_off_speed`` for ``slip_off_time`` or the foot leaves the floor.

Phases (Fig. 4.2): S1 single stance, S2 double stance, S3 single stance with slip,
S4 double stance with slip; FALL once the hip drops below ``fall_hip_fraction`` of the leg
length or the HAT pitches beyond ``fall_hat_angle``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

HEEL_STRIKE, HEEL_OFF, TOE_OFF, SLIP_ONSET, SLIP_END = 1, 2, 3, 4, 5
PHASE_S1, PHASE_S2, PHASE_S3, PHASE_S4, PHASE_FALL = 1, 2, 3, 4, 5


@dataclass(frozen=True)
class TruthParams:
    """Thresholds of the ground-truth event logic."""

    contact_on: float = 20.0          # [N] total normal force for contact
    contact_off: float = 5.0          # [N]
    heel_on: float = 40.0             # [N] heel-region load that arms HEEL_OFF
    heel_off: float = 10.0            # [N]
    slip_on_speed: float = 0.10       # [m/s]
    slip_off_speed: float = 0.03      # [m/s]
    slip_off_time: float = 0.02       # [s]
    min_slip_distance: float = 0.01   # [m] sliding beyond this is a slip, below a micro-slip
    min_slip_load: float = 150.0      # [N] a slip carries load; a brushing swing foot does not
    fall_hip_fraction: float = 0.6    # [-] of the leg length
    fall_hat_angle: float = 0.8       # [rad]


@dataclass
class FootTruth:
    """Ground truth of one foot at one instant."""

    in_contact: bool = False
    slipping: bool = False
    slip_onset: float = -1.0          # [s] start of the current slip of this stance, -1 none
    x_s: float = 0.0
    xdot_s: float = 0.0
    y_s: float = 0.0
    mu_static: float = 0.0
    mu_dynamic: float = 0.0
    normal_force: float = 0.0
    friction_force: float = 0.0       # along shoe x
    cop: Array = field(default_factory=lambda: np.zeros(3))   # shoe frame
    heel_loaded: bool = False
    below_since: float = -1.0
    candidate: float = -1.0           # [s] time a possible slip started, -1 none
    candidate_x: float = 0.0          # [m] x_s at that time
    onset_x: float = 0.0              # [m] x_s at the onset of the current slip
    candidate_load: float = 0.0       # [N] largest normal force since the candidate onset
    candidate_mu: float = 0.0         # [-] μ_d under the foot at the candidate onset
    onset_mu: float = 0.0             # [-] μ_d under the foot at the onset of the current slip
    max_x_s: float = 0.0              # [m] largest |x_s| this stance
    max_xdot_s: float = 0.0           # [m/s] largest |ẋ_s| this stance
    last: dict[int, float] = field(default_factory=dict)  # event -> time of the previous one


@dataclass(frozen=True)
class Event:
    """A ground-truth gait event."""

    t: float
    side: str
    kind: int
    stride_time: float


class TruthTracker:
    """Updates per-foot truth from the physics and emits events."""

    def __init__(self, params: TruthParams, heel_split_x: float) -> None:
        self.p = params
        self.heel_split_x = heel_split_x
        self.feet = {"left": FootTruth(), "right": FootTruth()}
        self.phase = PHASE_S2
        self.fallen_at = -1.0
        self.slip_log: list[dict[str, float | str | bool]] = []

    def _event(self, foot: FootTruth, side: str, kind: int, t: float,
               out: list[Event]) -> None:
        prev = foot.last.get(kind)
        out.append(Event(t=t, side=side, kind=kind,
                         stride_time=t - prev if prev is not None else math.nan))
        foot.last[kind] = t

    def update_foot(self, side: str, t: float, dt: float, shoe_x: Array, shoe_z: Array,
                    fx_shoe: Array, fz_shoe: Array, vx: Array, heel_z: float, mu_s: float,
                    mu_d: float, floor_force: tuple[float, float] | None = None) -> list[Event]:
        """Update one foot from its sole-point loads (shoe axes) and world x velocities.

        ``floor_force`` (tangential, normal to the floor) is what ``normal_force`` and
        ``friction_force`` report (the Coulomb pair); default: the shoe-axis sums.
        """
        fn = float(fz_shoe.sum())
        w = np.where(fz_shoe > 1.0, fz_shoe, 0.0)
        ft_floor, fn_floor = floor_force if floor_force is not None else (
            float(fx_shoe.sum()), fn)
        return self.update_foot_sums(
            side, t, dt, fn, float(np.sum(fz_shoe * shoe_x)), float(np.sum(fz_shoe * shoe_z)),
            float(np.sum(w * vx)), float(w.sum()),
            float(fz_shoe[shoe_x < self.heel_split_x].sum()), ft_floor, fn_floor, heel_z,
            mu_s, mu_d)

    def update_foot_sums(self, side: str, t: float, dt: float, fn: float, moment_x: float,
                         moment_z: float, loaded_vx: float, loaded_sum: float,
                         heel_load: float, ft_floor: float, fn_floor: float, heel_z: float,
                         mu_s: float, mu_d: float) -> list[Event]:
        """:meth:`update_foot` from the per-foot sums (scalar state machine, no arrays).

        Args:
            side: ``left`` or ``right``.
            t: step start time [s].
            dt: step length [s].
            fn: Σ F_z (shoe axes) over the sole points.
            moment_x: Σ F_z x_shoe (the CoP numerator along shoe x).
            moment_z: Σ F_z z_shoe.
            loaded_vx: Σ F_z ẋ over the loaded (F_z > 1 N) points.
            loaded_sum: Σ F_z over the loaded points.
            heel_load: Σ F_z over the points behind the heel/forefoot split.
            ft_floor: tangential floor force (reported friction_force).
            fn_floor: normal floor force (reported normal_force).
            heel_z: height of the rear sole point (y_s).
            mu_s: static friction under the most loaded point.
            mu_d: dynamic friction under the most loaded point.
        """
        p = self.p
        f = self.feet[side]
        ev: list[Event] = []
        was = f.in_contact
        f.in_contact = fn > (p.contact_off if was else p.contact_on)
        f.normal_force = fn_floor if f.in_contact else 0.0
        f.friction_force = ft_floor if f.in_contact else 0.0
        f.y_s = heel_z
        f.mu_static, f.mu_dynamic = mu_s, mu_d
        if fn > 1e-6:
            cop = f.cop                  # updated in place (outputs copy it per sample)
            cop[0] = moment_x / fn
            cop[2] = moment_z / fn
        if f.in_contact and not was:
            self._event(f, side, HEEL_STRIKE, t, ev)
            f.x_s = 0.0
            f.slip_onset = -1.0
            f.heel_loaded = False
            f.max_x_s = 0.0
            f.max_xdot_s = 0.0
        if f.in_contact:
            f.xdot_s = loaded_vx / max(loaded_sum, 1e-9)
            f.x_s += f.xdot_s * dt
            f.max_x_s = max(f.max_x_s, abs(f.x_s))
            if heel_load > p.heel_on:
                f.heel_loaded = True
            elif f.heel_loaded and heel_load < p.heel_off and fn - heel_load > p.heel_off:
                f.heel_loaded = False
                if HEEL_OFF not in f.last or f.last[HEEL_OFF] < f.last.get(HEEL_STRIKE, 0.0):
                    self._event(f, side, HEEL_OFF, t, ev)
            speed = abs(f.xdot_s)
            if f.slipping:
                f.max_xdot_s = max(f.max_xdot_s, speed)
            if not f.slipping and f.candidate < 0.0 and speed > p.slip_on_speed:
                f.candidate = t            # possible slip: confirm by distance and load
                f.candidate_x = f.x_s - f.xdot_s * dt
                f.max_xdot_s = speed
                f.candidate_load = fn
                f.candidate_mu = f.mu_dynamic
            elif not f.slipping and f.candidate >= 0.0:
                f.max_xdot_s = max(f.max_xdot_s, speed)
                f.candidate_load = max(f.candidate_load, fn)
                if speed < p.slip_off_speed:
                    f.candidate = -1.0     # a micro-slip, not a slip
                elif (abs(f.x_s - f.candidate_x) >= p.min_slip_distance
                      and f.candidate_load >= p.min_slip_load):
                    f.slipping = True
                    f.slip_onset = f.candidate
                    f.onset_x = f.candidate_x
                    f.onset_mu = f.candidate_mu
                    f.candidate = -1.0
                    f.below_since = -1.0
                    self._event(f, side, SLIP_ONSET, f.slip_onset, ev)
            elif f.slipping:
                if speed < p.slip_off_speed:
                    if f.below_since < 0.0:
                        f.below_since = t
                    elif t - f.below_since >= p.slip_off_time:
                        self._end_slip(f, side, t, ev)
                else:
                    f.below_since = -1.0
        else:
            f.xdot_s = 0.0
            f.candidate = -1.0
            if f.slipping:
                self._end_slip(f, side, t, ev)
            if was:
                self._event(f, side, TOE_OFF, t, ev)
        return ev

    def _end_slip(self, f: FootTruth, side: str, t: float, ev: list[Event]) -> None:
        f.slipping = False
        self._event(f, side, SLIP_END, t, ev)
        self.slip_log.append({"side": side, "onset": f.slip_onset, "end": t,
                              "distance": f.x_s - f.onset_x, "peak_speed": f.max_xdot_s,
                              "mu_dynamic": f.onset_mu, "mu_dynamic_end": f.mu_dynamic})

    def update_phase(self, t: float, hip_z: float, hat_angle: float, leg_length: float) -> int:
        """Gait phase S1..S4 / FALL (fall is absorbing)."""
        if self.fallen_at >= 0.0:
            return PHASE_FALL
        if hip_z < self.p.fall_hip_fraction * leg_length or abs(hat_angle) > self.p.fall_hat_angle:
            self.fallen_at = t
            self.phase = PHASE_FALL
            return PHASE_FALL
        contacts = [f for f in self.feet.values() if f.in_contact]
        slip = any(f.slipping for f in contacts)
        if len(contacts) >= 2:
            self.phase = PHASE_S4 if slip else PHASE_S2
        elif len(contacts) == 1:
            self.phase = PHASE_S3 if slip else PHASE_S1
        return self.phase
