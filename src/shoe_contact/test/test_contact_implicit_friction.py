"""Locally implicit friction kicks of the LuGre/beam network (issue 5 s5b, lugre_verlet)."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.fingertip import FingertipSetup, run_fingertip, running_in_setup
from shoe_contact.core.lugre import LugreParams, stribeck
from shoe_contact.core.lugre_verlet import (
    VerletLugreNetwork,
    implicit_step_cap,
    max_spring_eigenvalue,
)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_contact_running_in import _window  # the cycle read-out of the profile


def _profile_network(running_in: bool, step_factor: float,
                     compiled: bool = True) -> VerletLugreNetwork:
    setup = running_in_setup(slaved_unloaded=False)
    net, _, _ = setup.build()
    return VerletLugreNetwork(net.K, net.p, net.f_z, step_factor=step_factor,
                              running_in=setup.running_in if running_in else None,
                              implicit_friction=True, compiled=compiled)


@settings(max_examples=5, deadline=None, derandomize=True)
@given(st.booleans(), st.floats(0.05, 0.4), st.floats(1e-3, 5e-2), st.floats(-1.0, 1.0))
def test_implicit_kernel_equals_reference(running_in: bool, step_factor: float, speed: float,
                                          direction: float) -> None:
    # the compiled kernel (fixed Newton count) against the numpy reference (bisection to
    # convergence) on the profile's patch. Short runs: creeping tips in the Stribeck range
    # are locally unstable (rate ~σ1 |ρ g'/g| / m ~ 1e4 1/s), so two correct integrations
    # part after ~10 ms of drag at 5 v_s (1e-12 -> 1e-2)
    a = _profile_network(running_in, step_factor)
    b = _profile_network(running_in, step_factor, compiled=False)
    sd = speed * np.array([np.cos(direction), np.sin(direction)])
    dur = 150 * a.h_max
    a.advance(dur, sd)
    b.advance(dur, sd)
    for x, y in ((a.u, b.u), (a.v, b.v), (a.z, b.z), (a.impulse, b.impulse),
                 (a.distance, b.distance)):
        assert np.allclose(x, y, rtol=1e-7, atol=1e-8 * max(float(np.abs(y).max()), 1e-15))


def test_fast_drag_kernel_equals_reference_and_tips_slide() -> None:
    a = _profile_network(True, 0.19)
    b = _profile_network(True, 0.19, compiled=False)
    sd = np.array([0.03, 0.01])
    for _ in range(2):
        a.advance(0.005, sd)
        b.advance(0.005, sd)
    assert np.abs(b.u).max() > 1e-4  # well beyond the bristle reach (~3e-5 m)
    for x, y in ((a.u, b.u), (a.v, b.v), (a.z, b.z), (a.impulse, b.impulse)):
        assert np.allclose(x, y, rtol=1e-8, atol=1e-9 * np.abs(y).max())


def test_step_chooser_drops_the_damping_cap() -> None:
    # explicit kicks: h <= m / (σ1 + σ2); implicit: h = factor * 2 / ω_max up to half the
    # single-root bound, m / (σ1 (κ_max - 1) - σ2)
    setup = running_in_setup(slaved_unloaded=False)
    net, _, _ = setup.build()
    p = net.p
    omega = np.sqrt((p.k_b + p.sigma0 + max_spring_eigenvalue(net.K)) / p.mass)
    old = VerletLugreNetwork(net.K, p, net.f_z, step_factor=0.75)
    new = VerletLugreNetwork(net.K, p, net.f_z, step_factor=0.3, implicit_friction=True)
    assert old.h_max == pytest.approx(p.mass / (p.sigma1 + p.sigma2), rel=1e-12)
    assert new.h_max == pytest.approx(0.6 / omega, rel=1e-9)
    assert new.h_max > 1.4 * old.h_max
    # κ_max independently: the largest slope d(c(ρ) ρ_z)/dρ for |z| at its reach μ_S f_z/σ0,
    # by finite differences of c on a fine speed grid
    rho = np.linspace(0.0, 6.0 * p.v_s, 200001)
    g = p.mu_c + (p.mu_s - p.mu_c) * np.exp(-((rho / p.v_s) ** 2))
    c_reach = rho / g * p.mu_s  # c(ρ) |z| at the reach, per unit σ0 / f_z * f_z / σ0
    kappa = float(np.max(np.diff(c_reach) / np.diff(rho)))
    cap = p.mass / (p.sigma1 * (kappa - 1.0) - p.sigma2)
    assert implicit_step_cap(p, None) == pytest.approx(cap, rel=1e-4)
    huge = VerletLugreNetwork(net.K, p, net.f_z, step_factor=0.95, implicit_friction=True)
    assert huge.h_max == pytest.approx(implicit_step_cap(p, setup.running_in), rel=1e-12)
    assert huge.h_max > 1.9 * old.h_max


def test_steady_sliding_at_a_step_beyond_the_old_damping_cap() -> None:
    # one heavily damped beam (σ1 = 2 sqrt(σ0 m), σ1 / m = 1.4e5 1/s) dragged at 10 v_s with
    # h > m / σ1: the explicit half kick would overshoot; the implicit kicks settle on (3.9)
    p = LugreParams.from_totals(1, 2e-4, 7.38e4, 1e6, 5.0, 0.76, 0.57, 0.002, 2.0, 0.0)
    net = VerletLugreNetwork(sp.csr_matrix((2, 2)), p, np.array([80.0]), step_factor=0.95,
                             implicit_friction=True)
    assert net.h_max > 1.5 * p.mass / p.sigma1
    v = 0.02
    net.advance(0.2, np.array([v, 0.0]))
    expected = 80.0 * float(stribeck(np.array([v]), p)[0]) + p.sigma2 * v
    assert net.total_friction[0] == pytest.approx(expected, rel=2e-3)
    assert float(net.v[0, 0]) == pytest.approx(v, rel=1e-3)
    imp = net.take_impulse()
    net.advance(0.01, np.array([v, 0.0]))
    assert net.take_impulse()[0, 0] / 0.01 == pytest.approx(expected, rel=2e-3)
    assert imp.shape == (1, 2)


def test_converged_against_the_explicit_small_step() -> None:
    # the profile's first cycles (1-3 s): implicit kicks at factor 0.19 (4x fewer steps)
    # against the explicit-damping kicks at their converged 0.047 (measured: -6 % / -3 %);
    # at 0.75 (the cap: 0.4) the slip avalanches are not resolved and the cycle is >15 % small
    ref = run_fingertip(running_in_setup(explicit_damping=True), 3.0, sample=0.01,
                        profile_every=1.0)
    # (the iterated kicks; the profile's linearly implicit kicks are checked against these in
    # test_contact_adaptive_steps.py)
    new = run_fingertip(running_in_setup(linear_kicks=False), 3.0, sample=0.01,
                        profile_every=1.0)
    coarse = run_fingertip(dataclasses.replace(running_in_setup(linear_kicks=False),
                                               step_factor=0.75), 3.0,
                           sample=0.01, profile_every=1.0)
    a_ref, t_ref, k_ref = _window(ref.t, ref.friction, 1.0, 3.0)
    a_new, t_new, k_new = _window(new.t, new.friction, 1.0, 3.0)
    a_c, _, _ = _window(coarse.t, coarse.friction, 1.0, 3.0)
    assert new.steps < 0.3 * ref.steps
    assert a_new == pytest.approx(a_ref, rel=0.08)
    assert t_new == pytest.approx(t_ref, rel=0.05)
    assert k_new == pytest.approx(k_ref, rel=0.02)
    assert float(np.mean(new.friction)) == pytest.approx(float(np.mean(ref.friction)), rel=0.01)
    assert a_c < 0.85 * a_ref


def test_bad_implicit_settings() -> None:
    net, _, _ = FingertipSetup().build()
    with pytest.raises(ModelParameterError):
        VerletLugreNetwork(net.K, net.p, net.f_z, implicit_friction=True,
                           sigma1_decay_velocity=0.002)
    with pytest.raises(ModelParameterError):
        VerletLugreNetwork(net.K, dataclasses.replace(net.p, alpha=1.5), net.f_z,
                           implicit_friction=True)
    with pytest.raises(ModelParameterError):
        dataclasses.replace(running_in_setup(slaved_unloaded=False), scheme="exponential",
                            running_in=None).build_network()
