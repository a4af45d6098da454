"""Capture-point hybrid balance recovery controller over S1..S4 (seed ch. 6.3, (6.8)-(6.15)).

The controller commands the ZMP relative to the stance ankle, ``u_r = u - x_s``, and keeps it
inside the support polygon ``|u_r| <= beta``. Phase laws:

* S3, single-stance slip, (6.9): ``u_r = m1/M ((xi_d - b xi)/(1 - b) + mu z_c)``,
  ``b = exp(omega_s (t_s - t))``; xi_d from (6.15) and t_s from the profile of ch. 6.4.
  Closed loop (6.10): eigenvalues -omega_s and omega_s / (1 - b)
  (see :func:`closed_loop_single_stance_slip`).
* S4, double-stance slip, (6.11): ``Delta u = k1 xi + k2`` with
  ``Delta u = M/m1 u_r - mu z_c``, so xi' = omega_s ((1 - k1) xi - k2): stable for k1 > 1.
* S2, double-stance non-slip, (6.12): LQR on [xi, u_r] with input a_r = u_r' (ZMP velocity);
  when |u_r| reaches beta a compensatory step is required (switch to S1).
* S1, single-stance non-slip, (6.14): ``u_r = m1/M (xi_d - b xi)/(1 - b)``, b = exp(omega_w dt),
  xi_d = step length d_sl.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from scipy.linalg import solve_continuous_are

from balance_control.core.errors import ParameterError
from balance_control.core.lip import FloatArray, LipParams, capture_point
from balance_control.core.profiles import (
    SlipDurationPrediction,
    compensatory_step_length,
    normal_step_duration,
    predict_slip_duration,
    slip_capture_point_target,
)


class Phase(IntEnum):
    """Hybrid walking phases of Fig. 4.2 (values match slip_msgs/RecoveryTarget)."""

    UNKNOWN = 0
    S1 = 1  # non-slip single stance
    S2 = 2  # non-slip double stance
    S3 = 3  # slip single stance
    S4 = 4  # slip double stance

    @property
    def slipping(self) -> bool:
        """The phase uses the slip dynamics Sigma_s (6.6)."""
        return self in (Phase.S3, Phase.S4)


@dataclass(frozen=True)
class ControllerConfig:
    """Gains and limits of the hybrid controller.

    Attributes:
        k1: [-] double-stance slip feedback gain of (6.11) (> 1 for stability).
        k2: [m] double-stance slip offset of (6.11).
        lqr_q: [xi, u_r] state weights of (6.12) (diagonal of Q).
        lqr_r: [-] input weight R of (6.12).
        zmp_limit: [m] beta, |u - x_s| bound of the stance-foot support polygon (S1, S3) and
            the forward bound in double stance.
        zmp_limit_double_back: [m] backward bound -u_r <= beta_ds in double stance (S2, S4),
            where the polygon reaches back to the trailing foot.
        step_length: [m] d_sl, normal-walking xi_d (ch. 6.4).
        nominal_single_stance: [s] S1 duration when ln(d_sl / xi) has no positive solution.
        min_time_to_go: [s] below this t_s - t, (6.9)/(6.14) hold the last command (b -> 1
            is singular); also the shortest planned duration.
        pendulum_length: [m] L_p of ch. 6.4 (trailing heel to COM).
        height: [m] body height h_h for d_csl.
        toe_off_heel_velocity: [m/s] x_h' of ch. 6.4.
        default_trailing_angle: [rad] theta_1 when no estimate is available.
        max_slip_duration: [s] cap of the predicted single-stance slip duration.
    """

    k1: float = 1.9
    k2: float = 0.11
    lqr_q: tuple[float, float] = (1000.0, 1.0)
    lqr_r: float = 0.01
    zmp_limit: float = 0.15
    zmp_limit_double_back: float = 0.80
    step_length: float = 0.70
    nominal_single_stance: float = 0.40
    min_time_to_go: float = 0.02
    pendulum_length: float = 1.0
    height: float = 1.75
    toe_off_heel_velocity: float = 2.0
    default_trailing_angle: float = -0.35
    max_slip_duration: float = 1.0

    def __post_init__(self) -> None:
        """Validate the configuration."""
        error = validate_controller_config(self)
        if error is not None:
            raise ParameterError(error)


def validate_controller_config(cfg: ControllerConfig) -> str | None:
    """Return why a controller configuration is invalid, or None."""
    values = [
        cfg.k1,
        cfg.k2,
        *cfg.lqr_q,
        cfg.lqr_r,
        cfg.zmp_limit,
        cfg.zmp_limit_double_back,
        cfg.step_length,
        cfg.nominal_single_stance,
        cfg.min_time_to_go,
        cfg.pendulum_length,
        cfg.height,
        cfg.toe_off_heel_velocity,
        cfg.default_trailing_angle,
        cfg.max_slip_duration,
    ]
    if not all(math.isfinite(v) for v in values):
        return "controller parameters must be finite"
    if cfg.k1 <= 1.0:
        return f"k1={cfg.k1} must exceed 1 for a stable double-stance slip control (6.11)"
    if min(cfg.lqr_q) < 0.0 or cfg.lqr_q[0] <= 0.0 or cfg.lqr_r <= 0.0:
        return "LQR weights need Q >= 0 with Q[0] > 0 and R > 0 (6.12)"
    if cfg.zmp_limit <= 0.0 or cfg.zmp_limit_double_back <= 0.0:
        return "ZMP limits beta must be positive"
    if cfg.step_length <= 0.0 or cfg.nominal_single_stance <= 0.0 or cfg.min_time_to_go <= 0.0:
        return "step_length, nominal_single_stance and min_time_to_go must be positive"
    if cfg.pendulum_length <= 0.0 or cfg.height <= 0.0 or cfg.toe_off_heel_velocity <= 0.0:
        return "pendulum_length, height and toe_off_heel_velocity must be positive"
    if cfg.max_slip_duration <= 0.0:
        return "max_slip_duration must be positive"
    return None


def closed_loop_single_stance_slip(params: LipParams, dt: float) -> tuple[FloatArray, FloatArray]:
    """(A_cl, B_cl) of (6.10): x' = A_cl [delta, xi] + B_cl xi_d with b = exp(omega_s dt) frozen."""
    w = params.omega_s
    b = math.exp(w * dt)
    a_cl = np.array([[-w, w], [0.0, w / (1.0 - b)]])
    b_cl = np.array([0.0, -w / (1.0 - b)])
    return a_cl, b_cl


def lqr_matrices(params: LipParams) -> tuple[FloatArray, FloatArray]:
    """(A_r, B_r) of the augmented CP/ZMP system (6.12), state [xi, u_r], input a_r."""
    w = params.omega_w
    a_r = np.array([[w, -w * params.mass_ratio], [0.0, 0.0]])
    b_r = np.array([[0.0], [1.0]])
    return a_r, b_r


def lqr_gain(params: LipParams, q: tuple[float, float], r: float) -> FloatArray:
    """LQR gain K = R^-1 B_r^T S of (6.12), S from the continuous algebraic Riccati equation."""
    a_r, b_r = lqr_matrices(params)
    q_mat = np.diag(q)
    r_mat = np.array([[r]])
    s = solve_continuous_are(a_r, b_r, q_mat, r_mat)
    k: FloatArray = np.linalg.solve(r_mat, b_r.T @ s)
    return k.reshape(2)


@dataclass
class ControlOutput:
    """One step of the hybrid controller.

    Attributes:
        phase: phase the law was computed for.
        omega: [1/s] CP constant in use.
        xi: [m] capture point relative to x_s.
        xi_desired: [m] xi_d (NaN in S2/S4 where no target is planned).
        zmp_demand: [m] u_r the phase law asks for (before saturation).
        zmp_target: [m] commanded u_r, |zmp_target| <= zmp_limit.
        zmp_limit: [m] beta in use (forward bound).
        zmp_lower: [m] backward bound of u_r in use (-beta or -beta_ds).
        step_required: the demand reached the support-polygon edge (compensatory step).
        step_end_time: [s] t_s of the planned single stance (NaN if none).
        slip_prediction: ch. 6.4 prediction made when S3 was entered (None otherwise).
    """

    phase: Phase
    omega: float
    xi: float
    xi_desired: float
    zmp_demand: float
    zmp_target: float
    zmp_limit: float
    zmp_lower: float
    step_required: bool
    step_end_time: float
    slip_prediction: SlipDurationPrediction | None = None


@dataclass
class _PhaseMemory:
    phase: Phase = Phase.UNKNOWN
    step_end_time: float = math.nan
    xi_desired: float = math.nan
    zmp_state: float = 0.0
    last_time: float = math.nan
    prediction: SlipDurationPrediction | None = None
    extra: dict[str, float] = field(default_factory=dict)


class HybridRecoveryController:
    """Hybrid CP controller: one ZMP command per step from the LIP state and the phase."""

    def __init__(self, params: LipParams, config: ControllerConfig) -> None:
        """Create the controller and solve the LQR of (6.12) once."""
        self.params = params
        self.config = config
        self.lqr_k = lqr_gain(params, config.lqr_q, config.lqr_r)
        self._mem = _PhaseMemory()
        self._ratio_inv = params.m1 / params.total_mass

    def reset(self) -> None:
        """Forget the phase memory (planned profiles, ZMP state)."""
        self._mem = _PhaseMemory()

    @property
    def phase(self) -> Phase:
        """Phase of the last step."""
        return self._mem.phase

    def omega_for(self, phase: Phase) -> float:
        """CP constant of a phase: omega_s in S3/S4, omega_w otherwise."""
        return self.params.omega_s if phase.slipping else self.params.omega_w

    def zmp_bounds_for(self, phase: Phase) -> tuple[float, float]:
        """Support-polygon bounds (lower, upper) of u_r in a phase.

        Single stance (S1, S3): the stance foot, |u_r| <= beta (ch. 6.3.2). Double stance (S2,
        S4): the trailing foot extends the polygon backward to -beta_ds; the forward bound stays
        the leading foot's beta, whose crossing requires the compensatory step of (6.12).
        """
        beta = self.config.zmp_limit
        if phase in (Phase.S2, Phase.S4):
            return -self.config.zmp_limit_double_back, beta
        return -beta, beta

    def step(
        self,
        t: float,
        phase: Phase,
        delta: float,
        delta_dot: float,
        com_velocity: float,
        zmp_measured: float = math.nan,
        trailing_angle: float = math.nan,
        slip_duration: float = math.nan,
        recovering: bool = False,
    ) -> ControlOutput:
        """Compute the ZMP command for one sample.

        Args:
            t: [s] sample time.
            phase: current hybrid phase.
            delta: [m] x1 - x_s.
            delta_dot: [m/s] x1' - x_s'.
            com_velocity: [m/s] x1', used by the slip-duration prediction.
            zmp_measured: [m] measured u - x_s (NaN: use the model ZMP, the last command).
            trailing_angle: [rad] theta_1 of ch. 6.4 (NaN: config default).
            slip_duration: [s] known single-stance slip duration; NaN: predict it (ch. 6.4).
            recovering: a slip is being recovered: an S1 entered now is the compensatory step,
                planned with xi_d = d_csl (ch. 6.4) instead of the normal step length.

        Returns:
            The control output. Non-finite state gives a zero ZMP demand (safe: ZMP at the ankle).
        """
        cfg = self.config
        mem = self._mem
        omega = self.omega_for(phase)
        lower, upper = self.zmp_bounds_for(phase)
        beta = upper
        finite = math.isfinite(delta) and math.isfinite(delta_dot) and math.isfinite(t)
        xi = capture_point(delta, delta_dot, omega) if finite else math.nan
        if math.isfinite(zmp_measured):
            mem.zmp_state = zmp_measured
        dt = t - mem.last_time if math.isfinite(mem.last_time) and math.isfinite(t) else 0.0
        dt = min(max(dt, 0.0), 0.05)
        if phase != mem.phase:
            mem.zmp_state = min(max(mem.zmp_state, lower), upper)
        if (
            phase == Phase.S1
            and finite
            and math.isfinite(mem.step_end_time)
            and t > mem.step_end_time
        ):
            mem.phase = Phase.UNKNOWN  # overdue normal step: plan the next one
        if phase != mem.phase and finite:
            self._enter(phase, t, xi, com_velocity, trailing_angle, slip_duration, recovering)
        if not finite:
            demand = 0.0
        elif phase == Phase.S3:
            demand = self._single_stance_slip(t, xi)
        elif phase == Phase.S4:
            delta_u = cfg.k1 * xi + cfg.k2  # (6.11)
            demand = self._ratio_inv * (delta_u + self.params.mu * self.params.z_c)
        elif phase == Phase.S2:
            a_r = -float(self.lqr_k @ np.array([xi, mem.zmp_state]))  # (6.12)
            demand = mem.zmp_state + a_r * dt
        elif phase == Phase.S1:
            demand = self._single_stance_nonslip(t, xi)
        else:
            demand = 0.0
        if not math.isfinite(demand):
            demand = 0.0  # never command a non-finite ZMP: ankle (u = x_s) is the safe choice
            finite = False
        target = min(max(demand, lower), upper)
        step_required = finite and (demand > upper or demand < lower)
        mem.zmp_state = target
        mem.last_time = t if math.isfinite(t) else mem.last_time
        if finite:
            mem.phase = phase  # an invalid state enters the phase (plans its profile) later
        planned = phase in (Phase.S1, Phase.S3)
        return ControlOutput(
            phase=phase,
            omega=omega,
            xi=xi,
            xi_desired=mem.xi_desired if planned else math.nan,
            zmp_demand=demand,
            zmp_target=target,
            zmp_limit=beta,
            zmp_lower=lower,
            step_required=step_required,
            step_end_time=mem.step_end_time if planned else math.nan,
            slip_prediction=mem.prediction if phase == Phase.S3 else None,
        )

    # -- phase entry: recovery profiles of ch. 6.4 ------------------------------------------
    def _enter(
        self,
        phase: Phase,
        t: float,
        xi: float,
        com_velocity: float,
        trailing_angle: float,
        slip_duration: float,
        recovering: bool,
    ) -> None:
        cfg = self.config
        mem = self._mem
        mem.prediction = None
        if phase == Phase.S3:
            if math.isfinite(slip_duration) and slip_duration > 0.0:
                duration = slip_duration
            else:
                theta = (
                    trailing_angle if math.isfinite(trailing_angle) else cfg.default_trailing_angle
                )
                velocity = com_velocity if math.isfinite(com_velocity) else 0.0
                mem.prediction = predict_slip_duration(
                    self.params,
                    theta,
                    velocity,
                    cfg.toe_off_heel_velocity,
                    cfg.pendulum_length,
                    cfg.height,
                )
                duration = mem.prediction.total
            duration = min(max(duration, cfg.min_time_to_go), cfg.max_slip_duration)
            mem.step_end_time = t + duration
            mem.xi_desired = slip_capture_point_target(
                self.params, xi, duration, cfg.zmp_limit
            )  # (6.15)
        elif phase == Phase.S1:
            xi_d = cfg.step_length
            if recovering and math.isfinite(com_velocity):
                d_csl = compensatory_step_length(com_velocity, cfg.height, self.params.g)
                if d_csl > xi > 0.0:
                    xi_d = d_csl
            duration = normal_step_duration(self.params, xi, xi_d)
            if not math.isfinite(duration):
                duration = cfg.nominal_single_stance
            mem.step_end_time = t + duration
            mem.xi_desired = xi_d
        else:
            mem.step_end_time = math.nan
            mem.xi_desired = math.nan

    def _single_stance_slip(self, t: float, xi: float) -> float:
        """(6.9): ZMP that brings xi to xi_d at t_s under Sigma_s."""
        mem = self._mem
        to_go = mem.step_end_time - t
        if to_go < self.config.min_time_to_go:
            return mem.zmp_state  # b -> 1 is singular: hold the last command until touch-down
        b = math.exp(self.params.omega_s * to_go)
        return self._ratio_inv * (
            (mem.xi_desired - b * xi) / (1.0 - b) + self.params.mu * self.params.z_c
        )

    def _single_stance_nonslip(self, t: float, xi: float) -> float:
        """(6.14): ZMP that brings xi to xi_d at t_s under Sigma_ns."""
        mem = self._mem
        to_go = mem.step_end_time - t
        if to_go < self.config.min_time_to_go:
            return mem.zmp_state  # b -> 1 is singular: hold the last command until touch-down
        b = math.exp(self.params.omega_w * to_go)
        return self._ratio_inv * (mem.xi_desired - b * xi) / (1.0 - b)
