"""Identify the fingertip values Table 3.1/3.2 leave open from the seed's STEADY cycle only.

Seed ch. 3.4, Fig. 3.5(c): steady-state (SS) stick-slip cycles around 17 s of 8 N / 0.175 s.
Two values of the LuGre/beam network are not readable from the seed (docs/shoe_contact.md,
"Session 4: identification of the open values"):

* E of Table 3.1, printed "2e5" under "E[MPa]": 2e5 MPa is steel, so either the number
  (2e5 Pa) or the unit (2 MPa, VytaFlex 60) is wrong. E only enters as the neighbour spring
  k_e = E h (3.4); searched over [2e5, 2e6] Pa, the span of the two readings.
* the mass m in σ1 = 2 sqrt(σ0 m) of Table 3.2: σ0 there is the lumped 1e6 N/m, and no m is
  given anywhere. The literal default takes the beam tip masses (7.3 g over the 80 beams,
  σ1 = 171 N s/m); [41]'s critical damping refers to the mass of the sliding body (the
  rubber specimen, tens of grams). Searched as σ1 in [171, 3000] N s/m (M = 7.3 g - 2.3 kg).

Everything else stays at its reading (ṡ, α = 2, F_z, k, σ0, σ2 = 0.04, v_s = 0.002, μ_S, μ_C,
a, r, h, ρ, the beam tip mass ρ a^2 h in (3.1)).

Procedure: (1) a 5 x 5 grid in log E x log σ1, each point a 20 s run (verlet scheme, step
factor 0.047: the cycles of E = 2e5 Pa change by 15 % between 0.19 and 0.047, by < 1 % from
0.047 to 0.023), objective J = (A_SS / 8 N - 1)^2 + (T_SS / 0.175 s - 1)^2 with A_SS, T_SS
the medians of the cycles peaking in 15-20 s (J = 4 when there are fewer than 3);
(2) Nelder-Mead from the best grid point in (log E, log σ1). ``--sigma1-from-specimen``
instead fixes σ1 by the specimen mass and fits E alone (one value, two targets).
Then the OUT-OF-SAMPLE checks, none of which the
objective saw: the transient cycles at 4-6 s against 6.5 N / 0.145 s, the growth of the
amplitude from transient to steady, the stick slope (constant, seed A/T = 45 N/s), the lumped
mass M = (σ1/2)^2 / σ0 against the specimen mass from the Table 3.1 geometry, Fig. 3.6 (outer
ring slides first) and Fig. 3.8 (double -> central peak), and the same run at half the step.

    python bench/bench_shoe_contact_identify.py          # checks of the two session-4 fits (~30 s)
    python bench/bench_shoe_contact_identify.py --identify               # grid + Nelder-Mead
    python bench/bench_shoe_contact_identify.py --sigma1-from-specimen  # σ1 from M, E fitted
    python bench/bench_shoe_contact_identify.py --check E SIGMA1        # checks of one pair

The default (what ``make bench`` runs) only repeats the out-of-sample checks of the two fits
found in session 4, at the fit step; ``--identify`` redoes the search (~13 min CPU).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import dataclasses
import itertools
import math
import time

import numpy as np
from bench_shoe_contact_fingertip import ring_onsets  # Fig. 3.6 read-out, shared
from scipy.optimize import minimize
from shoe_contact.core.fingertip import (
    FingertipSetup,
    is_double_peak,
    run_fingertip,
    stick_slip_cycles,
)

SEED_SS = (8.0, 0.175)
SEED_TR = (6.5, 0.145)
SS_WINDOW = (15.0, 20.0)
TR_WINDOW = (4.0, 6.0)
E_RANGE = (2e5, 2e6)
S1_RANGE = (171.0, 3000.0)
#: results of ``--identify`` and ``--sigma1-from-specimen`` (session 4)
SESSION4_FITS = {"E and sigma1 fitted": (1.23e6, 1636.0),
                 "sigma1 from the specimen mass, E fitted": (4.39e5, 557.0)}


@dataclasses.dataclass
class Cycles:
    """Median cycle of a time window."""

    amplitude: float
    period: float
    rise_slope: float  # [N/s] trough -> next peak
    count: int


def window_cycles(t: np.ndarray, f: np.ndarray, lo: float, hi: float) -> Cycles | None:
    """Median amplitude / period / stick slope of the cycles of F(t) peaking in [lo, hi] s."""
    cyc = stick_slip_cycles(t, f, min_drop=0.5)
    sel = np.flatnonzero((cyc.peak_times >= lo) & (cyc.peak_times <= hi))
    if sel.size < 3:
        return None
    slopes = []
    for i in sel:
        a = int(np.searchsorted(t, cyc.peak_times[i]))
        b = int(np.searchsorted(t, cyc.peak_times[i] + cyc.periods[i]))
        trough = a + int(np.argmin(f[a:b + 1]))
        if b > trough:
            slopes.append((f[b] - f[trough]) / (t[b] - t[trough]))
    return Cycles(float(np.median(cyc.amplitudes[sel])), float(np.median(cyc.periods[sel])),
                  float(np.median(slopes)) if slopes else float("nan"), int(sel.size))


def objective(ss: Cycles | None) -> float:
    """Squared relative misfit of the steady cycle (4 when there is none)."""
    if ss is None:
        return 4.0
    return (ss.amplitude / SEED_SS[0] - 1.0) ** 2 + (ss.period / SEED_SS[1] - 1.0) ** 2


def candidate(youngs_modulus: float, sigma1_total: float, step_factor: float) -> FingertipSetup:
    """The literal reading with the two open values replaced."""
    return dataclasses.replace(FingertipSetup(), youngs_modulus=youngs_modulus,
                               sigma1_total=sigma1_total, step_factor=step_factor)


def _fmt(c: Cycles | None) -> str:
    if c is None:
        return "fewer than 3 cycles"
    return f"{c.amplitude:5.2f} N / {c.period:.3f} s (slope {c.rise_slope:4.1f} N/s, {c.count})"


def specimen_mass(setup: FingertipSetup) -> tuple[float, float]:
    """[kg] spherical cap R0 = 65 mm, height h = 22 mm (Table 3.1), solid and with the R1 = 45
    mm / h1 = 10 mm cap removed (the 'hollow structure' of (3.3))."""
    def cap(radius: float, height: float) -> float:
        return math.pi * height**2 * (3.0 * radius - height) / 3.0

    solid = setup.density * cap(0.065, setup.beam_height)
    return solid, solid - setup.density * cap(0.045, 0.010)


def checks(setup: FingertipSetup, duration: float) -> None:
    """Out-of-sample checks of one parameter set (2 ms samples, cycles on 10 ms means)."""
    run = run_fingertip(setup, duration, sample=0.002, profile_every=0.02)
    n10 = run.t.size // 5
    t10 = run.t[4:5 * n10:5]
    f10 = run.friction[:5 * n10].reshape(n10, 5).mean(axis=1)
    tr = window_cycles(t10, f10, *TR_WINDOW)
    ss = window_cycles(t10, f10, *SS_WINDOW)
    print(f"  E {setup.youngs_modulus:.3g} Pa, sigma1 {setup.sigma1_total:.0f} N s/m, step "
          f"factor {setup.step_factor}: {duration:g} s in {run.cpu_seconds:.1f} s CPU "
          f"({duration / run.cpu_seconds:.1f}x real time), load {os.getloadavg()[0]:.1f}")
    for name, c, seed in (("steady (fitted)", ss, SEED_SS), ("transient", tr, SEED_TR)):
        dev = ("" if c is None else f"  [{100 * (c.amplitude / seed[0] - 1):+.0f} % / "
               f"{100 * (c.period / seed[1] - 1):+.0f} %]")
        print(f"  {name:16s}: {_fmt(c)} vs seed {seed[0]} N / {seed[1]} s{dev}")
    cyc = stick_slip_cycles(t10, f10, min_drop=0.5)
    if cyc.amplitudes.size:
        edges = np.arange(0.0, duration + 1e-9, 2.0)
        per_bin = []
        for lo, hi in itertools.pairwise(edges):
            m = (cyc.peak_times >= lo) & (cyc.peak_times < hi)
            per_bin.append(f"{lo:.0f}-{hi:.0f} s {np.median(cyc.amplitudes[m]):.1f}"
                           if m.any() else f"{lo:.0f}-{hi:.0f} s -")
        print(f"  amplitude growth (median per 2 s window, N): {', '.join(per_bin)}")
        sel = cyc.peak_times >= SS_WINDOW[0]
        cv = float(np.std(cyc.amplitudes[sel]) / np.mean(cyc.amplitudes[sel])) if sel.any() \
            else float("nan")
        print(f"  first cycle at {cyc.peak_times[0]:.2f} s; steady amplitude scatter (std/mean) "
              f"{cv:.2f}")
        # Stribeck check: how fast does the patch slip? (2 ms means of the mean tip speed)
        peaks = []
        for a, p in zip(cyc.peak_times[sel], cyc.periods[sel], strict=True):
            w = (run.t >= a) & (run.t < a + p)
            if w.any():
                peaks.append(float(run.tip_velocity[w].max()))
        if peaks:
            vp = float(np.median(peaks))
            g = setup.mu_c + (setup.mu_s - setup.mu_c) * math.exp(-((vp / setup.v_s) ** 2))
            late = run.t >= SS_WINDOW[0]
            print(f"  slip speed: patch-mean tip speed peaks at {1e3 * vp:.1f} mm/s = "
                  f"{vp / setup.v_s:.1f} v_s per steady cycle ((mu_S - g) F_z there "
                  f"{(setup.mu_s - g) * setup.normal_force:.1f} N); steady friction "
                  f"{run.friction[late].min():.1f}-{run.friction[late].max():.1f} N, mean "
                  f"{run.friction[late].mean():.1f} N (mu_C F_z "
                  f"{setup.mu_c * setup.normal_force:.1f}, mu_S F_z "
                  f"{setup.mu_s * setup.normal_force:.1f} N)")
    onset, t_whole = ring_onsets(run, setup)
    before = [is_double_peak(run.profile_x, p) for p, t in
              zip(run.profiles, run.profile_t, strict=True) if 0.2 < t < t_whole]
    after = [is_double_peak(run.profile_x, p) for p, t in
             zip(run.profiles, run.profile_t, strict=True) if t > t_whole + 1.0]
    print("  Fig. 3.6 half of ring slid: " + ", ".join(f"{k} {v:.2f} s" for k, v in onset.items())
          + f", whole patch {t_whole:.2f} s")
    print(f"  Fig. 3.8 double-peaked centre-line profile: "
          f"{100 * np.mean(before) if before else float('nan'):.0f} % before whole slip, "
          f"{100 * np.mean(after) if after else float('nan'):.0f} % after")
    e_star = setup.youngs_modulus / (1.0 - 0.49**2)
    radius = (3.0 * setup.normal_force * 0.065 / (4.0 * e_star)) ** (1.0 / 3.0)
    print(f"  Hertz contact radius of the R0 = 65 mm cap under F_z at this E (nu 0.49): "
          f"{1e3 * radius:.1f} mm (Table 3.1: r = {1e3 * setup.contact_radius:.0f} mm)")


def identify(duration: float, step_factor: float, grid_n: int, maxfev: int) -> tuple[float, float]:
    """Grid then Nelder-Mead on the steady cycle; returns (E, sigma1_total)."""
    t0 = time.process_time()
    cache: dict[tuple[float, float], float] = {}

    def j(log_e: float, log_s1: float) -> float:
        key = (round(log_e, 4), round(log_s1, 4))
        if key not in cache:
            e, s1 = 10.0**log_e, 10.0**log_s1
            run = run_fingertip(candidate(e, s1, step_factor), duration, sample=0.01,
                                profile_every=1.0)
            ss = window_cycles(run.t, run.friction, *SS_WINDOW)
            cache[key] = objective(ss)
            print(f"    E {e:9.3g} Pa  sigma1 {s1:7.1f} N s/m  steady {_fmt(ss):40s} "
                  f"J {cache[key]:.4f}", flush=True)
        return cache[key]

    le = np.linspace(math.log10(E_RANGE[0]), math.log10(E_RANGE[1]), grid_n)
    ls = np.linspace(math.log10(S1_RANGE[0]), math.log10(S1_RANGE[1]), grid_n)
    print(f"  stage 1: {grid_n} x {grid_n} grid")
    for a in le:
        for b in ls:
            j(float(a), float(b))
    best = min(cache, key=lambda k: cache[k])
    print(f"  stage 2: Nelder-Mead from E {10**best[0]:.3g}, sigma1 {10**best[1]:.0f}")
    res = minimize(lambda x: j(float(x[0]), float(x[1])), np.array(best), method="Nelder-Mead",
                   options={"maxfev": maxfev, "xatol": 0.01, "fatol": 1e-4,
                            "initial_simplex": np.array([best, (best[0] + 0.08, best[1]),
                                                         (best[0], best[1] + 0.05)])})
    e, s1 = 10.0 ** res.x[0], 10.0 ** res.x[1]
    print(f"  identified E = {e:.3g} Pa, sigma1 = {s1:.0f} N s/m, J = {res.fun:.4f} "
          f"({len(cache)} runs, {time.process_time() - t0:.0f} s CPU, load "
          f"{os.getloadavg()[0]:.1f})")
    return float(e), float(s1)


def identify_e(duration: float, step_factor: float, sigma1_total: float, maxfev: int) -> float:
    """Bounded Brent search of E alone on the steady cycle, σ1 fixed (1 value, 2 targets)."""
    from scipy.optimize import minimize_scalar

    t0 = time.process_time()
    n_runs = 0

    def j(log_e: float) -> float:
        nonlocal n_runs
        n_runs += 1
        run = run_fingertip(candidate(10.0**log_e, sigma1_total, step_factor), duration,
                            sample=0.01, profile_every=1.0)
        ss = window_cycles(run.t, run.friction, *SS_WINDOW)
        out = objective(ss)
        print(f"    E {10.0**log_e:9.3g} Pa  sigma1 {sigma1_total:7.1f} N s/m  steady "
              f"{_fmt(ss):40s} J {out:.4f}", flush=True)
        return out

    res = minimize_scalar(j, bounds=(math.log10(E_RANGE[0]), math.log10(E_RANGE[1])),
                          method="bounded", options={"xatol": 0.01, "maxiter": maxfev})
    e = float(10.0**res.x)
    print(f"  identified E = {e:.3g} Pa at sigma1 = {sigma1_total:.0f} N s/m, J = {res.fun:.4f} "
          f"({n_runs} runs, {time.process_time() - t0:.0f} s CPU, load "
          f"{os.getloadavg()[0]:.1f})")
    return e


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--step-factor", type=float, default=0.047)
    ap.add_argument("--grid", type=int, default=5)
    ap.add_argument("--maxfev", type=int, default=24)
    ap.add_argument("--identify", action="store_true",
                    help="redo the grid + Nelder-Mead identification (~13 min CPU)")
    ap.add_argument("--check", type=float, nargs=2, metavar=("E", "SIGMA1"), default=None,
                    help="only the out-of-sample checks of E [Pa], sigma1 [N s/m]")
    ap.add_argument("--no-half-step", action="store_true",
                    help="skip the repeat of the checks at half the step")
    ap.add_argument("--sigma1-from-specimen", action="store_true",
                    help="sigma1 = 2 sqrt(sigma0 M) with M the hollow specimen of Table 3.1 "
                         "(not fitted); identify E alone (bounded Brent)")
    args = ap.parse_args()
    base = FingertipSetup()
    solid, hollow = specimen_mass(base)
    print(f"fingertip identification on the steady cycle (seed {SEED_SS[0]} N / {SEED_SS[1]} s, "
          f"cycles peaking in {SS_WINDOW[0]:g}-{SS_WINDOW[1]:g} s); load "
          f"{os.getloadavg()[0]:.1f}")
    if not (args.identify or args.sigma1_from_specimen or args.check):
        for label, (e, s1) in SESSION4_FITS.items():
            print(f"{label} (session 4; not adopted, docs/shoe_contact.md):")
            checks(candidate(e, s1, args.step_factor), args.duration)
        return
    if args.check is not None:
        e, s1 = args.check
    elif args.sigma1_from_specimen:
        s1 = 2.0 * math.sqrt(base.sigma0_total * hollow)
        e = identify_e(args.duration, args.step_factor, s1, args.maxfev)
    else:
        e, s1 = identify(args.duration, args.step_factor, args.grid, args.maxfev)
    m = (s1 / 2.0) ** 2 / base.sigma0_total
    tips = base.density * base.beam_side**2 * base.beam_height * int(base.grid().inside.sum())
    print(f"  lumped mass of sigma1 = 2 sqrt(sigma0 M): M = {1e3 * m:.0f} g; Table 3.1 specimen "
          f"(cap R0 65 mm, h 22 mm) {1e3 * solid:.0f} g solid, {1e3 * hollow:.0f} g with the "
          f"R1 45 / h1 10 mm cap removed; beam tip masses {1e3 * tips:.1f} g")
    print("out-of-sample checks:")
    checks(candidate(e, s1, args.step_factor), args.duration)
    if not args.no_half_step:
        print("same at half the step:")
        checks(candidate(e, s1, args.step_factor / 2.0), args.duration)


if __name__ == "__main__":
    main()
