"""Two-mass linear inverted pendulum (seed ch. 6.2, equations (6.1)-(6.7)).

Notation follows the seed: body mass ``m1`` at constant height ``z_c`` and horizontal
position ``x1``; limb mass ``m2`` on the ground at ``x_s`` (the stance ankle); ZMP ``u``;
``delta = x1 - x_s``; total mass ``M = m1 + m2``.

Re-derivation of (6.2) (the seed's (6.1) is garbled). The COM C is at
``x_c = (m1 x1 + m2 x_s) / M`` and height ``h_c = m1 z_c / M``; ``h_1 = z_c - h_c = m2 z_c / M``.
With the floor force (F_x, F_z) acting at the ZMP P = (u, 0), the angular momentum balance
about C is::

    m1 h_1 (x1'' - x_c'') - m2 h_c (x_s'' - x_c'') = -F_x h_c + F_z (x_c - u)        (6.1)

(the seed prints ``F_z (x_s - u)`` and an undefined ``h_2``; only ``x_c - u`` and ``h_2 = h_c``
reproduce the seed's reduced equation). Since ``x1'' - x_c'' = m2 (x1'' - x_s'') / M`` and
``x_s'' - x_c'' = -m1 (x1'' - x_s'') / M`` the left side is ``m1 m2 z_c (x1'' - x_s'') / M``, and
with ``F_z = M g``::

    x1'' - x_s'' = M g / (m2 z_c) (x1 - u) + M g / (m1 z_c) (x_s - u) - F_x / m2

Combined with the horizontal balance ``m1 x1'' + m2 x_s'' = F_x``::

    m1 x1'' =  m1 g / z_c (x1 - u) + m2 g / z_c (x_s - u)                             (6.2a)
    m2 x_s'' = -m1 g / z_c (x1 - u) - m2 g / z_c (x_s - u) + F_x                      (6.2b)

which is the seed's (6.2). In non-slip phases ``x_s' = x_s'' = 0`` (static friction supplies
(6.2b)); in slip phases ``F_x = -sgn(v_s) mu M g``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from balance_control.core.errors import ParameterError, StateError

GRAVITY = 9.81
"""[m/s^2] gravitational acceleration g."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LipParams:
    """Parameters of the two-mass LIP.

    Attributes:
        m1: [kg] body mass (everything but the stance limb).
        m2: [kg] stance limb mass.
        z_c: [m] constant height of m1.
        mu: [-] dynamic friction coefficient under a slipping foot.
        g: [m/s^2] gravity.
    """

    m1: float
    m2: float
    z_c: float
    mu: float = 0.05
    g: float = GRAVITY

    def __post_init__(self) -> None:
        """Validate the parameters."""
        error = validate_lip_params(self.m1, self.m2, self.z_c, self.mu, self.g)
        if error is not None:
            raise ParameterError(error)

    @property
    def total_mass(self) -> float:
        """M = m1 + m2 [kg]."""
        return self.m1 + self.m2

    @property
    def mass_ratio(self) -> float:
        """(m1 + m2) / m1 [-], the ZMP gain of (6.5) and (6.6)."""
        return (self.m1 + self.m2) / self.m1

    @property
    def omega_w(self) -> float:
        """omega_w = sqrt(g / z_c) [1/s], non-slip CP constant of (6.5)."""
        return math.sqrt(self.g / self.z_c)

    @property
    def omega_s(self) -> float:
        """omega_s = sqrt((m1 + m2) / m2 * g / z_c) [1/s], slip CP constant of (6.6)."""
        return math.sqrt(self.total_mass / self.m2 * self.g / self.z_c)


def validate_lip_params(
    m1: float, m2: float, z_c: float, mu: float, g: float = GRAVITY
) -> str | None:
    """Return why LIP parameters are invalid, or None when they are valid."""
    values = {"m1": m1, "m2": m2, "z_c": z_c, "mu": mu, "g": g}
    for name, value in values.items():
        if not math.isfinite(value):
            return f"LIP parameter {name} must be finite, got {value}"
    if m1 <= 0.0 or m2 <= 0.0:
        return f"LIP masses must be positive (m1={m1}, m2={m2} kg): check config/subject.yaml"
    if not 0.3 <= z_c <= 2.5:
        return f"LIP height z_c={z_c} m outside 0.3..2.5 m: check config/subject.yaml"
    if not 0.0 <= mu <= 1.5:
        return f"friction coefficient mu={mu} outside 0..1.5"
    if g <= 0.0:
        return f"gravity g={g} must be positive"
    return None


def lip_params_from_subject(
    mass: float,
    thigh_mass: float,
    shank_mass: float,
    foot_mass: float,
    hat_mass: float,
    hip_height: float,
    hat_com_above_hip: float,
    thigh_length: float,
    thigh_com_from_hip: float,
    shank_com_from_knee: float,
    ankle_height: float,
    mu: float = 0.05,
) -> LipParams:
    """Derive m1, m2 and z_c from the subject profile (config/subject.yaml).

    m2 is one whole limb (thigh + shank + foot), m1 the rest of the body. z_c is the height of
    the m1 centre of mass for an upright posture: the HAT above the hip and the other limb's
    segments straight below it.

    Args:
        mass: [kg] body mass.
        thigh_mass: [kg] one thigh.
        shank_mass: [kg] one shank.
        foot_mass: [kg] one foot.
        hat_mass: [kg] head, arms and trunk.
        hip_height: [m] hip joint above the floor.
        hat_com_above_hip: [m] HAT COM above the hip.
        thigh_length: [m] hip to knee.
        thigh_com_from_hip: [m] thigh COM below the hip.
        shank_com_from_knee: [m] shank COM below the knee.
        ankle_height: [m] ankle above the sole.
        mu: [-] slip friction coefficient.

    Returns:
        The LIP parameters.
    """
    m2 = thigh_mass + shank_mass + foot_mass
    m1 = mass - m2
    if m1 <= 0.0:
        raise ParameterError(f"subject mass {mass} kg must exceed one limb's mass {m2} kg")
    other_mass = mass - hat_mass - 2.0 * m2
    knee_height = hip_height - thigh_length
    z_m1 = (
        hat_mass * (hip_height + hat_com_above_hip)
        + thigh_mass * (hip_height - thigh_com_from_hip)
        + shank_mass * (knee_height - shank_com_from_knee)
        + foot_mass * 0.5 * ankle_height
        + max(other_mass, 0.0) * hip_height
    ) / (hat_mass + m2 + max(other_mass, 0.0))
    return LipParams(m1=m1, m2=m2, z_c=z_m1, mu=mu)


def capture_point(delta: float, delta_dot: float, omega: float) -> float:
    """Capture point xi = delta + delta_dot / omega of (6.3), relative to x_s [m]."""
    return delta + delta_dot / omega


def com_position(params: LipParams, x1: float, x_s: float) -> float:
    """Centre of mass x_c = (m1 x1 + m2 x_s) / (m1 + m2) [m] (ch. 6.2)."""
    return (params.m1 * x1 + params.m2 * x_s) / params.total_mass


def friction_force(params: LipParams, v_s: float) -> float:
    """Sliding friction F_x = -sgn(v_s) mu (m1 + m2) g [N] (ch. 6.2)."""
    return -float(np.sign(v_s)) * params.mu * params.total_mass * params.g


def accelerations(
    params: LipParams, x1: float, x_s: float, u: float, f_x: float, slipping: bool
) -> tuple[float, float]:
    """Accelerations (x1'', x_s'') of (6.2) for a given ZMP u and friction F_x.

    Args:
        params: LIP parameters.
        x1: [m] body mass position.
        x_s: [m] limb mass (stance ankle) position.
        u: [m] ZMP.
        f_x: [N] horizontal floor force on the limb (used only while slipping).
        slipping: the limb slides; otherwise the non-slip constraint x_s'' = 0 holds.

    Returns:
        (x1'', x_s'') [m/s^2].
    """
    k = params.g / params.z_c
    x1_dd = k * (x1 - u) + params.m2 / params.m1 * k * (x_s - u)  # (6.2a)
    if not slipping:
        return x1_dd, 0.0
    xs_dd = (-params.m1 * k * (x1 - u) - params.m2 * k * (x_s - u) + f_x) / params.m2  # (6.2b)
    return x1_dd, xs_dd


def sigma_ns_matrices(params: LipParams) -> tuple[FloatArray, FloatArray]:
    """(A, B) of the non-slip CP dynamics Sigma_ns (6.5), state [delta, xi], input u - x_s."""
    w = params.omega_w
    a = np.array([[-w, w], [0.0, w]])
    b = np.array([[0.0], [-w * params.mass_ratio]])
    return a, b


def sigma_s_matrices(params: LipParams) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A, B, c) of the slip CP dynamics Sigma_s (6.6) for v_s > 0: x' = A x + B (u - x_s) + c."""
    w = params.omega_s
    a = np.array([[-w, w], [0.0, w]])
    b = np.array([[0.0], [-w * params.mass_ratio]])
    c = np.array([0.0, w * params.mu * params.z_c])
    return a, b, c


@dataclass
class LipState:
    """Full state of the two-mass LIP in the ground frame.

    Attributes:
        x1: [m] body mass position.
        v1: [m/s] body mass velocity.
        x_s: [m] stance ankle / limb mass position.
        v_s: [m/s] slip velocity.
    """

    x1: float
    v1: float
    x_s: float
    v_s: float

    def as_array(self) -> FloatArray:
        """The state as [x1, v1, x_s, v_s]."""
        return np.array([self.x1, self.v1, self.x_s, self.v_s])

    def check_finite(self) -> None:
        """Raise StateError if any component is not finite."""
        if not np.all(np.isfinite(self.as_array())):
            raise StateError(f"LIP state must be finite, got {self}")


def step_lip(
    params: LipParams, state: LipState, u: float, slipping: bool, dt: float, mu: float | None = None
) -> LipState:
    """Advance the two-mass LIP by dt under a constant ZMP u (classical RK4 on (6.2)).

    While slipping the friction is F_x = -sgn(v_s) mu M g; a slip whose velocity would change
    sign inside the step stops (v_s = 0, the seed assumes v_s never changes direction).

    Args:
        params: LIP parameters.
        state: state at the start of the step.
        u: [m] ZMP, held over the step.
        slipping: the stance limb slides.
        dt: [s] step length (> 0).
        mu: friction coefficient override for this step (e.g. a floor patch change).

    Returns:
        The state after dt.
    """
    if not dt > 0.0:
        raise StateError(f"integration step dt={dt} s must be positive")
    friction = params.mu if mu is None else mu
    if slipping and state.v_s == 0.0:
        slipping = False  # a stopped slip sticks (the seed assumes v_s never reverses)
    f_x = -float(np.sign(state.v_s)) * friction * params.total_mass * params.g if slipping else 0.0

    def deriv(y: FloatArray) -> FloatArray:
        a1, a_s = accelerations(params, float(y[0]), float(y[2]), u, f_x, slipping)
        return np.array([y[1], a1, y[3] if slipping else 0.0, a_s])

    y0 = state.as_array()
    if not slipping:
        y0[3] = 0.0
    k1 = deriv(y0)
    k2 = deriv(y0 + 0.5 * dt * k1)
    k3 = deriv(y0 + 0.5 * dt * k2)
    k4 = deriv(y0 + dt * k3)
    y1 = y0 + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    if slipping and state.v_s != 0.0 and np.sign(y1[3]) != np.sign(state.v_s):
        y1[3] = 0.0
    return LipState(float(y1[0]), float(y1[1]), float(y1[2]), float(y1[3]))


def simulate_zmp_profile(
    params: LipParams,
    initial: LipState,
    times: FloatArray,
    zmp: FloatArray,
    slipping: NDArray[np.bool_],
) -> FloatArray:
    """Simulate the two-mass LIP driven by a ZMP profile (the model validation of Fig. 6.6).

    Args:
        params: LIP parameters.
        initial: state at times[0].
        times: [s] strictly increasing sample times.
        zmp: [m] ZMP u at each sample (held until the next).
        slipping: whether the stance limb slides at each sample.

    Returns:
        Array (len(times), 4) of [x1, v1, x_s, v_s].
    """
    if times.ndim != 1 or zmp.shape != times.shape or slipping.shape != times.shape:
        raise StateError("times, zmp and slipping must be 1-D arrays of the same length")
    if np.any(np.diff(times) <= 0.0):
        raise StateError("times must be strictly increasing")
    initial.check_finite()
    out = np.empty((times.size, 4))
    state = initial
    out[0] = state.as_array()
    for i in range(1, times.size):
        state = step_lip(
            params, state, float(zmp[i - 1]), bool(slipping[i - 1]), float(times[i] - times[i - 1])
        )
        out[i] = state.as_array()
    return out
