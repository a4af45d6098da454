"""Closed-loop simulation study of the hybrid recovery control (seed Fig. 6.7 and Fig. 6.8).

The two-mass LIP (6.2) is the plant; the :class:`HybridRecoveryController` commands the ZMP.
The event timing follows the seed's experiment of Fig. 6.5/6.7: normal single stance S1 until
the slipping heel strike at 0.51 s, single-stance slip S3 until the compensatory step touches
down (0.77 s), double-stance slip S4 until the feet reach a high-friction floor (0.97 s), then
double-stance non-slip S2 with the LQR until the ZMP reaches the support-polygon edge (the
compensatory step of S1, planned by (6.14)), whose foot lands on the capture point.

The seed's experimental initial conditions are not in the text; the nominal values below
are chosen for a 1.75 m / 75 kg subject walking at 1.2 m/s and are stated in every result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from balance_control.core.controller import ControllerConfig, HybridRecoveryController, Phase
from balance_control.core.lip import (
    FloatArray,
    LipParams,
    LipState,
    capture_point,
    com_position,
    step_lip,
)


@dataclass(frozen=True)
class Scenario:
    """Initial conditions and event timing of one closed-loop recovery simulation.

    Attributes:
        name: label.
        heel_strike_time: [s] slipping heel strike (S1 -> S3).
        single_slip_duration: [s] S3 duration until the compensatory step lands (S3 -> S4).
        double_slip_duration: [s] S4 duration until both feet stick (S4 -> S2).
        com_velocity: [m/s] x1' at the start.
        step_length: [m] normal step length d_sl (CP target of the S1 before the slip).
        foot_ahead: [m] x_s - x1 of the slipping foot at its heel strike.
        foot_offset: [m] extra x_s - x1 at heel strike (Fig. 6.8(a), reduced heel-strike angle).
        slip_velocity: [m/s] initial slip velocity x_s' at heel strike (Fig. 6.8(b) doubles it).
        mu: [-] floor friction of the slippery patch.
        end_time: [s] end of the simulation.
        dt: [s] control and integration step.
        fall_distance: [m] |x1 - x_s| beyond which the walker has fallen.
    """

    name: str = "nominal"
    heel_strike_time: float = 0.51
    single_slip_duration: float = 0.26
    double_slip_duration: float = 0.20
    com_velocity: float = 1.2
    step_length: float = 0.70
    foot_ahead: float = 0.38
    foot_offset: float = 0.0
    slip_velocity: float = 0.25
    mu: float = 0.05
    end_time: float = 2.0
    dt: float = 0.001
    fall_distance: float = 0.6


@dataclass
class StudyResult:
    """Time series and events of one simulation."""

    scenario: Scenario
    t: FloatArray
    x1: FloatArray
    x_s: FloatArray
    x_c: FloatArray
    v_c: FloatArray
    v_s: FloatArray
    xi: FloatArray
    zmp: FloatArray
    zmp_target: FloatArray
    phase: FloatArray
    events: list[tuple[float, str]] = field(default_factory=list)
    fell: bool = False
    stopped: bool = False
    predicted_slip_duration: float = math.nan
    max_zmp_excess: float = 0.0

    def summary(self) -> dict[str, float | str | bool]:
        """Scalar results."""
        return {
            "scenario": self.scenario.name,
            "fell": bool(self.fell),
            "stopped": bool(self.stopped),
            "final_xi": float(self.xi[-1]),
            "final_com_velocity": float(self.v_c[-1]),
            "predicted_single_slip_duration": self.predicted_slip_duration,
            "actual_single_slip_duration": self.scenario.single_slip_duration,
            "max_zmp_excess": self.max_zmp_excess,
        }


def nominal_scenarios() -> list[Scenario]:
    """Fig. 6.7 nominal case and the four perturbations of Fig. 6.8."""
    base = Scenario()
    return [
        base,
        replace(base, name="a_reduced_heel_strike_angle", foot_offset=0.04),
        replace(base, name="b_doubled_slip_velocity", slip_velocity=2.0 * base.slip_velocity),
        replace(
            base, name="c_longer_single_slip", single_slip_duration=base.single_slip_duration + 0.6
        ),
        replace(base, name="d_long_double_slip", double_slip_duration=1.6, end_time=3.0),
    ]


def run_scenario(params: LipParams, config: ControllerConfig, scenario: Scenario) -> StudyResult:
    """Simulate one closed-loop recovery.

    Args:
        params: LIP parameters (its mu is replaced by the scenario's).
        config: controller configuration.
        scenario: initial conditions and events.

    Returns:
        The time series.
    """
    params = replace(params, mu=scenario.mu)
    ctrl = HybridRecoveryController(params, config)
    sc = scenario
    n = round(sc.end_time / sc.dt) + 1
    t_axis: FloatArray = np.arange(n, dtype=np.float64) * sc.dt
    rec = {
        k: np.full(n, np.nan)
        for k in ("x1", "x_s", "x_c", "v_c", "v_s", "xi", "zmp", "zmp_target", "phase")
    }
    events: list[tuple[float, str]] = [(0.0, "S1")]
    # S1 before the slip: previous stance ankle at 0, COM placed so that the CP (omega_w) lands
    # on the next foot at the heel strike under u = x_s (ch. 6.4 normal walking profile).
    w = params.omega_w
    xi_hs = sc.step_length  # CP at heel strike, relative to the old ankle
    xi0 = xi_hs * math.exp(-w * sc.heel_strike_time)
    delta0 = xi0 - sc.com_velocity / w
    state = LipState(x1=delta0, v1=sc.com_velocity, x_s=0.0, v_s=0.0)
    phase = Phase.S1
    t_s3 = sc.heel_strike_time
    t_s4 = t_s3 + sc.single_slip_duration
    t_s2 = t_s4 + sc.double_slip_duration
    fell = False
    predicted = math.nan
    max_excess = 0.0
    s1_recovery_started = False
    ctrl_step_end = t_s3
    for i, t in enumerate(t_axis):
        # -- discrete events ----------------------------------------------------------------
        if phase == Phase.S1 and not s1_recovery_started and t >= t_s3 - 1e-9:
            # slipping heel strike: x_s relabelled to the new foot, which starts to slide
            old_ankle = state.x_s
            new_ankle = state.x1 + sc.foot_ahead + sc.foot_offset
            state = LipState(state.x1, state.v1, new_ankle, sc.slip_velocity)
            ctrl.reset()  # x_s relabelled
            trailing = -math.atan2(state.x1 - old_ankle, config.pendulum_length)
            phase = Phase.S3
            events.append((t, "S3"))
            out = ctrl.step(
                t,
                phase,
                state.x1 - state.x_s,
                state.v1 - state.v_s,
                state.v1,
                trailing_angle=trailing,
            )
            if out.slip_prediction is not None:
                predicted = out.slip_prediction.total
        elif phase == Phase.S3 and t >= t_s4 - 1e-9:
            phase = Phase.S4
            events.append((t, "S4"))
        elif phase == Phase.S4 and (t >= t_s2 - 1e-9 or state.v_s <= 0.0):
            state = LipState(state.x1, state.v1, state.x_s, 0.0)
            phase = Phase.S2
            events.append((t, "S2"))
        elif phase == Phase.S1 and s1_recovery_started and t >= ctrl_step_end - 1e-9:
            # compensatory step lands on the capture point: x_s relabelled, double stance
            xi_now = capture_point(state.x1 - state.x_s, state.v1, w)
            state = LipState(state.x1, state.v1, state.x_s + xi_now, 0.0)
            ctrl.reset()  # x_s relabelled
            phase = Phase.S2
            events.append((t, "S2"))
        slipping = phase.slipping and state.v_s > 0.0
        delta = state.x1 - state.x_s
        recovering = t >= t_s3
        out = ctrl.step(
            t,
            phase,
            delta,
            state.v1 - (state.v_s if slipping else 0.0),
            state.v1,
            recovering=recovering,
        )
        if phase == Phase.S2 and out.step_required and len(events) <= 5:
            phase = Phase.S1
            events.append((t, "S1"))
            s1_recovery_started = True
            out = ctrl.step(t, phase, delta, state.v1, state.v1, recovering=True)
            ctrl_step_end = out.step_end_time
        elif phase == Phase.S1 and not s1_recovery_started:
            ctrl_step_end = t_s3
        max_excess = max(max_excess, out.zmp_target - out.zmp_limit, out.zmp_lower - out.zmp_target)
        u = state.x_s + out.zmp_target
        rec["x1"][i] = state.x1
        rec["x_s"][i] = state.x_s
        rec["x_c"][i] = com_position(params, state.x1, state.x_s)
        rec["v_c"][i] = (params.m1 * state.v1 + params.m2 * state.v_s) / params.total_mass
        rec["v_s"][i] = state.v_s
        rec["xi"][i] = out.xi
        rec["zmp"][i] = u
        rec["zmp_target"][i] = out.zmp_target
        rec["phase"][i] = float(phase)
        if abs(delta) > sc.fall_distance:
            fell = True
            events.append((t, "fall"))
            for v in rec.values():
                v[i + 1 :] = np.nan
            break
        if i + 1 < n:
            state = step_lip(params, state, u, slipping, sc.dt)
    valid = ~np.isnan(rec["x1"])
    last = int(np.flatnonzero(valid)[-1])
    stopped = bool((not fell) and abs(rec["v_c"][last]) < 0.05 and abs(rec["xi"][last]) < 0.05)
    return StudyResult(
        scenario=sc,
        t=t_axis[: last + 1],
        **{k: v[: last + 1] for k, v in rec.items()},
        events=events,
        fell=fell,
        stopped=stopped,
        predicted_slip_duration=predicted,
        max_zmp_excess=max_excess,
    )
