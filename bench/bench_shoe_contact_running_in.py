"""Fingertip stick-slip with running-in friction (issue 5, session 5): identification + checks.

Seed ch. 3.4.2: the stick-slip amplitude grows from 6.5 N / 0.145 s (transient, ~5 s) to
8 N / 0.175 s (steady, ~17 s) while the stick slope stays constant, and the seed blames its
model's miss of this growth on constant friction coefficients ("sliding distance-dependent
parameters" would fix it). The option ``lugre_verlet.RunningIn`` lets μ_S and μ_C of every
beam rise with its sliding distance d_i: μ_k(d) = μ_k∞ - (μ_k∞ - μ_k0) e^{-d/d_c}, here
proportional (μ_k0 = λ0 μ_k∞, the real contact area running in), μ_S∞ = 0.76, μ_C∞ = 0.57
(Table 3.1). The network values are the session-4 "σ1 from the specimen mass" set
(σ1 = 2 sqrt(σ0 M), M = 78 g hollow cap: 557 N s/m), with E either kept at its session-4
steady-cycle value (4.39e5 Pa) or refitted (``--fit-e``).

Objective on BOTH seed figures: J = Σ_w (A_w / A_seed - 1)^2 + (T_w / T_seed - 1)^2 over the
transient window (cycles peaking in 4-6 s) and the steady window (15-20 s), A the median
amplitude and T the mean period of the window (span of its peaks / cycles: the median of
periods read on 10 ms samples moves in 5 ms steps), 20 s runs at step factor 0.047 (the
converged step of session 4), 2 ms samples averaged to the experiment's 100 Hz.

Session 7: ``--identify`` and ``--check`` run with exactly the integrator of the profile (or
of the flags given: ``--session6``, ``--explicit-damping``, ``--kick-updates``, ...) at the
``--step-factor`` given; the profile's (λ0, d_c, E) were identified so for its integrator
(slaved unloaded beams + linear kicks, factor 0.38):

    python bench/bench_shoe_contact_running_in.py --identify --fit-e --step-factor 0.38 \
        --start 0.616 5.74e-3 4.55e5

    python bench/bench_shoe_contact_running_in.py              # checks of the profile (~3 s CPU)
    python bench/bench_shoe_contact_running_in.py --session6   # the session-6 setting
    python bench/bench_shoe_contact_running_in.py --identify   # λ0, d_c (Nelder-Mead)
    python bench/bench_shoe_contact_running_in.py --identify --fit-e   # λ0, d_c and E
    python bench/bench_shoe_contact_running_in.py --steps      # step-factor convergence
    python bench/bench_shoe_contact_running_in.py --check L0 DC [E]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import dataclasses
import itertools
import math
import resource
import time

import numpy as np
from bench_shoe_contact_fingertip import ring_onsets  # Fig. 3.6 read-out, shared
from bench_shoe_contact_identify import SEED_SS, SEED_TR, SS_WINDOW, TR_WINDOW, window_cycles
from scipy.optimize import minimize
from shoe_contact.core.fingertip import (
    FingertipRun,
    FingertipSetup,
    is_double_peak,
    run_fingertip,
    running_in_setup,
    stick_slip_cycles,
)
from shoe_contact.core.lugre_verlet import RunningIn

SIGMA1_SPECIMEN = 557.0  # [N s/m] 2 sqrt(σ0 M), M = 78 g (session 4)
E_SESSION4 = 4.39e5  # [Pa] session-4 steady-cycle fit at that σ1


@dataclasses.dataclass
class Window:
    """Cycles of one time window."""

    amplitude: float  # [N] median
    period: float  # [s] mean (span of the peaks / cycles)
    median_period: float
    rise_slope: float  # [N/s] median trough -> next peak
    count: int


def read_window(t: np.ndarray, f: np.ndarray, lo: float, hi: float) -> Window | None:
    """Cycles of F(t) peaking in [lo, hi] s (None: fewer than 3)."""
    c = window_cycles(t, f, lo, hi)
    if c is None:
        return None
    cyc = stick_slip_cycles(t, f, min_drop=0.5)
    sel = np.flatnonzero((cyc.peak_times >= lo) & (cyc.peak_times <= hi))
    span = float(cyc.peak_times[sel[-1]] + cyc.periods[sel[-1]] - cyc.peak_times[sel[0]])
    return Window(c.amplitude, span / sel.size, c.period, c.rise_slope, c.count)


def hundred_hz(run: FingertipRun) -> tuple[np.ndarray, np.ndarray]:
    """The 2 ms friction means averaged to 10 ms (the 100 Hz force sensor of ch. 3.4)."""
    n10 = run.t.size // 5
    return run.t[4:5 * n10:5], run.friction[:5 * n10].reshape(n10, 5).mean(axis=1)


def objective(tr: Window | None, ss: Window | None) -> float:
    """Squared relative misfit of both seed cycles (2 per missing window)."""
    out = 0.0
    for w, seed in ((tr, SEED_TR), (ss, SEED_SS)):
        if w is None:
            out += 2.0
        else:
            out += (w.amplitude / seed[0] - 1.0) ** 2 + (w.period / seed[1] - 1.0) ** 2
    return out


def candidate(ratio: float, distance: float, youngs_modulus: float,
              step_factor: float, implicit_friction: bool = False,
              integrator: FingertipSetup | None = None) -> FingertipSetup:
    """The specimen-σ1 network with proportional running-in (λ0, d_c) at E.

    ``implicit_friction``: the locally implicit friction kicks (session 5b); False: the
    explicit-damping kicks the session-5 identification used. ``integrator`` (session 7):
    take every integrator setting (kicks, Newton updates, slaved unloaded beams, mirror,
    controller) from this setup, so that the identification runs with exactly the integrator
    its parameters are used with; only E, σ1, the step factor and the running-in are set.
    """
    base = FingertipSetup() if integrator is None else integrator
    if integrator is None:
        base = dataclasses.replace(base, implicit_friction=implicit_friction)
    return dataclasses.replace(
        base, youngs_modulus=youngs_modulus, sigma1_total=SIGMA1_SPECIMEN,
        step_factor=step_factor,
        running_in=RunningIn(ratio * base.mu_s, ratio * base.mu_c, distance))


def _fmt(w: Window | None, seed: tuple[float, float]) -> str:
    if w is None:
        return "fewer than 3 cycles"
    return (f"{w.amplitude:5.2f} N / {w.period:.3f} s (median period {w.median_period:.3f} s, "
            f"slope {w.rise_slope:4.1f} N/s, {w.count} cycles) vs seed {seed[0]} N / "
            f"{seed[1]} s [{100 * (w.amplitude / seed[0] - 1):+.0f} % / "
            f"{100 * (w.period / seed[1] - 1):+.0f} %]")


def evaluate(setup: FingertipSetup, duration: float,
             profile_every: float = 1.0) -> tuple[FingertipRun, Window | None, Window | None]:
    """One run and its two windows."""
    run = run_fingertip(setup, duration, sample=0.002, profile_every=profile_every)
    t10, f10 = hundred_hz(run)
    return run, read_window(t10, f10, *TR_WINDOW), read_window(t10, f10, *SS_WINDOW)


def checks(setup: FingertipSetup, duration: float) -> None:
    """Both figures, the growth curve, the stick slope, Figs. 3.6 / 3.8, the cost."""
    wall = time.perf_counter()
    run, tr, ss = evaluate(setup, duration, profile_every=0.02)
    wall = time.perf_counter() - wall
    ri = setup.running_in
    label = ("no running-in" if ri is None else
             f"running-in mu_S0 {ri.mu_s0:.3f} / mu_C0 {ri.mu_c0:.3f}, d_c {1e3 * ri.distance:.2f}"
             " mm")
    scheme = ("locally implicit friction kicks" if setup.implicit_friction else
              "explicit-damping kicks")
    if setup.kick_updates is not None:
        scheme += f", at most {setup.kick_updates} Newton update(s) per kick"
    if setup.mirror:
        scheme += ", mirror half network"
    if setup.adaptive_tolerance is not None:
        scheme += (f", adaptive steps (eta {setup.adaptive_tolerance:g}, step factors "
                   f"{setup.adaptive_step_range[0]:g}-{setup.adaptive_step_range[1]:g})")

    print(f"  E {setup.youngs_modulus:.3g} Pa, sigma1 {setup.sigma1_total} N s/m, {label}, "
          f"{scheme}, step factor {setup.step_factor}: {duration:g} s in "
          f"{run.cpu_seconds:.1f} s CPU / "
          f"{wall:.1f} s wall ({duration / run.cpu_seconds:.1f}x real time by CPU), load "
          f"{os.getloadavg()[0]:.2f}")
    print(f"  transient 4-6 s : {_fmt(tr, SEED_TR)}")
    print(f"  steady 15-20 s  : {_fmt(ss, SEED_SS)}")
    print(f"  objective J = {objective(tr, ss):.4f}")
    t10, f10 = hundred_hz(run)
    cyc = stick_slip_cycles(t10, f10, min_drop=0.5)
    if cyc.amplitudes.size:
        print("  growth (per 2 s window of peak times: median amplitude N / mean period s / "
              "median stick slope N/s / patch mu_S / mean friction N / mean sliding distance mm):")
        for lo, hi in itertools.pairwise(np.arange(0.0, duration + 1e-9, 2.0)):
            w = read_window(t10, f10, float(lo), float(hi))
            m = (run.t >= lo) & (run.t < hi)
            lvl = f"mu_S {run.static_level[m].mean():.3f}, F {run.friction[m].mean():5.1f} N, " \
                  f"d {1e3 * run.sliding_distance[m].mean():5.2f} mm"
            if w is None:
                print(f"    {lo:4.0f}-{hi:4.0f} s: -  ({lvl})")
            else:
                print(f"    {lo:4.0f}-{hi:4.0f} s: {w.amplitude:5.2f} N / {w.period:.3f} s / "
                      f"{w.rise_slope:4.1f} N/s  ({lvl})")
        print(f"  first cycle peak at {cyc.peak_times[0]:.2f} s")
    onset, t_whole = ring_onsets(run, setup)
    before = [is_double_peak(run.profile_x, p) for p, t in
              zip(run.profiles, run.profile_t, strict=True) if 0.2 < t < t_whole]
    after = [is_double_peak(run.profile_x, p) for p, t in
             zip(run.profiles, run.profile_t, strict=True) if t > t_whole + 1.0]
    dp = np.array([is_double_peak(run.profile_x, p) for p in run.profiles])
    tp = run.profile_t
    # the centre line holds two rows (y = -a/2, +a/2) at every x: is_double_peak compares
    # single beams, so a 2 % difference between the rows near x = 0 reads as a double peak.
    # The same check on the row means at each x:
    xs, inv = np.unique(np.round(run.profile_x, 9), return_inverse=True)
    cnt = np.bincount(inv, minlength=xs.size)
    dp_mean = np.array([is_double_peak(xs, np.bincount(inv, weights=p, minlength=xs.size) / cnt)
                        for p in run.profiles])
    after_mean = dp_mean[tp > t_whole + 1.0]
    before_mean = dp_mean[(tp > 0.2) & (tp < t_whole)]
    print("  Fig. 3.6 half of ring slid: " + ", ".join(f"{k} {v:.2f} s" for k, v in onset.items())
          + f", whole patch {t_whole:.2f} s")
    print(f"  Fig. 3.8 double-peaked centre-line profile: "
          f"{100 * np.mean(before) if before else float('nan'):.0f} % before whole slip, "
          f"{100 * np.mean(after) if after else float('nan'):.0f} % after (1 s on); per "
          "window: " + ", ".join(
              f"{lo:g}-{hi:g} s {100 * np.mean(dp[(tp > lo) & (tp <= hi)]):.0f} %"
              for lo, hi in ((2.0, 5.0), (5.0, 10.0), (10.0, 15.0), (15.0, duration))))
    print(f"  Fig. 3.8 on the row means at each x: "
          f"{100 * np.mean(before_mean) if before_mean.size else float('nan'):.0f} % before "
          f"whole slip, {100 * np.mean(after_mean) if after_mean.size else float('nan'):.0f} "
          "% after (1 s on)")


def identify(duration: float, step_factor: float, fit_e: bool, maxfev: int,
             start: tuple[float, float, float],
             implicit_friction: bool = False,
             integrator: FingertipSetup | None = None,
             ensemble: tuple[float, ...] = (0.0,)) -> tuple[float, float, float]:
    """Nelder-Mead in (logit λ0, log d_c[, log E]) on both figures; returns (λ0, d_c, E).

    ``ensemble`` (session 7): relative step-factor offsets; J is the mean of the objective
    over the runs at step_factor (1 + offset). The cycles of one run depend on which
    symmetry-broken state it lands in (docs "Session 6"), so a change of 1e-6 in a parameter
    moves the transient amplitude by up to ±9 %; a few runs at nearby steps sample those
    states and the mean J is the same objective with that lottery averaged out. (0.0,): the
    session-5 single run.
    """
    t0 = time.process_time()
    cache: dict[tuple[float, ...], float] = {}

    def unpack(x: np.ndarray) -> tuple[float, float, float]:
        lam = 1.0 / (1.0 + math.exp(-float(x[0])))
        return lam, 10.0 ** float(x[1]), 10.0 ** float(x[2]) if fit_e else start[2]

    def j(x: np.ndarray) -> float:
        key = tuple(round(float(v), 4) for v in x)
        if key not in cache:
            lam, dc, e = unpack(x)
            js = []
            for off in ensemble:
                _, tr, ss = evaluate(candidate(lam, dc, e, step_factor * (1.0 + off),
                                               implicit_friction, integrator), duration)
                js.append(objective(tr, ss))
                print(f"    lambda0 {lam:.4f}  d_c {1e3 * dc:6.3f} mm  E {e:10.4g} Pa  step "
                      f"{step_factor * (1.0 + off):.4f}  TR {_fmt(tr, SEED_TR)[:15]}  SS "
                      f"{_fmt(ss, SEED_SS)[:15]}  J {js[-1]:.4f}", flush=True)
            cache[key] = float(np.mean(js))
            if len(ensemble) > 1:
                print(f"      mean J {cache[key]:.4f}", flush=True)
        return cache[key]

    x0 = [math.log(start[0] / (1.0 - start[0])), math.log10(start[1])]
    steps = [0.4, 0.12]
    if fit_e:
        x0.append(math.log10(start[2]))
        steps.append(0.1)
    simplex = [np.array(x0)]
    for i, d in enumerate(steps):
        p = np.array(x0)
        p[i] += d
        simplex.append(p)
    res = minimize(j, np.array(x0), method="Nelder-Mead",
                   options={"maxfev": maxfev, "xatol": 0.01, "fatol": 2e-4,
                            "initial_simplex": np.array(simplex)})
    lam, dc, e = unpack(res.x)
    ru = resource.getrusage(resource.RUSAGE_SELF)
    print(f"  identified lambda0 = {lam:.3f} (mu_S0 {lam * 0.76:.3f}, mu_C0 {lam * 0.57:.3f}), "
          f"d_c = {1e3 * dc:.2f} mm, E = {e:.3g} Pa, J = {res.fun:.4f} ({len(cache)} runs, "
          f"{time.process_time() - t0:.0f} s CPU, user+sys {ru.ru_utime + ru.ru_stime:.0f} s, "
          f"load {os.getloadavg()[0]:.2f})")
    print(f"  to full precision: lambda0 {lam:.6f}, d_c {dc:.6e} m, E {e:.6e} Pa")
    return lam, dc, e


def step_convergence(setup: FingertipSetup, duration: float) -> None:
    """The profile's two windows at several step factors (of its scheme)."""
    if setup.kick_updates == 1 and setup.refine_unloaded:  # session 7: up to the cap
        factors: tuple[float, ...] = (0.399, 0.38, 0.361, 0.3, 0.19, 0.094)
    elif setup.kick_updates == 1:  # the linearly implicit kicks: steps up to half the cap
        factors = (0.19, 0.15, 0.094, 0.047)
    elif setup.implicit_friction:
        factors = (0.4, 0.28, 0.19, 0.094, 0.047)
    else:
        factors = (0.19, 0.094, 0.047, 0.0235)
    for sf in factors:
        s = dataclasses.replace(setup, step_factor=sf)
        run, tr, ss = evaluate(s, duration)
        print(f"  step factor {sf}: TR {_fmt(tr, SEED_TR)}\n{'':20s}SS {_fmt(ss, SEED_SS)}\n"
              f"{'':20s}{duration / run.cpu_seconds:.1f}x real time by CPU "
              f"({run.cpu_seconds:.1f} s), load {os.getloadavg()[0]:.2f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--step-factor", type=float, default=None,
                    help="default: the profile's (0.38; 0.19 with --session6; 0.047 with "
                         "--explicit-damping)")
    ap.add_argument("--session6", action="store_true",
                    help="the session-6 figures' setting: linear kicks with the exact kick on "
                         "the unloaded beams at factor 0.19 and the session-5 constants "
                         "(running_in_setup(slaved_unloaded=False))")
    ap.add_argument("--explicit-damping", action="store_true",
                    help="the session-5 explicit-damping kicks (default: the locally implicit "
                         "friction kicks of session 5b)")
    ap.add_argument("--maxfev", type=int, default=40)
    ap.add_argument("--identify", action="store_true", help="Nelder-Mead on both figures")
    ap.add_argument("--fit-e", action="store_true", help="with --identify: fit E as well")
    ap.add_argument("--start", type=float, nargs=3, metavar=("L0", "DC", "E"),
                    default=(0.6, 4e-3, E_SESSION4))
    ap.add_argument("--ensemble", type=float, nargs="+", default=[0.0], metavar="OFFSET",
                    help="with --identify: J averaged over runs at step factor (1 + OFFSET) "
                         "(session 7: 0 -0.013 0.013, the symmetry-broken-state lottery)")
    ap.add_argument("--steps", action="store_true", help="step-factor convergence")
    ap.add_argument("--check", type=float, nargs="+", metavar="L0 DC [E]", default=None)
    ap.add_argument("--mirror", action="store_true",
                    help="the y >= 0 half network (lugre_mirror, session 6): the symmetric "
                         "orbit, NOT the full network's cycles")
    ap.add_argument("--adaptive-tolerance", type=float, default=None, metavar="ETA",
                    help="the step-size controller of the implicit kicks (session 6)")
    ap.add_argument("--adaptive-range", type=float, nargs=2, default=None,
                    metavar=("LO", "HI"), help="step factors of the controller")
    ap.add_argument("--kick-updates", type=int, default=None,
                    help="Newton updates per implicit kick at most (1: linearly implicit)")
    ap.add_argument("--slaved-unloaded", action="store_true",
                    help="with linear kicks: the near-unloaded beams' kicks with the bristle "
                         "slaved (refine_unloaded, session 6b; admits the controller); the "
                         "profile's default since session 7, so it only changes --session6")
    ap.add_argument("--no-running-in", action="store_true",
                    help="the checks of the profile's network without running-in")
    args = ap.parse_args()
    prof = running_in_setup(explicit_damping=args.explicit_damping,
                            slaved_unloaded=not args.session6)
    implicit = not args.explicit_damping
    sf = prof.step_factor if args.step_factor is None else args.step_factor
    print(f"fingertip running-in (seed TR {SEED_TR[0]} N / {SEED_TR[1]} s in "
          f"{TR_WINDOW[0]:g}-{TR_WINDOW[1]:g} s, SS {SEED_SS[0]} N / {SEED_SS[1]} s in "
          f"{SS_WINDOW[0]:g}-{SS_WINDOW[1]:g} s); load {os.getloadavg()[0]:.2f}")
    prof = dataclasses.replace(prof, step_factor=sf, mirror=args.mirror,
                               adaptive_tolerance=args.adaptive_tolerance)
    if args.kick_updates is not None:
        prof = dataclasses.replace(prof, kick_updates=args.kick_updates)
    if args.slaved_unloaded:
        prof = dataclasses.replace(prof, refine_unloaded=True)
    if args.adaptive_range is not None:
        prof = dataclasses.replace(prof, adaptive_step_range=(args.adaptive_range[0],
                                                              args.adaptive_range[1]))
    # --identify / --check run with exactly the integrator of the other flags (session 7):
    # the profile's kicks, Newton updates, slaved unloaded beams, at the step factor given.
    if args.identify:
        lam, dc, e = identify(args.duration, sf, args.fit_e, args.maxfev,
                              (args.start[0], args.start[1], args.start[2]), implicit, prof,
                              tuple(args.ensemble))
        checks(candidate(lam, dc, e, sf, implicit, prof), args.duration)
        return
    if args.check is not None:
        e = args.check[2] if len(args.check) > 2 else E_SESSION4
        checks(candidate(args.check[0], args.check[1], e, sf, implicit, prof), args.duration)
        return
    if args.steps:
        step_convergence(prof, args.duration)
        return
    if args.no_running_in:
        prof = dataclasses.replace(prof, running_in=None)
    print("profile fingertip.running_in_setup():")
    checks(prof, args.duration)


if __name__ == "__main__":
    main()
