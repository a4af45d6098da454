"""Balance recovery profiles (seed ch. 6.4): step durations and desired capture points.

Re-derivations (the seed's formulas for Delta t1 and Delta t2 carry sign and argument errors):

* Back-swing of the trailing leg (first sub-phase): theta'' + omega_s^2 theta = 0 with
  theta(0) = theta_1 < 0 and theta'(0) = -x1'/L_p gives theta(tau) = A sin + B cos with
  B = theta_1, A = theta'(0) / omega_s. theta'(Delta t1) = 0 gives
  ``tan(omega_s Delta t1) = A / B = x1' / (L_p omega_s |theta_1|)``; the seed prints the
  argument without the minus sign of theta_1, which would make Delta t1 negative. The angle at
  lift-off is ``theta_1f = -sqrt(A^2 + B^2)``.
* Swing of the compensatory step (second sub-phase): theta'' + omega_p^2 theta = 0,
  omega_p = sqrt(g / L_p), theta(0) = theta_1f, theta'(0) = x_h' / L_p. With
  ``a = x_h' / (L_p omega_p)``, ``C = sqrt(a^2 + theta_1f^2)`` and phase
  ``phi = atan2(theta_1f, a)`` the touch-down condition theta = theta_1f + d_csl / L_p gives
  ``omega_p Delta t2 = asin((L_p theta_1f + d_csl) / (L_p C)) - atan(L_p omega_p theta_1f / x_h')``.
  The seed uses x1' in C and writes the atan argument as x1' omega_p / (L_p theta_1f), which is
  not dimensionless; the form above is the consistent one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from balance_control.core.errors import ProfileError
from balance_control.core.lip import LipParams


def compensatory_step_length(com_velocity: float, height: float, g: float = 9.81) -> float:
    """Compensatory step length d_csl of ch. 6.4 (empirical law of the seed's ref. [123]).

    ``d_csl = h_h (0.9003 x1' / sqrt(g h_h) - 0.0622)``, clipped at 0 (slow walking).

    Args:
        com_velocity: [m/s] COM horizontal velocity x1'.
        height: [m] body height h_h.
        g: [m/s^2] gravity.

    Returns:
        [m] d_csl >= 0.
    """
    if not (math.isfinite(com_velocity) and math.isfinite(height)) or height <= 0.0:
        raise ProfileError(
            f"d_csl needs a finite velocity and a positive height (v={com_velocity}, h={height})"
        )
    return max(0.0, height * (0.9003 * com_velocity / math.sqrt(g * height) - 0.0622))


@dataclass(frozen=True)
class SlipDurationPrediction:
    """Predicted single-stance slip duration Delta t = Delta t1 + Delta t2 (ch. 6.4).

    Attributes:
        dt1: [s] back-swing of the trailing leg until its lift-off.
        dt2: [s] swing of the compensatory step until its touch-down.
        theta_liftoff: [rad] trailing-leg angle theta_1(t_1^f) at lift-off.
        step_length: [m] compensatory step length d_csl.
        reachable: the swing pendulum reaches the step target (otherwise dt2 is the time of
            its largest excursion).
    """

    dt1: float
    dt2: float
    theta_liftoff: float
    step_length: float
    reachable: bool

    @property
    def total(self) -> float:
        """Delta t = Delta t1 + Delta t2 [s]."""
        return self.dt1 + self.dt2


def back_swing_duration(
    theta_1: float, com_velocity: float, pendulum_length: float, omega_s: float
) -> tuple[float, float]:
    """Delta t1 and the lift-off angle of the trailing-leg back-swing (ch. 6.4).

    Args:
        theta_1: [rad] trailing-leg angle in the COM frame (negative: foot behind the COM).
        com_velocity: [m/s] x1' (> 0 walking forward).
        pendulum_length: [m] L_p, trailing heel to COM.
        omega_s: [1/s] slip CP constant.

    Returns:
        (Delta t1 [s], theta_1(t_1^f) [rad]).
    """
    if pendulum_length <= 0.0 or omega_s <= 0.0:
        raise ProfileError("back-swing needs L_p > 0 and omega_s > 0")
    rate = -com_velocity / pendulum_length  # theta_1'(t) = -x1'/L_p
    if theta_1 == 0.0 and rate == 0.0:
        return 0.0, 0.0
    # theta(tau) = (rate/omega) sin(omega tau) + theta_1 cos(omega tau); theta'(dt1) = 0
    amp_a = rate / omega_s
    tau = math.atan2(amp_a, theta_1)  # angle where the sinusoid peaks, in (-pi, pi]
    if tau < 0.0:
        tau += math.pi
    dt1 = tau / omega_s
    theta_f = amp_a * math.sin(tau) + theta_1 * math.cos(tau)
    return dt1, theta_f


def swing_duration(
    theta_liftoff: float,
    heel_velocity: float,
    step_length: float,
    pendulum_length: float,
    g: float = 9.81,
) -> tuple[float, bool]:
    """Delta t2 of the compensatory swing (ch. 6.4, re-derived; see module docstring).

    Args:
        theta_liftoff: [rad] theta_1(t_1^f), trailing-leg angle at lift-off.
        heel_velocity: [m/s] x_h', heel velocity at toe-off (> 0).
        step_length: [m] d_csl.
        pendulum_length: [m] L_p.
        g: [m/s^2] gravity.

    Returns:
        (Delta t2 [s], reachable).
    """
    if pendulum_length <= 0.0 or heel_velocity <= 0.0:
        raise ProfileError(
            f"swing duration needs L_p > 0 and a toe-off heel velocity > 0, got {heel_velocity} m/s"
        )
    omega_p = math.sqrt(g / pendulum_length)
    a = heel_velocity / (pendulum_length * omega_p)
    amplitude = math.hypot(a, theta_liftoff)  # C
    target = theta_liftoff + step_length / pendulum_length
    phase = math.atan(pendulum_length * omega_p * theta_liftoff / heel_velocity)  # atan(b/a)
    ratio = target / amplitude
    reachable = abs(ratio) <= 1.0
    arg = math.asin(max(-1.0, min(1.0, ratio)))
    angle = arg - phase
    if angle < 0.0:
        angle += 2.0 * math.pi
    return angle / omega_p, reachable


def predict_slip_duration(
    params: LipParams,
    theta_1: float,
    com_velocity: float,
    heel_velocity: float,
    pendulum_length: float,
    height: float,
) -> SlipDurationPrediction:
    """Single-stance slip duration Delta t = Delta t1 + Delta t2 of ch. 6.4.

    Args:
        params: LIP parameters (omega_s, g).
        theta_1: [rad] trailing-leg angle at the time of the prediction (negative).
        com_velocity: [m/s] x1'.
        heel_velocity: [m/s] trailing heel velocity at toe-off x_h'.
        pendulum_length: [m] L_p.
        height: [m] body height h_h for d_csl.

    Returns:
        The prediction.
    """
    for name, v in (
        ("theta_1", theta_1),
        ("com_velocity", com_velocity),
        ("heel_velocity", heel_velocity),
    ):
        if not math.isfinite(v):
            raise ProfileError(f"slip duration prediction got a non-finite {name}={v}")
    dt1, theta_f = back_swing_duration(theta_1, com_velocity, pendulum_length, params.omega_s)
    d_csl = compensatory_step_length(com_velocity, height, params.g)
    dt2, ok = swing_duration(theta_f, heel_velocity, d_csl, pendulum_length, params.g)
    return SlipDurationPrediction(
        dt1=dt1, dt2=dt2, theta_liftoff=theta_f, step_length=d_csl, reachable=ok
    )


def slip_capture_point_target(params: LipParams, xi: float, dt: float, beta: float) -> float:
    """Desired CP xi_d at the end of the single-stance slip, (6.15).

    ``xi(t_s) = b xi(t) + (1 - b) (-(m1 + m2)/m1 beta - mu z_c)``, ``b = exp(omega_s dt)``: the
    CP reached when the ZMP is held at the back edge of the slipping foot, u - x_s = -beta.
    """
    b = math.exp(params.omega_s * max(dt, 0.0))
    return b * xi + (1.0 - b) * (-params.mass_ratio * beta - params.mu * params.z_c)


def normal_step_duration(params: LipParams, xi: float, step_length: float) -> float:
    """Single-stance duration of normal walking, ch. 6.4: dt = ln(d_sl / xi) / omega_w.

    With u = x_s the CP grows as xi exp(omega_w t) and reaches xi_d = d_sl after dt. Returns NaN
    when xi <= 0 or xi >= d_sl (no positive solution).
    """
    if xi <= 0.0 or step_length <= xi:
        return math.nan
    return math.log(step_length / xi) / params.omega_w
