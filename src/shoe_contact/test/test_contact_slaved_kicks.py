"""Slaved-bristle kicks of the near-unloaded beams (``refine_unloaded``, issue 5 s6b)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.fingertip import running_in_setup
from shoe_contact.core.lugre_verlet import (
    UNLOADED_LOAD_FRACTION,
    VerletLugreNetwork,
    _slaved_kicks,
    implicit_step_cap,
    slaved_kicks_reference,
)

SD = np.array([8.8e-4, 0.0])


def _net(step_factor: float = 0.19, refine: bool = True, kick_updates: int | None = 1,
         adaptive: float | None = None,
         step_range: tuple[float, float] = (0.095, 0.6)) -> VerletLugreNetwork:
    setup = running_in_setup(slaved_unloaded=False)
    net, _, _ = setup.build()
    return VerletLugreNetwork(net.K, net.p, net.f_z, step_factor=step_factor,
                              running_in=setup.running_in, implicit_friction=True,
                              kick_updates=kick_updates, refine_unloaded=refine,
                              adaptive_tolerance=adaptive, adaptive_step_range=step_range)


def test_slaved_kick_kernel_equals_its_numpy_reference() -> None:
    rng = np.random.default_rng(5)
    n = 12
    bv = rng.normal(scale=1e-7, size=(2, n))
    f_z = rng.uniform(1e-9, 2.0, n)
    mu_c = rng.uniform(0.3, 0.57, n)
    mu_s = mu_c + rng.uniform(0.0, 0.2, n)
    s0, v_s, a_sl = 1.2e4, 0.002, 3.3e-5
    idx = np.array([0, 3, 7, 11], dtype=np.int64)
    rho = np.full(n, -1.0)
    c_out = np.full(n, -1.0)
    v = np.full((2, n), -1.0)
    _slaved_kicks(idx, bv, rho, a_sl, s0 / f_z, mu_c, mu_s - mu_c, 1.0 / v_s**2, v, c_out)
    v_ref, c_ref = slaved_kicks_reference(bv.T[idx], a_sl, f_z[idx], s0, mu_c[idx],
                                          mu_s[idx], v_s)
    assert np.allclose(v[:, idx].T, v_ref, rtol=1e-14, atol=0)
    assert np.allclose(c_out[idx], c_ref, rtol=1e-11, atol=0)
    assert np.allclose(rho[idx], np.hypot(v_ref[:, 0], v_ref[:, 1]), rtol=1e-14, atol=0)
    others = np.setdiff1d(np.arange(n), idx)  # untouched
    assert np.all(rho[others] == -1.0) and np.all(v[:, others] == -1.0)


def test_slaved_kick_is_the_exact_kick_of_a_saturated_bristle() -> None:
    # the implicit kick A v - β c(|v|) z = b (seed (3.1), (3.7)) for an unloaded beam whose
    # bristle sits on its sliding value z = v0 / c(|v0|) along b, solved by bisection here;
    # sliding well above v_s (g = μ_C at both speeds) its root is b / (A - β)
    m, s0, s1, s2, h = 3.3e-5, 1.2e4, 6.9, 5e-4, 2.6e-5
    mu_s, mu_c, v_s, f_z = 0.76, 0.57, 0.002, 3.3e-9
    a_m, beta = m + 0.5 * h * (s1 + s2), 0.5 * h * s1

    def rate(r: float) -> float:
        return s0 * r / (f_z * (mu_c + (mu_s - mu_c) * math.exp(-((r / v_s) ** 2))))

    v0 = 0.05
    z_mag = v0 / rate(v0)  # |z| = μ_C f_z / σ0: on its reach at g = μ_C
    b_mag = 2e-6
    lo, hi = 0.0, 10.0 * b_mag / (a_m - beta)
    for _ in range(200):  # φ(ρ) = A ρ - (|b| + β c(ρ) |z|): b and z parallel
        mid = 0.5 * (lo + hi)
        if a_m * mid - (b_mag + beta * rate(mid) * z_mag) <= 0.0:
            lo = mid
        else:
            hi = mid
    v_sl, _ = slaved_kicks_reference(np.array([[b_mag, 0.0]]), a_m - beta, np.array([f_z]),
                                     s0, np.array([mu_c]), np.array([mu_s]), v_s)
    assert 0.5 * (lo + hi) > 10.0 * v_s
    assert v_sl[0, 0] == pytest.approx(0.5 * (lo + hi), rel=1e-9)


def test_unloaded_beams_are_the_load_floor_beams() -> None:
    net = _net()
    assert net._refine.size == 8  # the fingertip's clipped-to-zero corners
    assert np.all(net.f_z[net._refine] <= UNLOADED_LOAD_FRACTION * net.f_z.max())
    assert np.all(np.delete(net.f_z, net._refine) > 1e-4 * net.f_z.max())
    assert _net(refine=False)._refine.size == 0


def test_slaved_unloaded_beams_leave_the_loaded_patch_unchanged() -> None:
    # 0.1 s of the profile at its step 0.19: the slaved corners change only what carries
    # ~1e-9 N (the symmetry breaking later amplifies any round-off, so short)
    a, b = _net(refine=True), _net(refine=False)
    for _ in range(10):
        a.advance(0.01, SD)
        b.advance(0.01, SD)
        assert np.allclose(a.total_friction, b.total_friction, rtol=0,
                           atol=1e-7 * float(np.abs(b.total_friction).max()))
    loaded = np.delete(np.arange(a.n), a._refine)
    assert np.allclose(a.u[loaded], b.u[loaded], rtol=0,
                       atol=1e-7 * float(np.abs(b.u).max()))


def test_linear_kicks_at_the_kick_cap_stay_bounded_with_slaved_unloaded_beams() -> None:
    # without the slaved corners a corner beam ran away at ~0.35 s (0.37 -> 10 m/s in two
    # steps, then NaN); the run is refused without them
    with pytest.raises(ModelParameterError, match="half the kick's cap"):
        _net(step_factor=0.4, refine=False)
    net = _net(step_factor=0.4)
    for _ in range(50):  # 0.5 s: partial slip, before the first whole slip (0.86 s)
        net.advance(0.01, SD)
        assert np.all(np.isfinite(net.v))
        assert float(np.abs(net.v).max()) < 0.05
    assert net.newton_updates == net.kicks


def test_controller_with_linear_kicks() -> None:
    # pinned at a step below half the cap: the fixed linear kernel's trajectory
    fixed = _net(step_factor=0.1, refine=False)
    pinned = _net(step_factor=0.1, refine=False, adaptive=1e-12, step_range=(0.1, 0.3))
    for _ in range(20):
        duration = 10 * fixed.h_max
        assert pinned.advance(duration, SD) == fixed.advance(duration, SD) == 10
    for x, y in ((pinned.u, fixed.u), (pinned.v, fixed.v), (pinned.impulse, fixed.impulse)):
        assert np.allclose(x, y, rtol=0, atol=1e-10 * max(float(np.abs(y).max()), 1e-30))
    assert pinned.newton_updates == pinned.kicks  # all linear
    # free controller with the slaved corners: every kick linear, bounded
    net = _net(adaptive=0.01)
    half_cap = 0.5 * implicit_step_cap(net.p, net.running_in)
    steps = 0
    largest = 0.0
    for _ in range(30):
        steps += net.advance(0.01, SD)
        largest = max(largest, float(net._ctl[0]))
        assert np.all(np.isfinite(net.v)) and float(np.abs(net.v).max()) < 0.05
    assert net.newton_updates == net.kicks == 2 * steps
    assert largest > 1.5 * half_cap  # linear kicks beyond where they were refused
    # without them the steps above half the cap fall back to the iterated kick
    mixed = _net(refine=False, adaptive=0.01)
    for _ in range(30):
        mixed.advance(0.01, SD)
    assert np.all(np.isfinite(mixed.v))
    assert mixed.newton_updates > mixed.kicks
