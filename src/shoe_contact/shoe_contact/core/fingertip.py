"""The fingertip-like sliding experiment of seed ch. 3.4 (Tables 3.1/3.2, Fig. 3.4-3.8).

A hemispherical urethane specimen (R0 = 65 mm) pressed with F_z = 80 N on a rigid plate; its
contact patch (radius r = 10 mm) is cut into square beams of side a = 2 mm and height
h = 22 mm; the top is dragged at ṡ = [8.8e-4; 0] m/s. The normal load (Fig. 3.4) is the
even fourth-order polynomial of ch. 3.4.2 (x, y in mm), clipped at 0 and scaled to F_z.

Values left open by the garbled Table 3.2, and what is chosen here:

* the row reads "[8.8e-4; 0] 2 80 7.38e4 1e6 2 sqrt(σ0 m) 0.04 0.002" against the header
  "ṡ α F_z k σ0 σ1 σ2 v_s": ṡ = [8.8e-4; 0] m/s, α = 2, F_z = 80 N, k = 7.38e4 N/m,
  σ0 = 1e6 N/m, σ1 = 2 sqrt(σ0 m) (critical damping), σ2 = 0.04 N s/m, v_s = 0.002 m/s. The
  swapped reading (v_s = 0.04 m/s, twenty times the sliding speed) gives no stick-slip at all
  in the model (steady sliding at μ_S F_z), so it cannot be what produced Fig. 3.5;
* E (Table 3.1 "2e5" under E[MPa]): 2e5 MPa would be steel; VytaFlex 60 (Shore 60A) has a
  Young's modulus of about 2 MPa, so E = 2e6 Pa (k_e = E h = 4.4e4 N/m) is used.
* m: the beam mass concentrated at its tip, ρ a^2 h with ρ = 1.04 g/cm^3 (9.2e-5 kg).

Why these stay although the cycle is not the seed's (docs/shoe_contact.md, "What the seed's
cycle says"): the seed's A / T = 45 N/s = 0.69 k ṡ is the Table 3.2 k as the loading slope,
so the drive stiffness is not the free value (k = 2.4e5 N/m would give the 0.145 s stick
phase of 2 (μ_S - μ_C) F_z / (k ṡ) but a 30 N drop); the tip mass only lengthens the cycle
(m x10: 18 N / 0.62 s) and a dissipative σ2 (>= 40 N s/m) removes it. No open value gives
6.5 N / 0.145 s, so the literal reading is kept.

Session 3 (``bench_shoe_contact_fingertip.py --readings``, verlet scheme at converged steps,
docs "Table 3.2 read again"): no reading gets both cycles within 20 %. Closest: E = 2e5 Pa
(the Table 3.1 number taken in Pa) with k_b set so that k_b in series with σ0 is the
measured 7.38e4 N/m: steady 9.5 N (+19 %) / 0.27 s (+54 %), first cycles growing from 2 N;
that E contradicts Table 3.1's own contact radius (Hertz with E = 0.2 MPa: 25 mm, with
2 MPa: 11 mm against r = 10 mm), so the default stays E = 2 MPa. Olsson's σ1(v) with
v_d = v_s changes nothing (15.5 N / 0.50 s), with v_d = 0.2 v_s the cycle is longer
(16.9 N / 1.0 s).

Session 4 (``bench/bench_shoe_contact_identify.py``, docs "Session 4"): the two values the
seed leaves open - E (Table 3.1 "2e5" under [MPa]) and the m of σ1 = 2 sqrt(σ0 m) (Table 3.2
gives no m; ``sigma1_total`` sets the lumped σ1) - identified from the steady cycle of
Fig. 3.5(c) alone: E = 1.23e6 Pa with σ1 = 1636 N s/m, or σ1 = 557 N s/m from the specimen
mass (78 g) with E = 4.39e5 Pa, both give ~7.5-8 N / 0.18-0.19 s in 15-20 s, but their
transient (4-6 s) period is 31 % long and their amplitude does not grow from 5 s to 15 s
(a constant-parameter network settles within ~1 s), the first needs an unphysical 0.67 kg
and the second an E whose Hertz radius is 19 mm against r = 10 mm. Not adopted: the
defaults stay the literal reading.

Session 5 (``bench/bench_shoe_contact_running_in.py``, docs "Session 5"): the growth the
seed describes (ch. 3.4.2: the amplitude grows with the sliding distance until ~15 s, at a
constant stick slope) is what its last paragraph blames on constant coefficients. The option
``running_in`` (``lugre_verlet.RunningIn``) lets μ_S and μ_C of every beam rise with its
sliding distance, μ_k(d) = μ_k∞ - (μ_k∞ - μ_k0) e^{-d/d_c}. :func:`running_in_setup` is
identified against both Fig. 3.5(c) cycles: the specimen σ1 (557 N s/m), E = 4.34e5 Pa,
μ_k0 = 0.61 μ_k∞ and d_c = 5.1 mm give 5.9 N / 0.163 s (4-6 s) and 7.25 N / 0.188 s
(15-20 s), both within 20 % of 6.5 N / 0.145 s and 8 N / 0.175 s, at a constant 43.4 N/s
stick slope. It needs step factor 0.047 (1.5-1.9x real time). ``FingertipSetup()`` stays
the literal reading without running-in.

Session 5b: the profile now runs the locally implicit friction kicks
(``lugre_verlet``, "Locally implicit friction"; ``implicit_friction``) at step factor 0.19:
~3x real time instead of 1.5-1.9x, cycles within ~4 % of the small-step reference. The
10x target is not reached for this set: the slip avalanche at the end of every cycle needs
h <~ 1.3e-5 s (docs "Session 5b").

Session 6 (docs "Session 6"): the profile's kicks are linearly implicit (one Newton update
from the extrapolated tip speed, ``kick_updates=1``): 7.3x real time instead of 4.4x, the
same figures (5.68 N / 0.155 s, 6.99 N / 0.181 s). Options, not the figures' setting:
``mirror`` (the y >= 0 half network, ``lugre_mirror``: half the cost, but the symmetric
orbit, which the full network leaves by a symmetry-breaking instability; its cycles are
~40 % long) and ``adaptive_tolerance`` (a step-size controller; a cliff at η 0.012).

Session 7 (docs "Session 7"): :func:`running_in_setup` adds the slaved-bristle kicks of the
near-unloaded beams (``refine_unloaded``, session 6b), which admit the linear kicks at step
factor 0.38 (2x the session-6 step), and (λ0, d_c, E) = (0.645, 7.47 mm, 4.52e5 Pa)
re-identified for exactly that integrator: 5.97 N / 0.160 s and 7.40 N / 0.191 s, within
20 % at step factors 0.361-0.399 too, ~12-13x real time by CPU. ``slaved_unloaded=False``
gives the session-6 setting.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import find_peaks

from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.geometry import BeamGrid, FloatArray, spring_stiffness
from shoe_contact.core.lugre import LugreNetwork, LugreParams
from shoe_contact.core.lugre_mirror import MirroredLugreNetwork
from shoe_contact.core.lugre_verlet import RunningIn, VerletLugreNetwork

#: Fig. 3.4 fit, f(x, y) = p0 + p2 (x^2 + y^2) + p4 (x^4 + y^4) + p22 x^2 y^2, x, y in mm
LOAD_POLY = {"p0": 0.8680, "p2": -0.0198, "p22": 2.2498e-4, "p4": 1.1251e-4}


@dataclass
class FingertipSetup:
    """Tables 3.1 and 3.2 with the choices documented in the module docstring."""

    contact_radius: float = 0.010  # r
    beam_side: float = 0.002  # a
    beam_height: float = 0.022  # h
    youngs_modulus: float = 2.0e6  # [Pa]
    density: float = 1040.0  # [kg/m^3]
    mu_s: float = 0.76
    mu_c: float = 0.57
    normal_force: float = 80.0
    sliding_velocity: float = 8.8e-4
    k_total: float = 7.38e4
    sigma0_total: float = 1.0e6
    sigma2_total: float = 0.04
    v_s: float = 0.002
    alpha: float = 2.0
    #: steps (exponential scheme): halving either changes the cycles by a few per cent
    h_max: float = 1e-3
    fast_step_factor: float = 0.15
    fast_velocity: float = 4e-4  # [m/s] 0.2 v_s
    #: integrator of ``run_fingertip``: "verlet" (lugre_verlet, second order, compiled;
    #: converged at its stability-limited step) or "exponential" (lugre.LugreNetwork)
    scheme: str = "verlet"
    step_factor: float = 0.75  # verlet: h = step_factor * 2 / omega_max
    #: v_d of the dissipative sigma1(v) = sigma1 exp(-(v/v_d)^2) (Olsson et al. 1998);
    #: None = the seed's constant sigma1 = 2 sqrt(sigma0 m) (verlet scheme only)
    sigma1_decay_velocity: float | None = None
    #: [N s/m] lumped σ1 of Table 3.2; None = 2 sqrt(σ0 m) with the beam tip mass m = ρ a^2 h
    #: per beam (the literal reading). ``identified()`` sets 2 sqrt(σ0 M) of a lumped mass M.
    sigma1_total: float | None = None
    #: μ_S, μ_C rising with each beam's sliding distance towards ``mu_s``, ``mu_c`` (seed ch.
    #: 3.4.2, last paragraph; ``lugre_verlet.RunningIn``); None: constant (the seed's model).
    #: Verlet scheme only.
    running_in: RunningIn | None = None
    #: verlet scheme with the locally implicit friction kicks (``VerletLugreNetwork``
    #: ``implicit_friction``, docs "Session 5b"); False: the explicit-damping kicks
    implicit_friction: bool = False
    #: integrate the y >= 0 half of the mirror-symmetric patch (``lugre_mirror``, docs
    #: "Session 6"; verlet scheme, drive along x); False: the full network
    mirror: bool = False
    #: η of the step-size controller of the implicit kicks (``VerletLugreNetwork``
    #: ``adaptive_tolerance``, docs "Session 6"); None: the fixed step of ``step_factor``
    adaptive_tolerance: float | None = None
    #: (lo, hi) step factors of the controller (``VerletLugreNetwork``)
    adaptive_step_range: tuple[float, float] = (0.095, 0.6)
    #: Newton updates of every implicit kick at most (``VerletLugreNetwork.kick_updates``;
    #: 1: the linearly implicit kicks, docs "Session 6"); None: iterate to the stop test
    kick_updates: int | None = None
    #: with ``kick_updates=1``: iterate the kicks of the near-unloaded beams
    #: (``VerletLugreNetwork.refine_unloaded``, docs "Session 6b"); full network only
    refine_unloaded: bool = False

    def grid(self) -> BeamGrid:
        """Beams of the circular patch."""
        return BeamGrid.over_disc(self.contact_radius, self.beam_side)

    def normal_load(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """[N] per beam: Fig. 3.4 polynomial, clipped at 0, scaled to F_z."""
        xm, ym = x * 1e3, y * 1e3
        p = LOAD_POLY
        f = (p["p0"] + p["p2"] * (xm**2 + ym**2) + p["p4"] * (xm**4 + ym**4)
             + p["p22"] * xm**2 * ym**2)
        f = np.clip(f, 0.0, None)
        out: FloatArray = f * (self.normal_force / float(f.sum()))
        return out

    def build(self) -> tuple[LugreNetwork, FloatArray, FloatArray]:
        """The network at rest and the beam centres x, y."""
        g = self.grid()
        gx, gy = g.centres
        act = np.flatnonzero(g.inside)
        loc = -np.ones(g.rows * g.cols, dtype=np.int64)
        loc[act] = np.arange(act.size)
        i, j, e = g.neighbour_edges(g.inside)
        k_e = self.youngs_modulus * self.beam_height
        stiff = spring_stiffness(act.size, loc[i], loc[j], e, k_e)
        mass = self.density * self.beam_side**2 * self.beam_height
        params = LugreParams.from_totals(
            act.size, mass, self.k_total, self.sigma0_total, self.sigma2_total,
            self.mu_s, self.mu_c, self.v_s, self.alpha, k_e, sigma1_total=self.sigma1_total)
        x, y = gx[act], gy[act]
        net = LugreNetwork(stiff, params, self.normal_load(x, y), h_max=self.h_max,
                           fast_step_factor=self.fast_step_factor,
                           fast_velocity=self.fast_velocity)
        return net, x, y

    def build_network(self) -> tuple[LugreNetwork | VerletLugreNetwork | MirroredLugreNetwork,
                                     FloatArray, FloatArray]:
        """The network of ``scheme`` at rest and the beam centres x, y."""
        net, x, y = self.build()
        if self.scheme == "exponential":
            if (self.sigma1_decay_velocity is not None or self.running_in is not None
                    or self.implicit_friction or self.mirror):
                raise ModelParameterError(
                    "sigma1_decay_velocity, running_in, implicit_friction and mirror need "
                    "scheme 'verlet'")
            return net, x, y
        if self.scheme != "verlet":
            raise ModelParameterError(
                f"scheme must be 'verlet' or 'exponential', got {self.scheme!r}")
        if self.mirror:
            if (self.sigma1_decay_velocity is not None or self.adaptive_tolerance is not None
                    or self.refine_unloaded):
                raise ModelParameterError("mirror supports the constant sigma1, the fixed "
                                          "step and refine_unloaded False only")
            return (MirroredLugreNetwork(net.K, net.p, net.f_z, x, y,
                                         step_factor=self.step_factor,
                                         running_in=self.running_in,
                                         implicit_friction=self.implicit_friction,
                                         kick_updates=self.kick_updates), x, y)
        return (VerletLugreNetwork(net.K, net.p, net.f_z, step_factor=self.step_factor,
                                   sigma1_decay_velocity=self.sigma1_decay_velocity,
                                   running_in=self.running_in,
                                   implicit_friction=self.implicit_friction,
                                   adaptive_tolerance=self.adaptive_tolerance,
                                   adaptive_step_range=self.adaptive_step_range,
                                   kick_updates=self.kick_updates,
                                   refine_unloaded=self.refine_unloaded), x, y)


@dataclass
class FingertipRun:
    """Recorded signals of one run."""

    t: FloatArray
    friction: FloatArray  # total F_fx [N]
    displacement: FloatArray  # s_x [m]
    slip_fraction: FloatArray
    x: FloatArray  # beam centres [m]
    y: FloatArray
    f_z: FloatArray
    profile_t: FloatArray  # times of the centre-line profiles
    profiles: FloatArray  # (T, n_centre) friction f_fx on the y ~ 0 beams [N]
    profile_x: FloatArray
    slip_maps: FloatArray  # (T, N) Remark 3.1 state (1 = slip) at profile_t
    #: (T, N) 1 where the tip has slid on the floor: |u_i| beyond the bristle's reach
    #: μ_S f_z^i / σ0^i (a kinematic check of Fig. 3.6, independent of Remark 3.1)
    slid_maps: FloatArray
    steps: int = 0
    cpu_seconds: float = 0.0
    extra: dict[str, float] = field(default_factory=dict)
    #: [m/s] patch-mean tip velocity along x over every ``sample`` interval
    tip_velocity: FloatArray = field(default_factory=lambda: np.zeros(0))
    #: load-weighted patch mean of μ_S and μ_C at every sample (constant without running-in)
    static_level: FloatArray = field(default_factory=lambda: np.zeros(0))
    kinetic_level: FloatArray = field(default_factory=lambda: np.zeros(0))
    #: [m] patch mean sliding distance d_i at every sample (0 without running-in)
    sliding_distance: FloatArray = field(default_factory=lambda: np.zeros(0))


def run_fingertip(
    setup: FingertipSetup, duration: float, sample: float = 0.01, profile_every: float = 0.05
) -> FingertipRun:
    """Drag the top at ṡ for ``duration`` seconds.

    The total friction is recorded as its mean over every ``sample`` interval (default
    0.01 s: the 100 Hz force sensor of ch. 3.4), which is what the experiment measured.
    """
    import time as _time

    net, x, y = setup.build_network()
    sd = np.array([setup.sliding_velocity, 0.0])
    centre = np.abs(y) <= 0.5 * setup.beam_side + 1e-12
    order = np.argsort(x[centre])
    n = int(np.ceil(duration / sample))
    t = np.zeros(n)
    fr = np.zeros(n)
    disp = np.zeros(n)
    sf = np.zeros(n)
    tip_v = np.zeros(n)
    mu_s_lvl = np.zeros(n)
    mu_c_lvl = np.zeros(n)
    dist = np.zeros(n)
    w_load = net.f_z / float(net.f_z.sum())
    track = (isinstance(net, VerletLugreNetwork | MirroredLugreNetwork)
             and net.running_in is not None)
    if not track:
        mu_s_lvl[:] = setup.mu_s
        mu_c_lvl[:] = setup.mu_c
    prof_t: list[float] = []
    profs: list[FloatArray] = []
    maps: list[FloatArray] = []
    slid: list[FloatArray] = []
    reach = setup.mu_s * net.f_z / net.p.sigma0
    steps = 0
    every = max(1, round(profile_every / sample))
    t0 = _time.process_time()
    for k in range(n):
        t_start = net.time
        u_start = float(net.u[:, 0].mean())
        steps += net.advance(sample, sd)
        tip_v[k] = (float(net.u[:, 0].mean()) - u_start) / (net.time - t_start)
        slip = net.slipping()
        t[k] = net.time
        fr[k] = float(net.take_impulse()[:, 0].sum()) / (net.time - t_start)
        disp[k] = net.s[0]
        sf[k] = float(np.mean(slip))
        if track and isinstance(net, VerletLugreNetwork | MirroredLugreNetwork):
            mus, muc = net.coefficients()
            mu_s_lvl[k] = float(w_load @ mus)
            mu_c_lvl[k] = float(w_load @ muc)
            dist[k] = float(net.distance.mean())
        if k % every == 0:
            prof_t.append(net.time)
            profs.append(net.friction[centre, 0][order].copy())
            maps.append(slip.astype(float))
            slid.append((np.hypot(net.u[:, 0], net.u[:, 1]) > reach).astype(float))
    cpu = _time.process_time() - t0
    return FingertipRun(t, fr, disp, sf, x, y, net.f_z.copy(), np.array(prof_t),
                        np.array(profs), x[centre][order], np.array(maps), np.array(slid),
                        steps, cpu, tip_velocity=tip_v, static_level=mu_s_lvl,
                        kinetic_level=mu_c_lvl, sliding_distance=dist)


@dataclass(frozen=True)
class Oscillation:
    """Stick-slip cycles of a friction signal."""

    amplitudes: FloatArray  # [N] peak-to-trough drop of every cycle
    periods: FloatArray  # [s] peak-to-peak
    peak_times: FloatArray  # [s]


def stick_slip_cycles(t: FloatArray, f: FloatArray, min_drop: float = 0.5) -> Oscillation:
    """Find stick-slip cycles: force peaks followed by a drop of at least ``min_drop`` N."""
    peaks, _ = find_peaks(f, prominence=min_drop)
    if peaks.size < 2:
        return Oscillation(np.zeros(0), np.zeros(0), t[peaks])
    amps = []
    for a, b in itertools.pairwise(peaks):
        amps.append(float(f[a] - f[a:b + 1].min()))
    return Oscillation(np.array(amps), np.diff(t[peaks]), t[peaks[:-1]])


def is_double_peak(profile_x: FloatArray, profile: FloatArray) -> bool:
    """True when the centre-line friction has its maximum away from the centre with a dip."""
    if profile.size < 5:
        return False
    centre = int(np.argmin(np.abs(profile_x)))
    left = float(profile[:centre].max()) if centre > 0 else -np.inf
    right = float(profile[centre + 1:].max()) if centre + 1 < profile.size else -np.inf
    return bool(min(left, right) > profile[centre] * 1.02)


#: running-in profile (issue 5 session 5, ``bench/bench_shoe_contact_running_in.py``)
RUNNING_IN_RATIO = 0.61  # λ0: μ_S0 = λ0 μ_S = 0.464, μ_C0 = λ0 μ_C = 0.348
RUNNING_IN_DISTANCE = 5.1e-3  # [m] d_c
RUNNING_IN_YOUNGS_MODULUS = 4.34e5  # [Pa]
RUNNING_IN_SIGMA1_TOTAL = 557.0  # [N s/m] 2 sqrt(σ0 M), M = 78 g: the hollow specimen
#: step factor of the profile: the locally implicit friction kicks (``implicit_friction``,
#: session 5b) at 0.19 agree with the session-5 explicit-damping kicks at 0.047 within ~4 %
#: at 4x fewer steps; the explicit-damping kicks need 0.047 (``RUNNING_IN_EXPLICIT_STEP_FACTOR``)
RUNNING_IN_STEP_FACTOR = 0.19
RUNNING_IN_EXPLICIT_STEP_FACTOR = 0.047
#: session 7, the figures' setting (``running_in_setup()``): the linearly implicit kicks with
#: the slaved-bristle kicks of the near-unloaded beams (``refine_unloaded``, session 6b) at
#: step factor 0.38 (the kick's cap is at ~0.41 for this E; ±5 % stays under it), with
#: (λ0, d_c, E) RE-IDENTIFIED for exactly that integrator by the session-5 procedure
#: (Nelder-Mead in logit λ0, log d_c, log E on both Fig. 3.5(c) cycles, J = Σ (A/A_seed - 1)^2
#: + (T/T_seed - 1)^2 over 4-6 s and 15-20 s of a 20 s run, 100 Hz means), with J averaged
#: over three runs at step factors 0.38 (1 + {0, -0.013, +0.013}) because a single run's
#: cycles depend on the symmetry-broken state it lands in (docs "Session 7"):
#:   python bench/bench_shoe_contact_running_in.py --identify --fit-e --step-factor 0.38 \
#:       --ensemble 0 -0.013 0.013 --start 0.645 6.07e-3 4.52e5
#: (45 points, 346 s CPU; the start is the single-run identification at 0.38). Result λ0 0.645,
#: d_c 7.47 mm, E 4.52e5 Pa, mean J 0.0305.
RUNNING_IN_SLAVED_STEP_FACTOR = 0.38
RUNNING_IN_SLAVED_RATIO = 0.645  # λ0: μ_S0 = 0.490, μ_C0 = 0.368
RUNNING_IN_SLAVED_DISTANCE = 7.47e-3  # [m] d_c
RUNNING_IN_SLAVED_YOUNGS_MODULUS = 4.52e5  # [Pa]


def running_in_setup(explicit_damping: bool = False, mirror: bool = False,
                     linear_kicks: bool = True, slaved_unloaded: bool = True) -> FingertipSetup:
    """The fingertip with running-in friction identified against both Fig. 3.5(c) cycles.

    Table 3.1/3.2 as read (module docstring) except the two open values and the option:
    σ1 = 2 sqrt(σ0 M) with M the hollow specimen cap (session 4), E identified, and μ_S, μ_C
    rising with each beam's sliding distance from λ0 of their Table 3.1 values (``RunningIn``).

    Default (session 7, the figures' setting): the locally implicit friction kicks
    (``implicit_friction``, session 5b), linearly implicit (one Newton update from the
    extrapolated tip speed, ``kick_updates=1``, session 6), the near-unloaded beams with the
    slaved-bristle kick (``refine_unloaded``, session 6b), at ``RUNNING_IN_SLAVED_STEP_FACTOR``
    (0.38), with (λ0, d_c, E) = ``RUNNING_IN_SLAVED_*`` identified for exactly this integrator.

    ``slaved_unloaded=False`` gives the session-6 setting: the same kicks with the exact kick
    on the unloaded beams at ``RUNNING_IN_STEP_FACTOR`` (0.19, just under the half-cap guard
    of the linear kicks) and the session-5 constants ``RUNNING_IN_RATIO``, ``_DISTANCE``,
    ``_YOUNGS_MODULUS``. Every other option below also takes the session-5 constants (the
    integrators they were identified or validated with), whatever ``slaved_unloaded`` says.
    ``explicit_damping=True`` gives the session-5 set (the explicit-damping kicks at their
    converged ``RUNNING_IN_EXPLICIT_STEP_FACTOR``, the identification's integrator).
    ``linear_kicks=False``: the kicks iterated to the Newton stop test (session 5b) at 0.19.
    ``mirror=True`` (implicit kicks only): the y >= 0 half of
    the mirror-symmetric patch (``lugre_mirror``, session 6): half the cost, but it is the
    symmetric orbit, which the full network leaves by a symmetry-breaking instability, and
    its cycles are 7.8 N / 0.21 s against 5.6 N / 0.15 s (4-6 s): NOT the figures' setting.
    docs/shoe_contact.md, "Session 5", "Session 5b", "Session 6", "Session 6b", "Session 7".
    """
    base = FingertipSetup()
    if slaved_unloaded and linear_kicks and not explicit_damping and not mirror:
        return FingertipSetup(
            youngs_modulus=RUNNING_IN_SLAVED_YOUNGS_MODULUS,
            sigma1_total=RUNNING_IN_SIGMA1_TOTAL, step_factor=RUNNING_IN_SLAVED_STEP_FACTOR,
            implicit_friction=True, kick_updates=1, refine_unloaded=True,
            running_in=RunningIn(RUNNING_IN_SLAVED_RATIO * base.mu_s,
                                 RUNNING_IN_SLAVED_RATIO * base.mu_c,
                                 RUNNING_IN_SLAVED_DISTANCE))
    return FingertipSetup(
        youngs_modulus=RUNNING_IN_YOUNGS_MODULUS, sigma1_total=RUNNING_IN_SIGMA1_TOTAL,
        step_factor=(RUNNING_IN_EXPLICIT_STEP_FACTOR if explicit_damping
                     else RUNNING_IN_STEP_FACTOR),
        implicit_friction=not explicit_damping, mirror=mirror and not explicit_damping,
        kick_updates=1 if linear_kicks and not explicit_damping else None,
        running_in=RunningIn(RUNNING_IN_RATIO * base.mu_s, RUNNING_IN_RATIO * base.mu_c,
                             RUNNING_IN_DISTANCE))
