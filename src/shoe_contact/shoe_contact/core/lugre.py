"""LuGre/beam network model of a soft-solid contact (seed ch. 3, (3.1)-(3.9), Algorithm 2).

State of beam i (tip mass m, clamped to the rigid top that moves by s): tip displacement u_i
and velocity v_i (2D, from rest, so the bending deflection is l_i = u_i - s), bristle
deflection z_i (δ_i of (3.7)). Forces on the tip:

* bending (3.3): f_b^i = -k_b^i (u_i - s), k_b^i = k_b / N (the measured total stiffness);
* neighbour springs (3.4)-(3.6): f_e = -K u with the sparse spring operator K, k_e = E h;
* LuGre friction (3.7)-(3.8): ż_i = v_i - c_i z_i, c_i = σ0^i |v_i| / (g(|v_i|) f_z^i),
  f_f^i = σ0^i z_i + σ1^i ż_i + σ2^i v_i, g(v) = μ_C + (μ_S - μ_C) exp(-(v/v_s)^α),
  σ_j^i = σ_j / N;
* motion (3.1): m v̇_i = f_b^i + f_e^i - f_f^i.

Integrator (replaces the forward Euler of Algorithm 2, whose step would have to stay below
2/ω_max with ω_max ~ 1e4 rad/s here): Lie splitting per step h of
(1) the bristle relaxation ż = -c z with c frozen over the step, solved exactly
    (z <- z e^{-c h}, v <- v + σ1 (z_old - z_new) / m, the σ1 c z part of the friction), and
(2) the remaining linear system (bending, springs, bristle stiffness σ0, damping σ1 + σ2)
    by backward Euler:
    [(m + h(σ1+σ2) + h^2(k_b+σ0)) I + h^2 K] v' = m v - h(k_b(u - s') + K u + σ0 z).
Both parts are unconditionally stable, so the step only follows accuracy: h_max while the
patch sticks, h_fast = 2 ζ / ω_max (ω_max^2 = (k_b + σ0 + λ_max(K)) / m, ζ = ``fast_step_factor``)
while loaded beams slide faster than ``fast_velocity``. The linear solve uses the
eigen-decomposition of K once (all beams share m, k_b, σ), so any h costs two dense
mat-vecs; large networks fall back to a cached sparse LU per step size.

After each step |z_i| is bounded by g f_z^i / σ0^i (an invariant of the exact LuGre flow that
the frozen-c splitting can break where c h >> 1), and f_f is evaluated from (3.7) at the end
state, so steady sliding gives exactly (3.9).

Stick/slip (Remark 3.1): |f_f^i| < μ_C f_z^i -> stick; otherwise slip if d|f_f^i|/dt <= 0,
stick if it still grows. Magnitudes are used instead of per-axis components so that a beam
loaded along a diagonal is classified like one loaded along an axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.geometry import BoolArray, FloatArray

_DENSE_LIMIT = 800  # dofs up to which K is eigen-decomposed


@dataclass(frozen=True)
class LugreParams:
    """Per-beam parameters of the LuGre/beam network (totals divided by N, ch. 3.2)."""

    mass: float  # [kg] tip mass m of one beam
    k_b: float  # [N/m] bending stiffness of one beam
    sigma0: float  # [N/m] bristle stiffness of one beam
    sigma1: float  # [N s/m] micro-damping of one beam
    sigma2: float  # [N s/m] viscous friction of one beam
    mu_s: float
    mu_c: float
    v_s: float  # [m/s] Stribeck velocity
    alpha: float  # Stribeck exponent
    k_e: float  # [N/m] neighbour spring E h

    @classmethod
    def from_totals(
        cls,
        n_beams: int,
        mass: float,
        k_total: float,
        sigma0_total: float,
        sigma2_total: float,
        mu_s: float,
        mu_c: float,
        v_s: float,
        alpha: float,
        k_e: float,
        sigma1_total: float | None = None,
    ) -> LugreParams:
        """Split lumped coefficients over N beams; σ1 defaults to critical damping 2 sqrt(σ0 m)."""
        n = float(n_beams)
        s0 = sigma0_total / n
        s1 = 2.0 * np.sqrt(max(s0 * mass, 0.0)) if sigma1_total is None else sigma1_total / n
        p = cls(mass, k_total / n, s0, float(s1), sigma2_total / n, mu_s, mu_c, v_s, alpha, k_e)
        err = p.validate()
        if err:
            raise ModelParameterError(err)
        return p

    def validate(self) -> str | None:
        """Return an error message, or None when valid."""
        positive = {"mass": self.mass, "k_b": self.k_b, "sigma0": self.sigma0, "v_s": self.v_s,
                    "alpha": self.alpha}
        for name, val in positive.items():
            if not (np.isfinite(val) and val > 0.0):
                return f"LuGre {name} must be > 0, got {val}"
        for name, val in {"sigma1": self.sigma1, "sigma2": self.sigma2, "k_e": self.k_e}.items():
            if not (np.isfinite(val) and val >= 0.0):
                return f"LuGre {name} must be >= 0, got {val}"
        if not 0.0 < self.mu_c <= self.mu_s:
            return f"need 0 < mu_C <= mu_S, got mu_C={self.mu_c}, mu_S={self.mu_s}"
        return None


def stribeck(speed: FloatArray, p: LugreParams) -> FloatArray:
    """g(|v|) of (3.8)."""
    out: FloatArray = p.mu_c + (p.mu_s - p.mu_c) * np.exp(-((speed / p.v_s) ** p.alpha))
    return out


def classify_stick_slip(
    friction: FloatArray, friction_prev: FloatArray, f_z: FloatArray,
    mu_c: float | FloatArray, rel_tol: float = 1e-6,
) -> BoolArray:
    """Remark 3.1: True where a beam slips (|f| >= μ_C f_z and |f| no longer growing).

    ``mu_c`` is one coefficient or one per beam (running-in, ``lugre_verlet.RunningIn``).
    """
    mag = np.linalg.norm(friction, axis=1)
    prev = np.linalg.norm(friction_prev, axis=1)
    kinetic = mag >= mu_c * f_z
    growing = mag - prev > rel_tol * np.maximum(mu_c * f_z, 1e-12)
    out: BoolArray = kinetic & ~growing
    return out


class LugreNetwork:
    """Algorithm 2 for N beams joined by the spring operator K."""

    def __init__(
        self,
        stiffness: sp.csr_matrix,
        params: LugreParams,
        f_z: FloatArray,
        h_max: float = 1e-3,
        fast_step_factor: float = 0.1,
        fast_velocity: float | None = None,
        scheme: str = "exponential",
    ) -> None:
        """Create the network at rest.

        Args:
            stiffness: 2N x 2N spring operator built with ``params.k_e``.
            params: per-beam parameters.
            f_z: (N,) [N] normal load of every beam (> 0).
            h_max: [s] step while the patch sticks.
            fast_step_factor: ζ of h_fast = 2 ζ / ω_max while beams slide.
            fast_velocity: [m/s] tip sliding speed above which a loaded beam counts as
                sliding (default 0.2 v_s, well inside the Stribeck drop).
            scheme: "exponential" (``step_exponential``: exact bristle response, converged
                at 1 ms sticking steps, a few CG iterations per step) or "split" (``step``:
                two mat-vecs per step, first order in c h; for real-time estimation).
        """
        err = params.validate()
        if err:
            raise ModelParameterError(err)
        fast_velocity = 0.2 * params.v_s if fast_velocity is None else fast_velocity
        if not (0.0 < h_max <= 0.1 and 0.0 < fast_step_factor <= 1.0 and fast_velocity > 0.0):
            raise ModelParameterError("need 0 < h_max <= 0.1 s, 0 < fast_step_factor <= 1, "
                                      "fast_velocity > 0")
        self.p = params
        self.K = stiffness.tocsr()
        self.n = self.K.shape[0] // 2
        self.f_z = np.zeros(self.n)
        self.set_normal_load(f_z)
        self.u = np.zeros((self.n, 2))
        self.v = np.zeros((self.n, 2))
        self.z = np.zeros((self.n, 2))
        self.s = np.zeros(2)
        self.time = 0.0
        self.friction = np.zeros((self.n, 2))
        self.friction_prev = np.zeros((self.n, 2))
        #: ∫ f_f dt of every beam since the last ``take_impulse`` (for sensor-like averages)
        self.impulse = np.zeros((self.n, 2))
        self._dense = 2 * self.n <= _DENSE_LIMIT
        self._k_op: sp.csr_matrix | FloatArray = self.K
        self._kb_op: sp.csr_matrix | FloatArray = (
            self.K + params.k_b * sp.identity(2 * self.n, format="csr")).tocsr()
        self._speed = np.zeros(self.n)
        self._g = np.full(self.n, params.mu_s)
        if self._dense:
            self._k_op = self.K.toarray()
            self._kb_op = self._k_op + params.k_b * np.eye(2 * self.n)
            lam, q = np.linalg.eigh(self._k_op)
            self._lam = np.clip(lam, 0.0, None)
            self._q = q
            lam_max = float(self._lam.max()) if lam.size else 0.0
        else:
            lam_max = float(spla.eigsh(self.K, k=1, which="LA", return_eigenvectors=False)[0])
            self._lu: dict[float, spla.SuperLU] = {}
        self._lu_shift: dict[tuple[float, float], spla.SuperLU] = {}
        p = params
        self.omega_max = float(np.sqrt((p.k_b + p.sigma0 + lam_max) / p.mass))
        self.h_max = h_max
        self.h_fast = min(h_max, 2.0 * fast_step_factor / self.omega_max)
        self.fast_velocity = fast_velocity
        #: θ of the linear step while sliding fast / sticking (1 = backward Euler,
        #: 0.5 = trapezoidal with Strang splitting)
        self.theta_fast = 1.0
        self.theta_stick = 1.0
        if scheme not in ("exponential", "split"):
            raise ModelParameterError(f"scheme must be 'exponential' or 'split', got {scheme!r}")
        self.scheme = scheme

    def set_normal_load(self, f_z: FloatArray) -> None:
        """Update the per-beam normal load (floored at a tiny positive value)."""
        f = np.asarray(f_z, dtype=float)
        if f.shape != (self.n,) or not np.all(np.isfinite(f)):
            raise ModelParameterError(f"need {self.n} finite normal loads")
        self.f_z = np.maximum(f, 1e-9 * max(float(np.max(f)), 1e-9))
        self._weight = self.f_z / float(np.max(self.f_z))
        self._s0_over_fz = self.p.sigma0 / self.f_z
        self._fz_over_s0 = self.f_z / self.p.sigma0
        self._s1_over_m = self.p.sigma1 / self.p.mass

    def _solve(self, rhs: FloatArray, h: float) -> FloatArray:
        """Solve [(m + h(σ1+σ2) + h^2(k_b+σ0)) I + h^2 K] x = rhs (h already scaled by θ)."""
        p = self.p
        diag = p.mass + h * (p.sigma1 + p.sigma2) + h * h * (p.k_b + p.sigma0)
        if self._dense:
            out: FloatArray = self._q @ ((self._q.T @ rhs) / (diag + h * h * self._lam))
            return out
        sol: FloatArray = self._shifted_lu(self._lu, round(h, 12), diag, h).solve(rhs)
        return sol

    def _shifted_lu(self, cache: dict[Any, spla.SuperLU], key: Any, d0: float,
                    h: float) -> spla.SuperLU:
        """Sparse LU of d0 I + h^2 K, cached under ``key`` (at most 9 kept per cache)."""
        lu = cache.get(key)
        if lu is None:
            a = (sp.identity(2 * self.n, format="csc") * d0 + (h * h) * self.K).tocsc()
            lu = spla.splu(a)
            if len(cache) > 8:
                cache.clear()
            cache[key] = lu
        return lu

    def update_speed(self) -> None:
        """Cache |v_i| and g(|v_i|) of the current velocities."""
        v = self.v
        self._speed = np.hypot(v[:, 0], v[:, 1])
        p = self.p
        if p.alpha == 2.0:
            r = self._speed * (1.0 / p.v_s)
            self._g = p.mu_c + (p.mu_s - p.mu_c) * np.exp(-(r * r))
        else:
            self._g = stribeck(self._speed, p)

    def _relax(self, h: float) -> None:
        """Exact bristle relaxation ż = -c z over h, c frozen; the σ1 c z kick on v."""
        decay = np.exp(-(self._s0_over_fz * h) * self._speed / self._g)[:, None]
        z_new = self.z * decay
        self.v = self.v + self._s1_over_m * (self.z - z_new)
        self.z = z_new

    def step(self, h: float, s_dot: FloatArray, theta: float = 1.0) -> None:
        """Advance by h with the top moving at ``s_dot`` (2,) [m/s].

        ``theta`` = 1: backward Euler (L-stable); 0.5: trapezoidal with Strang splitting.
        """
        p = self.p
        sd = np.asarray(s_dot, dtype=float)
        self._relax(0.5 * h if theta < 1.0 else h)
        u, v, z = self.u, self.v, self.z
        s_new = self.s + h * sd
        kbu = self._k_apply(u, self._kb_op)  # k_b u + K u
        rhs = p.mass * v + (h * theta) * (p.k_b * s_new - kbu - p.sigma0 * z)
        if theta < 1.0:
            f0_old = p.k_b * self.s - kbu - p.sigma0 * z - (p.sigma1 + p.sigma2) * v
            dv = p.sigma0 * v + self._k_apply(v, self._kb_op)
            rhs = rhs - (h * h * theta * (1.0 - theta)) * dv + (h * (1.0 - theta)) * f0_old
        v_new = self._solve(rhs.ravel(), h * theta).reshape(-1, 2)
        v_mid = v_new if theta == 1.0 else theta * v_new + (1.0 - theta) * v
        self.u = u + h * v_mid
        self.z = z + h * v_mid
        self.v = v_new
        self.s = s_new
        self.update_speed()
        if theta < 1.0:
            self._relax(0.5 * h)
            self.update_speed()
        self._bound_bristles()
        self.friction_prev = self.friction
        self.friction = self._friction()
        self.impulse += h * self.friction
        self.time += h

    def step_exponential(self, h: float, s_dot: FloatArray) -> None:
        """Linearly implicit step with the exact bristle response (exponential Euler).

        With c_i frozen over the step and the end velocity v', (3.7a) integrates exactly to
        z' = a z + φ v' (a = e^{-c h}, φ = (1 - a)/c), so f' = (σ0 - σ1 c) a z
        + (σ0 φ + σ1 a + σ2) v'. Backward Euler on (3.1) then gives
        [diag(D_i) + h^2 K] v' = m v - h (k_b (u - s') + K u + (σ0 - σ1 c) a z) with
        D_i = m + h^2 k_b + h (σ0 φ_i + σ1 a_i + σ2) > 0: symmetric positive definite, solved
        by conjugate gradients preconditioned with the eigen-solve of the c = 0 matrix.
        """
        p = self.p
        sd = np.asarray(s_dot, dtype=float)
        c = self._s0_over_fz * self._speed / self._g
        ch = c * h
        a = np.exp(-ch)
        phi = np.where(ch > 1e-8, (1.0 - a) / np.maximum(c, 1e-300), h * (1.0 - 0.5 * ch))
        u, v, z = self.u, self.v, self.z
        s_new = self.s + h * sd
        kbu = self._k_apply(u, self._kb_op)
        coef_z = ((p.sigma0 - p.sigma1 * c) * a)[:, None]
        rhs = (p.mass * v - h * (kbu - p.k_b * s_new + coef_z * z)).ravel()
        d = np.repeat(p.mass + h * h * p.k_b + h * (p.sigma0 * phi + p.sigma1 * a + p.sigma2), 2)
        v_new = self._cg(d, h, rhs, v.ravel()).reshape(-1, 2)
        self.u = u + h * v_new
        self.z = a[:, None] * z + phi[:, None] * v_new
        self.v = v_new
        self.s = s_new
        self.update_speed()
        self._bound_bristles()
        self.friction_prev = self.friction
        self.friction = self._friction()
        self.impulse += h * self.friction
        self.time += h

    def _cg(self, d: FloatArray, h: float, rhs: FloatArray, x0: FloatArray) -> FloatArray:
        """Solve (diag(d) + h^2 K) x = rhs, preconditioned by (max(d) I + h^2 K)^-1."""
        hh = h * h
        d0 = float(np.max(d))

        def apply(w: FloatArray) -> FloatArray:
            out: FloatArray = d * w + hh * (self._k_op @ w)
            return out

        def precond(r: FloatArray) -> FloatArray:
            if self._dense:
                out: FloatArray = self._q @ ((self._q.T @ r) / (d0 + hh * self._lam))
                return out
            return self._solve_shifted(r, d0, h)

        x = x0.copy()
        r = rhs - apply(x)
        zr = precond(r)
        pdir = zr.copy()
        rz = float(r @ zr)
        tol = 1e-10 * (float(np.linalg.norm(rhs)) + 1e-300)
        for _ in range(50):
            if float(np.linalg.norm(r)) <= tol:
                break
            ap = apply(pdir)
            alpha = rz / float(pdir @ ap)
            x += alpha * pdir
            r -= alpha * ap
            zr = precond(r)
            rz_new = float(r @ zr)
            pdir = zr + (rz_new / rz) * pdir
            rz = rz_new
        return x

    def _solve_shifted(self, r: FloatArray, d0: float, h: float) -> FloatArray:
        lu = self._shifted_lu(self._lu_shift, (round(d0, 15), round(h, 12)), d0, h)
        out: FloatArray = lu.solve(r)
        return out

    def _bound_bristles(self) -> None:
        """Keep |z| <= μ_S f_z / σ0, a bound the exact LuGre flow never leaves.

        The splitting freezes c over a step; where c h >> 1 (lightly loaded beams sliding)
        that would let z overshoot and the friction exceed μ_S f_z.
        """
        z_max = self.p.mu_s * self._fz_over_s0
        mag = np.hypot(self.z[:, 0], self.z[:, 1])
        over = mag > z_max
        if over.any():
            self.z = self.z * np.where(over, z_max / np.maximum(mag, 1e-300), 1.0)[:, None]

    def _friction(self) -> FloatArray:
        """f_f of (3.7b) at the current state, ż from (3.7a)."""
        p = self.p
        c = self._s0_over_fz * self._speed / self._g
        z_dot = self.v - c[:, None] * self.z
        out: FloatArray = p.sigma0 * self.z + p.sigma1 * z_dot + p.sigma2 * self.v
        return out

    def _k_apply(self, w: FloatArray, op: sp.csr_matrix | FloatArray | None = None) -> FloatArray:
        m = self._k_op if op is None else op
        out: FloatArray = (m @ w.ravel()).reshape(-1, 2)
        return out

    def choose_step(self) -> float:
        """h_fast while loaded beams slide on the floor, else h_max."""
        fast = float(np.max(self._speed * self._weight)) > self.fast_velocity
        return self.h_fast if fast else self.h_max

    def advance(self, duration: float, s_dot: FloatArray, max_steps: int | None = None) -> int:
        """Integrate for ``duration`` seconds with adaptive steps; returns the step count.

        ``max_steps`` bounds the work (a real-time budget): steps are then never shorter than
        duration / max_steps (still stable, less accurate while sliding).
        """
        end = self.time + duration
        steps = 0
        floor = duration / max_steps if max_steps else 0.0
        while self.time < end - 1e-12:
            h = min(max(self.choose_step(), floor), end - self.time)
            if self.scheme == "exponential":
                self.step_exponential(h, s_dot)
            else:
                self.step(h, s_dot, self.theta_fast if h < self.h_max else self.theta_stick)
            steps += 1
        return steps

    def take_impulse(self) -> FloatArray:
        """Return ∫ f_f dt per beam since the last call and reset it."""
        out = self.impulse
        self.impulse = np.zeros((self.n, 2))
        return out

    def slipping(self) -> BoolArray:
        """Per-beam slip state by Remark 3.1."""
        return classify_stick_slip(self.friction, self.friction_prev, self.f_z, self.p.mu_c)

    @property
    def total_friction(self) -> FloatArray:
        """[N] Σ f_f^i (floor on the patch is minus this)."""
        out: FloatArray = self.friction.sum(axis=0)
        return out

    @property
    def deformation(self) -> FloatArray:
        """[m] bending deflection l_i = u_i - s of every beam."""
        out: FloatArray = self.u - self.s[None, :]
        return out
