"""Normal-load distribution f_n(x, y) = f_nx(x) f_ny(x, y) on the contact patch (seed 2.3.1).

Re-derivation of (2.1)-(2.5) as implemented here:

* (2.2) longitudinal line load [N/m]: f_nx(x) = s_H L(x; m_H, σ) + s_T L(l_s - x; m_T, σ),
  L the log-normal density (integral 1 over (0, inf)), so s_H and s_T are the normal forces
  of the hindfoot and forefoot F/T sensors. σ_H = σ_T = σ is fitted from the pressure array
  (row line loads) and smoothed over the stance. The seed places the mode of the heel term
  at the x of the largest measured load and closes μ_H + μ_T = l_s, i.e. both modes sit at
  that x (``peak_mode="seed"``). Because that single peak cannot carry the heel/forefoot
  centre of pressure of the two sensors, the default ``peak_mode="sensor_cop"`` puts the
  mean of each term at the centre of pressure of its own sensor (-M_y/F_z of that sensor);
  then the model's COP_x equals the F/T COP_x up to the contour clipping.
* (2.3)-(2.5) lateral factor: f_ny(x, y) = Σ_{i=0..5} a_i P_i(u), u = -1 + 2 (y - y_-)/(y_+ - y_-),
  a_0 = 1, zero at both contour edges (Σ a_i = 0 and Σ (-1)^i a_i = 0). Since ∫P_i du = 2δ_i0,
  the mean of f_ny over the width w = y_+ - y_- = 1/K is a_0 = 1 (2.4). A pressure cell at
  (x, y_j) then reads p_j = A_x f_ny(u_j) with A_x the strip-mean pressure (the seed's
  normalisation F_sj / (S_x K) of (2.5)). With b = A_x [1, a_1..a_5] this is linear,
  p_j = Σ b_i P_i(u_j), subject to the two edge constraints: it is solved by least squares
  in the constraints' null space, with a small ridge term that pulls the shape towards the
  parabola 1 - P_2(u) = 1.5 (1 - u^2) (a_2 = -1) when a row has fewer than 4 valid cells.
* f_n(x, y) = f_nx(x) K(x) f_ny(x, y) [Pa], so that ∫ f_n dy = f_nx and ∫∫ f_n dA ≈ s_H + s_T;
  on the beam grid the result is clipped at 0 and scaled to integrate exactly to the measured F_n.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import legendre
from numpy.typing import NDArray

from shoe_contact.core.errors import ContactInputError, ModelParameterError
from shoe_contact.core.geometry import BoolArray, Contour, FloatArray

#: default lateral shape 1.5 (1 - u^2): b / A_x with a_0 = 1, a_2 = -1
PARABOLA = np.array([1.0, 0.0, -1.0, 0.0, 0.0, 0.0])
#: edge constraints Σ b_i P_i(±1) = 0 (P_i(1) = 1, P_i(-1) = (-1)^i)
_EDGE = np.array([[1.0, 1.0, 1.0, 1.0, 1.0, 1.0], [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]])
_NULL = np.linalg.svd(_EDGE)[2][2:].T  # (6, 4) orthonormal null-space basis
#: ridge rows: deviations of b from the parabola family (b_1, b_3, b_4, b_5)
_RIDGE = np.array(
    [[0, 1, 0, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]], dtype=float
)
_SIGMA_GRID = np.linspace(0.12, 1.2, 55)


@dataclass(frozen=True)
class Wrench:
    """Floor-on-shoe wrench in the shoe frame about the shoe origin (SmartShoe convention)."""

    force: FloatArray  # (3,) [N]
    torque: FloatArray  # (3,) [N m]

    @classmethod
    def from_sequence(cls, values: list[float] | tuple[float, ...] | FloatArray) -> Wrench:
        """(fx, fy, fz, tx, ty, tz) -> Wrench; raises ContactInputError when not finite."""
        v = np.asarray(values, dtype=float).reshape(-1)
        if v.size != 6 or not np.all(np.isfinite(v)):
            raise ContactInputError(f"a wrench needs 6 finite values, got {v.tolist()}")
        return cls(v[:3].copy(), v[3:].copy())


def centre_of_pressure(w: Wrench) -> tuple[float, float]:
    """COP on the sole plane z = 0: M = r x F with r = (x, y, 0) gives x = -M_y/F_z, y = M_x/F_z."""
    fz = float(w.force[2])
    if fz <= 0.0:
        return float("nan"), float("nan")
    return -float(w.torque[1]) / fz, float(w.torque[0]) / fz


@dataclass(frozen=True)
class ResultantForces:
    """Totals from the two F/T sensors (seed 2.4: RCOF = |F_t| / F_n)."""

    total: FloatArray  # (3,) [N] floor on shoe
    normal_force: float  # F_n [N]
    tangential: FloatArray  # (2,) [N] (F_x, F_y)
    tangential_force: float  # |F_t| [N]
    rcof: float  # NaN without load
    cop: tuple[float, float]  # [m]
    heel_force: float  # s_H [N]
    forefoot_force: float  # s_T [N]
    heel_cop_x: float  # [m] NaN without load on that sensor
    forefoot_cop_x: float  # [m]


def resultant_forces(heel: Wrench, forefoot: Wrench) -> ResultantForces:
    """Total force, COP and RCOF from the hindfoot and forefoot sensors."""
    total = heel.force + forefoot.force
    fn = float(total[2])
    ft = total[:2].copy()
    ftn = float(np.hypot(ft[0], ft[1]))
    both = Wrench(total, heel.torque + forefoot.torque)
    return ResultantForces(
        total=total,
        normal_force=fn,
        tangential=ft,
        tangential_force=ftn,
        rcof=ftn / fn if fn > 0.0 else float("nan"),
        cop=centre_of_pressure(both),
        heel_force=max(0.0, float(heel.force[2])),
        forefoot_force=max(0.0, float(forefoot.force[2])),
        heel_cop_x=centre_of_pressure(heel)[0],
        forefoot_cop_x=centre_of_pressure(forefoot)[0],
    )


def lognormal_pdf(
    x: FloatArray, m: float | FloatArray, sigma: float | FloatArray
) -> FloatArray:
    """Log-normal density L(x; m, σ) of (2.2), 0 for x <= 0 (m, σ broadcast against x)."""
    xs = np.asarray(x, dtype=float)
    pos = xs > 0.0
    safe = np.where(pos, xs, 1.0)
    norm = safe * sigma * np.sqrt(2 * np.pi)
    val = np.exp(-((np.log(safe) - m) ** 2) / (2.0 * sigma**2)) / norm
    out: FloatArray = np.where(pos, val, 0.0)
    return out


@dataclass(frozen=True)
class LateralFit:
    """Least-squares Legendre factor of every pressure row (2.3)-(2.5)."""

    row_x: FloatArray  # (R,) [m]
    coeffs: FloatArray  # (R, 6) a_i with a_0 = 1
    strip_mean_pressure: FloatArray  # (R,) A_x [Pa], NaN where the row had no valid cell
    width: FloatArray  # (R,) [m] y_+ - y_- at the row


def fit_lateral(
    contour: Contour,
    cell_x: FloatArray,
    cell_y: FloatArray,
    pressure: FloatArray,
    valid: BoolArray,
    ridge: float = 0.05,
    row_tolerance: float = 2e-3,
) -> LateralFit:
    """Fit (2.5) for each row of cells (cells within ``row_tolerance`` in x form a row)."""
    order = np.argsort(cell_x, kind="stable")
    xs = cell_x[order]
    breaks = np.flatnonzero(np.diff(xs) > row_tolerance) + 1
    groups = np.split(order, breaks)
    row_x = np.array([float(np.mean(cell_x[g])) for g in groups])
    y_lo, y_hi = contour.y_bounds(row_x)
    width = y_hi - y_lo
    coeffs = np.tile(PARABOLA, (len(groups), 1))
    mean_p = np.full(len(groups), np.nan)
    for r, g in enumerate(groups):  # rows of the pressure array (<= 8), not beams
        g = g[valid[g]]
        if g.size == 0 or not np.isfinite(width[r]) or width[r] <= 0.0:
            continue
        u = np.clip(-1.0 + 2.0 * (cell_y[g] - y_lo[r]) / width[r], -1.0, 1.0)
        p = pressure[g]
        scale = max(float(np.max(np.abs(p))), 1.0)
        design = legendre.legvander(u, 5) @ _NULL
        lhs = np.vstack([design, ridge * (_RIDGE @ _NULL)])
        rhs = np.concatenate([p / scale, np.zeros(4)])
        theta = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        b = (_NULL @ theta) * scale
        if b[0] > 1e-9 * scale:
            coeffs[r] = b / b[0]
            mean_p[r] = b[0]
        else:
            mean_p[r] = 0.0
    return LateralFit(row_x, coeffs, mean_p, width)


def lateral_factor(fit: LateralFit, x: FloatArray, u: FloatArray) -> FloatArray:
    """f_ny at points (x, u): coefficients interpolated linearly in x between rows."""
    a = np.stack([np.interp(x, fit.row_x, fit.coeffs[:, i]) for i in range(6)], axis=1)
    vals: FloatArray = np.einsum("ni,ni->n", legendre.legvander(u, 5), a)
    return vals


@dataclass
class NormalLoadConfig:
    """Parameters of the normal-load model."""

    sigma_initial: float = 0.4  # Table 2.1 σ_Heel
    sigma_smoothing: float = 0.05  # weight of one frame's σ fit (σ is ~constant in stance)
    peak_mode: str = "sensor_cop"  # or "seed"
    ridge: float = 0.05
    fit_sigma: bool = True

    def validate(self) -> str | None:
        """Return an error message, or None when valid."""
        if not 0.05 <= self.sigma_initial <= 2.0:
            return f"sigma_initial must be in [0.05, 2], got {self.sigma_initial}"
        if not 0.0 <= self.sigma_smoothing <= 1.0:
            return f"sigma_smoothing must be in [0, 1], got {self.sigma_smoothing}"
        if self.peak_mode not in ("sensor_cop", "seed"):
            return f"peak_mode must be 'sensor_cop' or 'seed', got {self.peak_mode!r}"
        if not 0.0 <= self.ridge <= 10.0:
            return f"ridge must be in [0, 10], got {self.ridge}"
        return None


@dataclass(frozen=True)
class NormalLoad:
    """Normal pressure on the beams of one frame."""

    pressure: FloatArray  # (M,) [Pa] at the requested points (0 outside)
    sigma: float
    lateral: LateralFit
    model_cop: tuple[float, float]  # [m] COP of the returned distribution


@dataclass
class NormalLoadModel:
    """Stateful (2.1)-(2.5) estimator: σ is smoothed over frames in contact."""

    contour: Contour
    config: NormalLoadConfig = field(default_factory=NormalLoadConfig)
    sigma: float = float("nan")

    def __post_init__(self) -> None:
        err = self.config.validate()
        if err:
            raise ModelParameterError(err)
        if not np.isfinite(self.sigma):
            self.sigma = self.config.sigma_initial

    def longitudinal(
        self, x: FloatArray, forces: ResultantForces, sigma: float | FloatArray, peak_x: float
    ) -> FloatArray:
        """f_nx(x) [N/m] of (2.2); an array of σ (S,) gives an (S, len(x)) table."""
        ls = self.contour.length
        s_h, s_t = forces.heel_force, forces.forefoot_force
        sig = np.asarray(sigma, dtype=float)[..., None]
        if self.config.peak_mode == "seed" and np.isfinite(peak_x):
            # mode of each term at the measured peak: m = ln(mode) + σ^2, μ_H + μ_T = l_s
            xh = float(np.clip(peak_x, 0.02 * ls, 0.98 * ls))
            m_h = np.log(xh) + sig**2
            m_t = np.log(ls - xh) + sig**2
        else:
            # mean of each term at its own sensor's centre of pressure: m = ln(mean) - σ^2/2
            xh = forces.heel_cop_x if np.isfinite(forces.heel_cop_x) else 0.2 * ls
            xt = forces.forefoot_cop_x if np.isfinite(forces.forefoot_cop_x) else 0.75 * ls
            m_h = np.log(float(np.clip(xh, 0.02 * ls, 0.98 * ls))) - 0.5 * sig**2
            m_t = np.log(float(np.clip(ls - xt, 0.02 * ls, 0.98 * ls))) - 0.5 * sig**2
        out: FloatArray = s_h * lognormal_pdf(x, m_h, sig) + s_t * lognormal_pdf(ls - x, m_t, sig)
        if np.ndim(sigma) == 0:
            return out.reshape(np.shape(x))
        return out

    def _fit_sigma(self, fit: LateralFit, forces: ResultantForces, peak_x: float) -> float:
        ok = np.isfinite(fit.strip_mean_pressure) & np.isfinite(fit.width)
        if np.count_nonzero(ok) < 3:
            return float("nan")
        q = fit.strip_mean_pressure[ok] * fit.width[ok]  # measured line load [N/m]
        if not np.any(q > 0.0):
            return float("nan")
        model = self.longitudinal(fit.row_x[ok], forces, _SIGMA_GRID, peak_x)  # (S, R)
        # best scale per σ (cells and F/T may disagree in gain), then least residual
        num = model @ q
        den = np.maximum(np.einsum("ij,ij->i", model, model), 1e-30)
        resid = np.dot(q, q) - num**2 / den
        return float(_SIGMA_GRID[int(np.argmin(resid))])

    def estimate(
        self,
        forces: ResultantForces,
        cell_x: FloatArray,
        cell_y: FloatArray,
        pressure: FloatArray,
        valid: BoolArray,
        px: FloatArray,
        py: FloatArray,
        area: float,
    ) -> NormalLoad:
        """Normal pressure at beam centres (px, py) each of ``area``, integrating to F_n.

        Raises:
            ContactInputError: no load or no beam inside the contour.
        """
        if not forces.normal_force > 0.0:
            raise ContactInputError("no normal load: nothing to distribute")
        fit = fit_lateral(self.contour, cell_x, cell_y, pressure, valid, self.config.ridge)
        line = fit.strip_mean_pressure * fit.width
        peak_x = float(fit.row_x[int(np.nanargmax(line))]) if np.any(np.isfinite(line)) else np.nan
        if self.config.fit_sigma:
            s = self._fit_sigma(fit, forces, peak_x)
            if np.isfinite(s):
                w = self.config.sigma_smoothing
                self.sigma = (1.0 - w) * self.sigma + w * s
        y_lo, y_hi = self.contour.y_bounds(px)
        width = y_hi - y_lo
        inside = np.isfinite(width) & (width > 0.0)
        wsafe = np.where(inside, width, 1.0)
        u = np.clip(-1.0 + 2.0 * (py - np.where(inside, y_lo, 0.0)) / wsafe, -1.0, 1.0)
        fnx = self.longitudinal(px, forces, self.sigma, peak_x)
        fny = lateral_factor(fit, px, u)
        p = np.where(inside, np.clip(fnx * fny / wsafe, 0.0, None), 0.0)
        total = float(np.sum(p)) * area
        if not total > 0.0:
            raise ContactInputError("the load model puts no load inside the contour")
        p *= forces.normal_force / total
        w_sum = float(np.sum(p))
        cop = (float(np.dot(p, px)) / w_sum, float(np.dot(p, py)) / w_sum)
        return NormalLoad(p, self.sigma, fit, cop)


def as_float(a: NDArray[np.generic] | list[float]) -> FloatArray:
    """Convert any array-like to a float64 array."""
    return np.asarray(a, dtype=np.float64)
