"""Hybrid phase (S1..S4 of Fig. 4.2) from gait events, contact and slip state of both legs.

Rules (ch. 6.3.1): heel strike and toe-off switch single and double stance; the slip state of
the stance leg switches the non-slip (S1, S2) and slip (S3, S4) dynamics. During a recovery
the slipping leg stays the LIP reference x_s (ch. 6.2: x_s is relabelled only at the next
heel strike after the slip stops). The trailing foot that is still on the floor right after
the slipping heel strike belongs to the single-stance slip phase S3 (the first sub-phase of
ch. 6.4), so S4 starts only when the other foot touches down after the slip onset.

Inputs are stamped; each side keeps its newest observation. Contradictory inputs are resolved
toward the safe interpretation and reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from balance_control.core.controller import Phase

SIDES = ("left", "right")


def other_side(side: str) -> str:
    """The other leg."""
    return "right" if side == "left" else "left"


@dataclass
class SideObservation:
    """Newest inputs of one leg (times in seconds of the ROS clock).

    Attributes:
        slip_stamp: time of the newest SlipState (NaN: none).
        in_stance: SlipState.in_stance.
        slip_detected: SlipState.slip_detected.
        xdot_s: [m/s] EKF slip velocity.
        heel_strike: time of the current stance's heel strike (NaN: none).
        contact_stamp: time of the newest ContactPatch (NaN: none).
        in_contact: ContactPatch.in_contact.
        last_heel_strike_event: newest HEEL_STRIKE GaitEvent time (NaN: none).
        last_toe_off_event: newest TOE_OFF GaitEvent time (NaN: none).
    """

    slip_stamp: float = math.nan
    in_stance: bool = False
    slip_detected: bool = False
    xdot_s: float = math.nan
    heel_strike: float = math.nan
    contact_stamp: float = math.nan
    in_contact: bool = False
    last_heel_strike_event: float = math.nan
    last_toe_off_event: float = math.nan


@dataclass(frozen=True)
class PhaseConfig:
    """Thresholds of the phase logic.

    Attributes:
        stale_after: [s] an observation older than this is ignored.
        slip_stop_velocity: [m/s] |xdot_s| below which a detected slip has ended.
        recovery_timeout: [s] a recovery ends at the latest this long after the slip onset.
        contact_stale_after: [s] a ContactPatch older than this no longer tells the contact
            (its estimator may lag the IMU path on a loaded machine).
        future_tolerance: [s] an observation stamped up to this much after the step's time
            still counts. The shoe and IMU streams are stamped by different clocks and
            arrive in any order: a ContactPatch of 0.2900 s stored before the step of the
            SlipState of 0.2899 s (IMU stamp jitter) was "from the future", the double
            stance fell back to the gait events and the phase flickered S2 -> S1 -> S2 at
            every shoe frame (make demo, session 3). A clock that jumps back by more (a
            replay restarted) still makes everything stale.
    """

    stale_after: float = 0.1
    slip_stop_velocity: float = 0.05
    recovery_timeout: float = 2.0
    contact_stale_after: float = 0.3
    future_tolerance: float = 0.01


@dataclass(frozen=True)
class PhaseDecision:
    """Phase of one step.

    Attributes:
        phase: hybrid phase.
        stance_side: leading stance leg (LIP reference x_s), "" when unknown.
        slip_active: a slip is being recovered.
        slipping_side: leg whose slip started the recovery, "" if none.
        slip_onset: time the recovery started (NaN if none).
        contradictions: human-readable inconsistencies found in the inputs.
    """

    phase: Phase
    stance_side: str
    slip_active: bool
    slipping_side: str
    slip_onset: float
    contradictions: tuple[str, ...] = ()


@dataclass
class PhaseTracker:
    """Tracks the hybrid phase from the newest observations of both legs."""

    config: PhaseConfig = field(default_factory=PhaseConfig)
    sides: dict[str, SideObservation] = field(
        default_factory=lambda: {s: SideObservation() for s in SIDES}
    )
    _slip_side: str = ""
    _slip_onset: float = math.nan
    _slip_ended: bool = False
    _slip_end_time: float = math.nan
    _last_stance: str = ""

    def reset(self) -> None:
        """Forget everything."""
        self.sides = {s: SideObservation() for s in SIDES}
        self._slip_side = ""
        self._slip_onset = math.nan
        self._slip_ended = False
        self._last_stance = ""

    def _fresh(self, stamp: float, now: float, window: float | None = None) -> bool:
        limit = self.config.stale_after if window is None else window
        return (math.isfinite(stamp) and now - stamp <= limit
                and stamp <= now + self.config.future_tolerance)

    def in_contact(self, side: str, now: float, notes: list[str]) -> bool:
        """Whether a foot is on the floor.

        A fresh SlipState inside its stance window (heel strike .. heel off) means contact,
        unless a fresh ContactPatch newer than that heel strike reports none (contradiction:
        no contact, the safe side). Outside the stance window the ContactPatch decides (its
        stamps may lag the IMU path, hence the longer ``contact_stale_after``), then the
        newest heel-strike / toe-off GaitEvent.
        """
        obs = self.sides[side]
        cfg = self.config
        if self._fresh(obs.slip_stamp, now) and obs.in_stance:
            after_strike = obs.contact_stamp > _nan_to(obs.heel_strike, -math.inf)
            if self._fresh(obs.contact_stamp, now) and not obs.in_contact and after_strike:
                notes.append(f"{side}: SlipState in stance but ContactPatch reports no contact")
                return False
            return True
        if self._fresh(obs.contact_stamp, now, cfg.contact_stale_after):
            return obs.in_contact
        hs, to = obs.last_heel_strike_event, obs.last_toe_off_event
        return math.isfinite(hs) and (not math.isfinite(to) or hs > to)

    def slipping(self, side: str, now: float, contact: bool, notes: list[str]) -> bool:
        """Whether a leg slides now: detected slip in stance, |xdot_s| above the stop threshold."""
        obs = self.sides[side]
        if not self._fresh(obs.slip_stamp, now) or not obs.slip_detected:
            return False
        if not obs.in_stance or not contact:
            notes.append(f"{side}: slip_detected outside stance/contact ignored")
            return False
        if not math.isfinite(obs.xdot_s):
            notes.append(f"{side}: slip_detected with a non-finite slip velocity")
            return True  # detected slip with unknown speed: stay in the slip phase
        return abs(obs.xdot_s) > self.config.slip_stop_velocity

    def update(self, now: float) -> PhaseDecision:
        """Decide the phase at time ``now`` from the stored observations."""
        notes: list[str] = []
        contact = {s: self.in_contact(s, now, notes) for s in SIDES}
        slip = {s: self.slipping(s, now, contact[s], notes) for s in SIDES}
        if slip["left"] and slip["right"] and not self._slip_side:
            notes.append("both legs report a slip at once")
        # the other leg's heel strike after the recovery began (the compensatory step) slides:
        # a new recovery with that leg as the reference (it is the leading stance leg now);
        # before, the old recovery went on (both legs' slips kept it alive) and the new slip
        # got no recovery of its own, hence no assist, until the old one timed out
        if self._slip_side:
            new = other_side(self._slip_side)
            if slip[new] and _nan_to(self.sides[new].heel_strike, -math.inf) > self._slip_onset:
                self._slip_side = new
                self._slip_onset = now
                self._slip_ended = False
        # start / end of a recovery
        if not self._slip_side:
            started = [s for s in SIDES if slip[s]]
            if started:
                # the leg with the newest heel strike is the leading (slipping) stance leg
                started.sort(key=lambda s: _nan_to(self.sides[s].heel_strike, -math.inf))
                self._slip_side = started[-1]
                self._slip_onset = now
                self._slip_ended = False
        if self._slip_side:
            ref = self._slip_side
            if slip["left"] or slip["right"]:
                self._slip_ended = False
            elif not self._slip_ended:
                self._slip_ended = True
                self._slip_end_time = now
            expired = now - self._slip_onset > self.config.recovery_timeout
            other_touchdown = _nan_to(self._stance_time(other_side(ref)), -math.inf)
            stepped = self._slip_ended and (
                not contact[ref] or other_touchdown > self._slip_end_time
            )
            if expired or stepped:
                self._slip_side = ""
                self._slip_onset = math.nan
                self._slip_ended = False
        # stance (reference) side
        if self._slip_side:
            stance = self._slip_side
        else:
            candidates = [s for s in SIDES if contact[s]]
            if candidates:
                candidates.sort(key=lambda s: _nan_to(self._stance_time(s), -math.inf))
                stance = candidates[-1]
            else:
                stance = ""
        if not stance:
            self._last_stance = ""
            return PhaseDecision(Phase.UNKNOWN, "", False, "", math.nan, tuple(notes))
        self._last_stance = stance
        other = other_side(stance)
        double = contact[other] and contact[stance]
        any_slip = slip[stance] or (double and slip[other])
        if self._slip_side and double and any_slip:
            # trailing foot still down from before the slip: first sub-phase of S3 (ch. 6.4)
            touched_after = _nan_to(self._stance_time(other), -math.inf) > self._slip_onset - 1e-9
            phase = Phase.S4 if touched_after else Phase.S3
        elif any_slip:
            phase = Phase.S4 if double else Phase.S3
        else:
            phase = Phase.S2 if double else Phase.S1
        if not contact[stance]:
            phase = Phase.S2 if contact[other] else Phase.UNKNOWN
        active = bool(self._slip_side)
        return PhaseDecision(phase, stance, active, self._slip_side, self._slip_onset, tuple(notes))

    def _stance_time(self, side: str) -> float:
        obs = self.sides[side]
        hs = obs.heel_strike
        ev = obs.last_heel_strike_event
        if math.isfinite(hs) and math.isfinite(ev):
            return max(hs, ev)
        return hs if math.isfinite(hs) else ev


def _nan_to(value: float, default: float) -> float:
    return default if not math.isfinite(value) else value
