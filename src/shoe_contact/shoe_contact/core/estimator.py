"""One shoe's contact-patch estimator: SmartShoe arrays in, ContactPatch fields out.

Pipeline per frame (seed ch. 2-3): validate the sample -> resultant force, COP and RCOF from
the two F/T sensors -> normal-load distribution (2.1)-(2.5) on the beam grid -> the chosen
friction model (quasi-static Algorithm 1, or the LuGre/beam network of Algorithm 2 driven so
that its total friction follows the measured tangential force) -> stick/slip map, slip ratio
and whole-patch slip. Bad input never produces a patch: the result is MODEL_NONE with empty
grids and a diagnostic saying why.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from shoe_contact.core.beam_spring import QuasiStaticConfig, QuasiStaticSolver
from shoe_contact.core.errors import ContactInputError, GeometryError, ModelParameterError
from shoe_contact.core.geometry import (
    BeamGrid,
    BoolArray,
    Contour,
    FloatArray,
    spring_stiffness,
)
from shoe_contact.core.lugre import LugreNetwork, LugreParams
from shoe_contact.core.lugre_verlet import VerletLugreNetwork
from shoe_contact.core.normal_load import (
    NormalLoadConfig,
    NormalLoadModel,
    Wrench,
    resultant_forces,
)

MODEL_NONE = 0
MODEL_QUASI_STATIC = 1
MODEL_LUGRE = 2
CELL_OUTSIDE = 0
CELL_STICK = 1
CELL_SLIP = 2

OK, WARN, ERROR = 0, 1, 2
MODELS = {"quasi_static": MODEL_QUASI_STATIC, "lugre": MODEL_LUGRE}


@dataclass
class EstimatorConfig:
    """Parameters of the contact estimator (one YAML section, see config/contact_estimator.yaml)."""

    model: str = "quasi_static"
    available_mu: float = 0.5
    cell_size: float = 0.0075  # [m] beam side c
    contact_force_threshold: float = 20.0  # [N] F_n below this is swing (no patch)
    loaded_pressure_fraction: float = 0.03  # beams below this fraction of the peak are unloaded
    saturation_pressure: float = 1.0e6  # [Pa] a cell at or above this is saturated
    dead_cell_frames: int = 20  # loaded frames a cell may read 0 while its neighbours read load
    dead_cell_neighbour_pressure: float = 2.0e4  # [Pa]
    max_bad_cell_fraction: float = 0.5
    max_skew: float = 0.005  # [s] SmartShoe.max_skew above this -> WARN
    normal_load: NormalLoadConfig = field(default_factory=NormalLoadConfig)
    quasi_static: QuasiStaticConfig = field(default_factory=QuasiStaticConfig)
    # LuGre network on the sole (ch. 3 parameters for a 5 mm urethane sole)
    lugre_mu_c_ratio: float = 0.75  # μ_C = ratio * available_mu (Table 3.1: 0.57 / 0.76)
    lugre_k_total: float = 2.0e6  # [N/m] total shear stiffness of the sole layer
    lugre_sigma0_total: float = 2.0e7  # [N/m]
    lugre_sigma2_total: float = 1.0  # [N s/m]
    lugre_v_s: float = 0.002  # [m/s]
    lugre_alpha: float = 2.0
    lugre_density: float = 1040.0  # [kg/m^3]
    lugre_h_max: float = 2e-3  # [s]
    lugre_max_steps: int = 10  # per frame: the real-time budget of the LuGre mode
    #: "split" (fast), "exponential" (accurate, ~10x the cost) or "verlet" (lugre_verlet:
    #: compiled, converged at its stability-limited step; lugre_max_steps does not apply)
    lugre_scheme: str = "split"

    def validate(self) -> str | None:
        """Return an error message, or None when valid."""
        if self.model not in MODELS:
            return f"model must be one of {sorted(MODELS)}, got {self.model!r}"
        checks = [
            ("available_mu", self.available_mu, 0.01, 3.0),
            ("cell_size", self.cell_size, 1e-3, 0.05),
            ("contact_force_threshold", self.contact_force_threshold, 0.0, 1e4),
            ("loaded_pressure_fraction", self.loaded_pressure_fraction, 0.0, 0.9),
            ("saturation_pressure", self.saturation_pressure, 1e3, 1e9),
            ("dead_cell_neighbour_pressure", self.dead_cell_neighbour_pressure, 0.0, 1e9),
            ("max_bad_cell_fraction", self.max_bad_cell_fraction, 0.0, 1.0),
            ("max_skew", self.max_skew, 0.0, 1.0),
            ("lugre_mu_c_ratio", self.lugre_mu_c_ratio, 0.05, 1.0),
            ("lugre_h_max", self.lugre_h_max, 1e-5, 0.1),
        ]
        for name, val, lo, hi in checks:
            if not (np.isfinite(val) and lo <= val <= hi):
                return f"{name} must be in [{lo}, {hi}], got {val}"
        if self.lugre_scheme not in ("split", "exponential", "verlet"):
            return (f"lugre_scheme must be 'split', 'exponential' or 'verlet', got "
                    f"{self.lugre_scheme!r}")
        if not 1 <= self.lugre_max_steps <= 100000:
            return f"lugre_max_steps must be in [1, 100000], got {self.lugre_max_steps}"
        if not 1 <= self.dead_cell_frames <= 100000:
            return f"dead_cell_frames must be in [1, 100000], got {self.dead_cell_frames}"
        for sub in (self.normal_load.validate(), self.quasi_static.validate()):
            if sub:
                return sub
        return None


@dataclass(frozen=True)
class ShoeSample:
    """One SmartShoe frame as plain arrays."""

    stamp: float  # [s]
    heel: tuple[float, ...]  # fx, fy, fz, tx, ty, tz
    forefoot: tuple[float, ...]
    pressure: FloatArray
    cell_x: FloatArray
    cell_y: FloatArray
    cell_area: FloatArray
    max_skew: float = 0.0


@dataclass
class PatchEstimate:
    """Everything a ContactPatch message carries (grids row-major, rows along x)."""

    model: int = MODEL_NONE
    in_contact: bool = False
    rows: int = 0
    cols: int = 0
    cell_size: float = 0.0
    origin_x: float = 0.0
    origin_y: float = 0.0
    normal_pressure: FloatArray = field(default_factory=lambda: np.zeros(0))
    friction_x: FloatArray = field(default_factory=lambda: np.zeros(0))
    friction_y: FloatArray = field(default_factory=lambda: np.zeros(0))
    deformation_x: FloatArray = field(default_factory=lambda: np.zeros(0))
    deformation_y: FloatArray = field(default_factory=lambda: np.zeros(0))
    cell_state: NDArray[np.uint8] = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    cop: tuple[float, float] = (float("nan"), float("nan"))
    total_force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal_force: float = 0.0
    tangential_force: float = 0.0
    rcof: float = float("nan")
    available_mu: float = 0.0
    slip_ratio: float = 0.0
    whole_patch_slip: bool = False


@dataclass
class Health:
    """Diagnostic of the last frame and counters."""

    level: int = OK
    message: str = "no sample yet"
    frames: int = 0
    patches: int = 0
    rejected: int = 0
    bad_cells: list[int] = field(default_factory=list)
    saturated_cells: list[int] = field(default_factory=list)
    dead_cells: list[int] = field(default_factory=list)
    sigma: float = float("nan")
    model_cop: tuple[float, float] = (float("nan"), float("nan"))
    loaded_beams: int = 0
    last_solve_ms: float = float("nan")


class ContactEstimator:
    """Stateful per-shoe estimator (σ smoothing, dead-cell counters, LuGre state)."""

    def __init__(self, contour: Contour, config: EstimatorConfig | None = None) -> None:
        """Build the beam grid and the spring network for ``contour``.

        Raises:
            GeometryError: the contour has no area or no beam fits in it.
            ModelParameterError: a parameter is out of range.
        """
        self.config = config or EstimatorConfig()
        err = self.config.validate()
        if err:
            raise ModelParameterError(err)
        self.contour = contour
        self.grid = BeamGrid.over_contour(contour, self.config.cell_size)
        self.load_model = NormalLoadModel(contour, self.config.normal_load)
        gx, gy = self.grid.centres
        self._active = np.flatnonzero(self.grid.inside)
        self._px, self._py = gx[self._active], gy[self._active]
        i, j, e = self.grid.neighbour_edges(self.grid.inside)
        self._loc = -np.ones(self.grid.rows * self.grid.cols, dtype=np.int64)
        self._loc[self._active] = np.arange(self._active.size)
        self._edges = (self._loc[i], self._loc[j], e)
        self._zero_count: FloatArray = np.zeros(0)
        self._lugre: LugreNetwork | VerletLugreNetwork | None = None
        self._last_stamp = float("-inf")
        self.health = Health()

    # ---------------------------------------------------------------- helpers
    def _empty(self, forces_total: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> PatchEstimate:
        return PatchEstimate(total_force=forces_total, available_mu=self.config.available_mu)

    def _fail(self, level: int, message: str) -> PatchEstimate:
        self.health.level = level
        self.health.message = message
        self.health.rejected += 1
        self._lugre = None
        return self._empty()

    def _check_cells(self, s: ShoeSample, loaded: bool) -> BoolArray:
        p = s.pressure
        finite = np.isfinite(p)
        saturated = finite & (p >= self.config.saturation_pressure)
        bad = ~finite | (p < 0.0)
        if self._zero_count.shape != p.shape:
            self._zero_count = np.zeros(p.shape)
        dead = np.zeros(p.shape, dtype=bool)
        if loaded:
            # a cell reading 0 while a cell within 1.5 pitch reads clear load
            d = np.hypot(s.cell_x[:, None] - s.cell_x[None, :],
                         s.cell_y[:, None] - s.cell_y[None, :])
            pitch = np.min(np.where(d > 0, d, np.inf)) if p.size > 1 else np.inf
            near = (d > 0) & (d <= 1.5 * pitch)
            pf = np.where(finite & ~saturated, p, 0.0)
            strong = pf >= self.config.dead_cell_neighbour_pressure
            neighbour_loaded = (near & strong[None, :]).any(axis=1)
            zero_now = finite & (p <= 0.0) & neighbour_loaded
            self._zero_count = np.where(zero_now, self._zero_count + 1, 0.0)
            dead = self._zero_count >= self.config.dead_cell_frames
        self.health.saturated_cells = np.flatnonzero(saturated).tolist()
        self.health.dead_cells = np.flatnonzero(dead).tolist()
        self.health.bad_cells = np.flatnonzero(bad).tolist()
        valid: BoolArray = ~(bad | saturated | dead)
        return valid

    # ---------------------------------------------------------------- main entry
    def process(self, s: ShoeSample) -> PatchEstimate:
        """Estimate the contact patch of one frame (never raises on bad data)."""
        self.health.frames += 1
        n = s.pressure.size
        if not (s.cell_x.size == n and s.cell_y.size == n and s.cell_area.size == n):
            return self._fail(ERROR, "pressure, cell_x, cell_y and cell_area differ in length")
        if not np.isfinite(s.stamp):
            return self._fail(ERROR, "non-finite stamp")
        if s.stamp <= self._last_stamp:
            self.health.rejected += 1
            self.health.level = WARN
            self.health.message = "duplicate or backwards stamp: frame dropped"
            return self._empty()
        dt = s.stamp - self._last_stamp
        self._last_stamp = s.stamp
        try:
            heel = Wrench.from_sequence(s.heel)
            fore = Wrench.from_sequence(s.forefoot)
        except ContactInputError as err:
            return self._fail(ERROR, str(err))
        forces = resultant_forces(heel, fore)
        total = (float(forces.total[0]), float(forces.total[1]), float(forces.total[2]))
        loaded = forces.normal_force >= self.config.contact_force_threshold
        valid = self._check_cells(s, loaded)
        warn: list[str] = []
        if self.health.saturated_cells:
            warn.append(f"saturated cells {self.health.saturated_cells}")
        if self.health.dead_cells:
            warn.append(f"dead cells {self.health.dead_cells}")
        if self.health.bad_cells:
            warn.append(f"negative/NaN cells {self.health.bad_cells}")
        if s.max_skew > self.config.max_skew:
            warn.append(f"input skew {s.max_skew * 1e3:.1f} ms")
        if not loaded:
            self._lugre = None
            self.health.level = WARN if warn else OK
            self.health.message = "no contact (swing)" + ("; " + "; ".join(warn) if warn else "")
            out = self._empty(total)
            out.normal_force = forces.normal_force
            out.tangential_force = forces.tangential_force
            return out
        if n and np.count_nonzero(~valid) > self.config.max_bad_cell_fraction * n:
            return self._fail(ERROR, f"too many unusable pressure cells ({np.count_nonzero(~valid)}"
                                     f" of {n}): " + "; ".join(warn))
        try:
            load = self.load_model.estimate(
                forces, s.cell_x, s.cell_y, np.nan_to_num(s.pressure), valid,
                self._px, self._py, self.grid.cell_size**2)
        except (ContactInputError, GeometryError) as err:
            return self._fail(ERROR, f"normal-load model: {err}")
        p = load.pressure
        loaded_beams = p >= self.config.loaded_pressure_fraction * float(p.max())
        if not loaded_beams.any():
            return self._fail(ERROR, "no loaded beam")
        area = self.grid.cell_size**2
        f_z = np.where(loaded_beams, p, 0.0) * area
        f_z *= forces.normal_force / float(f_z.sum())
        self.health.sigma = load.sigma
        self.health.model_cop = load.model_cop
        self.health.loaded_beams = int(np.count_nonzero(loaded_beams))
        import time as _time

        t0 = _time.perf_counter()
        if self.config.model == "quasi_static":
            friction, deformation, slipping, whole = self._quasi_static(
                loaded_beams, f_z, forces.tangential)
        else:
            friction, deformation, slipping, whole = self._lugre_step(
                loaded_beams, f_z, forces.tangential, dt)
        self.health.last_solve_ms = (_time.perf_counter() - t0) * 1e3
        est = self._grids(loaded_beams, f_z / area, friction / area, deformation, slipping)
        est.model = MODELS[self.config.model]
        est.in_contact = True
        est.cop = forces.cop
        est.total_force = total
        est.normal_force = forces.normal_force
        est.tangential_force = forces.tangential_force
        est.rcof = forces.rcof
        est.available_mu = self.config.available_mu
        est.slip_ratio = float(np.count_nonzero(slipping)) / float(np.count_nonzero(loaded_beams))
        est.whole_patch_slip = bool(whole)
        self.health.patches += 1
        self.health.level = WARN if warn else OK
        self.health.message = "; ".join(warn) if warn else "ok"
        return est

    def _quasi_static(
        self, loaded: BoolArray, f_z: FloatArray, tangential: FloatArray
    ) -> tuple[FloatArray, FloatArray, BoolArray, bool]:
        idx = np.flatnonzero(loaded)
        i, j, e = self._edges
        keep = loaded[i] & loaded[j]
        remap = -np.ones(loaded.size, dtype=np.int64)
        remap[idx] = np.arange(idx.size)
        qs = self.config.quasi_static
        k = spring_stiffness(idx.size, remap[i[keep]], remap[j[keep]], e[keep],
                             qs.youngs_modulus * qs.sole_height)
        c = self.grid.cell_size
        extent = (float(np.ptp(self._px[idx])) + c, float(np.ptp(self._py[idx])) + c)
        solver = QuasiStaticSolver(k, c, extent, self.config.quasi_static)
        res = solver.solve(f_z[idx], tangential, self.config.available_mu)
        n = loaded.size
        friction = np.zeros((n, 2))
        deformation = np.zeros((n, 2))
        slipping = np.zeros(n, dtype=bool)
        friction[idx] = res.friction
        deformation[idx] = res.deformation
        slipping[idx] = res.slipping
        return friction, deformation, slipping, res.whole_patch_slip

    def _lugre_step(
        self, loaded: BoolArray, f_z: FloatArray, tangential: FloatArray, dt: float
    ) -> tuple[FloatArray, FloatArray, BoolArray, bool]:
        cfg = self.config
        if self._lugre is None or not np.isfinite(dt) or dt > 0.2:
            i, j, e = self._edges
            c = self.grid.cell_size
            h = cfg.quasi_static.sole_height
            k_e = cfg.quasi_static.youngs_modulus * h
            mu_s = cfg.available_mu
            params = LugreParams.from_totals(
                loaded.size, cfg.lugre_density * c * c * h, cfg.lugre_k_total,
                cfg.lugre_sigma0_total, cfg.lugre_sigma2_total, mu_s, cfg.lugre_mu_c_ratio * mu_s,
                cfg.lugre_v_s, cfg.lugre_alpha, k_e)
            k_op = spring_stiffness(loaded.size, i, j, e, k_e)
            if cfg.lugre_scheme == "verlet":
                self._lugre = VerletLugreNetwork(k_op, params, np.maximum(f_z, 0.0) + 1e-9)
            else:
                self._lugre = LugreNetwork(k_op, params, np.maximum(f_z, 0.0) + 1e-9,
                                           h_max=cfg.lugre_h_max, scheme=cfg.lugre_scheme)
            dt = 0.0
        net = self._lugre
        net.set_normal_load(np.maximum(f_z, 0.0))
        if dt > 0.0:
            # drive the top so that the network's bending force follows the measured load:
            # Σ f_b = -k_total (ū - s) must equal the floor-on-shoe tangential force
            bend = -net.p.k_b * (net.u - net.s[None, :]).sum(axis=0)
            err = np.asarray(tangential, dtype=float) - (-bend)
            s_dot = -err / (net.p.k_b * net.n) / dt
            # verlet is explicit: its step stays at the stability-limited h (no step budget)
            net.advance(dt, s_dot, max_steps=None if isinstance(net, VerletLugreNetwork)
                        else cfg.lugre_max_steps)
        slipping = net.slipping() & loaded
        fz_load = f_z[loaded]
        whole = bool(slipping[loaded].all()) and fz_load.size > 0
        return -net.friction, net.deformation, slipping, whole

    def _grids(
        self, loaded: BoolArray, pressure: FloatArray, traction: FloatArray,
        deformation: FloatArray, slipping: BoolArray,
    ) -> PatchEstimate:
        g = self.grid
        cells = g.rows * g.cols

        def full(values: FloatArray) -> FloatArray:
            out = np.zeros(cells)
            out[self._active] = np.where(loaded, values, 0.0)
            return out

        state = np.zeros(cells, dtype=np.uint8)
        state[self._active] = np.where(
            loaded, np.where(slipping, CELL_SLIP, CELL_STICK), CELL_OUTSIDE)
        return PatchEstimate(
            rows=g.rows, cols=g.cols, cell_size=g.cell_size, origin_x=g.origin_x,
            origin_y=g.origin_y, normal_pressure=full(pressure),
            friction_x=full(traction[:, 0]), friction_y=full(traction[:, 1]),
            deformation_x=full(deformation[:, 0]), deformation_y=full(deformation[:, 1]),
            cell_state=state,
        )
