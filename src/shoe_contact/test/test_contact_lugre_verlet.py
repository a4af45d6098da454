"""Second-order compiled LuGre integrator (lugre_verlet): kernel vs numpy, order, seed checks."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.fingertip import FingertipSetup, stick_slip_cycles
from shoe_contact.core.geometry import BeamGrid, spring_stiffness
from shoe_contact.core.lugre import LugreParams, stribeck
from shoe_contact.core.lugre_verlet import VerletLugreNetwork, spring_edges


def _patch() -> tuple[sp.csr_matrix, LugreParams, np.ndarray]:
    g = BeamGrid.over_disc(0.002, 0.002)
    act = np.flatnonzero(g.inside)
    loc = -np.ones(g.rows * g.cols, dtype=np.int64)
    loc[act] = np.arange(act.size)
    i, j, e = g.neighbour_edges(g.inside)
    k = spring_stiffness(act.size, loc[i], loc[j], e, 4.4e3)
    p = LugreParams.from_totals(act.size, 9e-5, 7.38e3, 1e5, 0.04, 0.76, 0.57, 0.002, 2.0, 4.4e3)
    fz = np.array([2.0, 1.0, 1.5, 0.5])[: act.size]
    return k, p, fz


def _symplectic_euler(k: sp.csr_matrix, p: LugreParams, fz: np.ndarray, duration: float,
                      dt: float, sd: np.ndarray) -> np.ndarray:
    """Independent first-order reference: symplectic Euler, exact bristle update, tiny dt."""
    kd = k.toarray()
    n = fz.size
    u, v, z = np.zeros(2 * n), np.zeros(2 * n), np.zeros(2 * n)
    s = np.zeros(2)
    fz2 = np.repeat(fz, 2)
    out = []
    for _ in range(round(duration / dt)):
        speed = np.repeat(np.hypot(v[0::2], v[1::2]), 2)
        g = p.mu_c + (p.mu_s - p.mu_c) * np.exp(-((speed / p.v_s) ** p.alpha))
        c = p.sigma0 * speed / (g * fz2)
        f = p.sigma0 * z + p.sigma1 * (v - c * z) + p.sigma2 * v
        out.append(f[0::2].sum())
        v = v + dt * (-p.k_b * (u - np.tile(s, n)) - kd @ u - f) / p.mass
        u = u + dt * v
        a = np.exp(-c * dt)
        z = a * z + np.where(c * dt > 1e-12, (1 - a) / np.maximum(c, 1e-300), dt) * v
        s = s + dt * sd
    return np.array(out)


def _friction_ms(net: VerletLugreNetwork, ms: int, sd: np.ndarray) -> np.ndarray:
    out = np.zeros(ms)
    for i in range(ms):
        net.advance(1e-3, sd)
        out[i] = net.take_impulse()[:, 0].sum() / 1e-3
    return out


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_spring_edges_reproduce_k_u(seed: int) -> None:
    net, _, _ = FingertipSetup().build()
    i, j, c, r = spring_edges(net.K)
    u = np.random.default_rng(seed).normal(size=(net.n, 2))
    ku = np.zeros((net.n, 2))
    ku[:, 0] = r[:, 0] * u[:, 0] + r[:, 1] * u[:, 1]
    ku[:, 1] = r[:, 1] * u[:, 0] + r[:, 2] * u[:, 1]
    d = u[i] - u[j]
    fe = np.stack([c[:, 0] * d[:, 0] + c[:, 1] * d[:, 1], c[:, 1] * d[:, 0] + c[:, 2] * d[:, 1]],
                  axis=1)
    np.add.at(ku, i, fe)
    np.add.at(ku, j, -fe)
    assert np.allclose(ku.ravel(), net.K @ u.ravel(), rtol=1e-12, atol=1e-9)
    assert np.all(r == 0.0)  # a pure spring network has no residual diagonal


@pytest.mark.parametrize("v_d", [None, 0.002])
def test_compiled_kernel_matches_the_numpy_reference(v_d: float | None) -> None:
    # the fingertip patch dragged fast enough to go through stick, partial slip and sliding
    net, _, _ = FingertipSetup().build()
    sd = np.array([0.03, 0.01])
    a = VerletLugreNetwork(net.K, net.p, net.f_z, sigma1_decay_velocity=v_d)
    b = VerletLugreNetwork(net.K, net.p, net.f_z, sigma1_decay_velocity=v_d, compiled=False)
    for _ in range(6):
        a.advance(0.01, sd)
        b.advance(0.01, sd)
    assert np.abs(b.u).max() > 1e-3  # the tips slid well beyond the bristle reach
    for x, y in ((a.u, b.u), (a.v, b.v), (a.z, b.z), (a.impulse, b.impulse)):
        assert np.allclose(x, y, rtol=1e-8, atol=1e-9 * np.abs(y).max())


def test_matches_an_independent_fine_explicit_reference() -> None:
    k, p, fz = _patch()
    sd = np.array([0.02, 0.0])
    ref = _symplectic_euler(k, p, fz, 0.03, 2e-6, sd)  # first order: 7e-5 off at 2 µs
    ref_ms = ref.reshape(30, -1).mean(axis=1)
    got = _friction_ms(VerletLugreNetwork(k, p, fz), 30, sd)
    assert ref_ms.max() > 0.9 * 0.57 * fz.sum()  # the patch reached sliding
    assert np.max(np.abs(got - ref_ms)) < 1e-3 * np.max(np.abs(ref_ms))


def test_the_step_error_falls_with_the_step_and_is_small() -> None:
    # linear part second order; the mid-step bristle rate in the end kick leaves a first-order
    # term with a small constant (module docstring): halving the step must at least halve it
    k, p, fz = _patch()
    sd = np.array([0.02, 0.0])
    fine = _friction_ms(VerletLugreNetwork(k, p, fz, step_factor=0.75 / 64), 30, sd)
    err = [np.max(np.abs(_friction_ms(VerletLugreNetwork(k, p, fz, step_factor=f), 30, sd)
                         - fine)) for f in (0.2, 0.1, 0.05)]
    assert err[0] / err[1] > 1.7 and err[1] / err[2] > 1.7
    assert err[0] < 1e-4 * np.max(np.abs(fine))


@pytest.mark.parametrize("v_d", [None, 0.001])
def test_steady_sliding_friction_matches_3_9(v_d: float | None) -> None:
    p = LugreParams.from_totals(1, 7e-3, 7.38e4, 1e6, 5.0, 0.76, 0.57, 0.002, 2.0, 0.0)
    net = VerletLugreNetwork(sp.csr_matrix((2, 2)), p, np.array([80.0]),
                             sigma1_decay_velocity=v_d)
    v = 0.05
    net.advance(0.2, np.array([v, 0.0]))
    expected = 80.0 * float(stribeck(np.array([v]), p)[0]) + p.sigma2 * v
    assert net.total_friction[0] == pytest.approx(expected, rel=2e-3)


def test_step_from_stiffness_and_mass() -> None:
    net, _, _ = FingertipSetup().build()
    a = VerletLugreNetwork(net.K, net.p, net.f_z, step_factor=0.5)
    lam = float(np.linalg.eigvalsh(net.K.toarray())[-1])
    omega = np.sqrt((net.p.k_b + net.p.sigma0 + lam) / net.p.mass)
    assert a.h_max == pytest.approx(1.0 / omega, rel=1e-9)
    steps = a.advance(0.01, np.zeros(2))
    assert steps == int(np.ceil(0.01 / a.h_max))


def test_bad_settings() -> None:
    k, p, fz = _patch()
    for kw in ({"step_factor": 0.0}, {"step_factor": 1.0}, {"sigma1_decay_velocity": -1.0},
               {"sigma1_decay_velocity": float("nan")}):
        with pytest.raises(ModelParameterError):
            VerletLugreNetwork(k, p, fz, **kw)  # type: ignore[arg-type]
    with pytest.raises(ModelParameterError):
        VerletLugreNetwork(k, p, fz).set_normal_load(np.ones(fz.size + 1))
    with pytest.raises(ModelParameterError):
        FingertipSetup(scheme="euler").build_network()


def test_fingertip_stick_slip_is_converged_at_the_default_step() -> None:
    # Table 3.2 as read (docs): the cycle at h and at h/2 agree (the first-order schemes of
    # sessions 1-2 moved the period by 8 % between dt 4 and 1 µs)
    res = []
    for factor in (0.75, 0.375):
        net, _, _ = FingertipSetup(step_factor=factor).build_network()
        f = np.zeros(250)
        for i in range(250):
            net.advance(0.01, np.array([8.8e-4, 0.0]))
            f[i] = net.take_impulse()[:, 0].sum() / 0.01
        res.append(stick_slip_cycles(0.01 * np.arange(1, 251), f))
    a, b = res
    assert a.amplitudes.size >= 2 and b.amplitudes.size >= 2
    assert np.median(a.amplitudes) == pytest.approx(np.median(b.amplitudes), rel=0.05)
    assert np.median(a.periods) == pytest.approx(np.median(b.periods), rel=0.05)
    assert 12.0 < np.median(b.amplitudes) < 20.0 and 0.4 < np.median(b.periods) < 0.6


def test_exp_neg_and_the_alpha_fallback() -> None:
    from shoe_contact.core.lugre_verlet import EXP_NEG_CUTOFF, _exp_neg
    x = np.concatenate([np.linspace(0.0, EXP_NEG_CUTOFF - 1e-9, 2001), [1e-14, 1e-8, 1e-3]])
    got = np.array([_exp_neg(float(v)) for v in x])
    assert np.max(np.abs(got - np.exp(-x)) / np.exp(-x)) < 2e-12
    assert _exp_neg(EXP_NEG_CUTOFF) == 0.0 and _exp_neg(1e6) == 0.0
    k, p, fz = _patch()
    q = LugreParams(p.mass, p.k_b, p.sigma0, p.sigma1, p.sigma2, p.mu_s, p.mu_c, p.v_s, 1.5,
                    p.k_e)
    net = VerletLugreNetwork(k, q, fz)
    assert not net.compiled  # the kernel is specialised to the seed's α = 2
    net.advance(0.005, np.array([0.02, 0.0]))
    assert np.all(np.isfinite(net.u)) and np.abs(net.u).max() > 0.0


def test_a_load_drop_clips_the_bristles_to_their_new_reach() -> None:
    k, p, fz = _patch()
    net = VerletLugreNetwork(k, p, fz)
    net.advance(0.02, np.array([0.02, 0.0]))  # sliding: bristles at g f_z / σ0
    net.set_normal_load(0.1 * fz)
    reach = p.mu_s * net.f_z / p.sigma0
    assert np.all(np.hypot(net.z[:, 0], net.z[:, 1]) <= reach * (1 + 1e-12))
    net.advance(0.02, np.array([0.02, 0.0]))
    assert np.all(np.isfinite(net.u))
    assert np.abs(net.total_friction[0]) < 1.5 * p.mu_s * net.f_z.sum()


@settings(max_examples=15, deadline=None)
@given(st.floats(1e-5, 1e-3), st.floats(1e2, 1e4), st.floats(1e4, 1e6), st.floats(0.0, 10.0),
       st.floats(1e-3, 5e-2), st.floats(-1.0, 1.0), st.sampled_from([None, 0.001, 0.01]),
       st.integers(0, 2**31 - 1))
def test_kernel_equals_reference_for_any_parameters(mass: float, k_e: float, sigma0: float,
                                                    sigma2: float, speed: float,
                                                    direction: float, v_d: float | None,
                                                    seed: int) -> None:
    g = BeamGrid.over_disc(0.004, 0.002)
    act = np.flatnonzero(g.inside)
    loc = -np.ones(g.rows * g.cols, dtype=np.int64)
    loc[act] = np.arange(act.size)
    i, j, e = g.neighbour_edges(g.inside)
    k = spring_stiffness(act.size, loc[i], loc[j], e, k_e)
    p = LugreParams.from_totals(act.size, mass, 0.1 * sigma0, sigma0, sigma2, 0.8, 0.5,
                                0.002, 2.0, k_e)
    fz = np.random.default_rng(seed).uniform(0.01, 2.0, act.size)
    sd = speed * np.array([np.cos(direction), np.sin(direction)])
    a = VerletLugreNetwork(k, p, fz, sigma1_decay_velocity=v_d)
    b = VerletLugreNetwork(k, p, fz, sigma1_decay_velocity=v_d, compiled=False)
    dur = 200 * a.h_max
    a.advance(dur, sd)
    b.advance(dur, sd)
    scale = max(float(np.abs(b.u).max()), 1e-12)
    assert np.allclose(a.u, b.u, rtol=1e-7, atol=1e-8 * scale)
    assert np.allclose(a.impulse, b.impulse, rtol=1e-7,
                       atol=1e-8 * max(float(np.abs(b.impulse).max()), 1e-15))


def test_fingertip_sigma1_option_and_tip_velocity_record() -> None:
    # the literal reading: σ1^i = 2 sqrt(σ0^i m) with the beam tip mass; the option sets the
    # lumped σ1 of Table 3.2 directly (split over the N beams like σ0 and σ2, ch. 3.2.2)
    literal = FingertipSetup()
    net, _, _ = literal.build()
    m = literal.density * literal.beam_side**2 * literal.beam_height
    assert net.p.sigma1 == pytest.approx(2.0 * np.sqrt(literal.sigma0_total / net.n * m))
    assert literal.sigma1_total is None
    net2, _, _ = FingertipSetup(sigma1_total=800.0).build()
    assert net2.p.sigma1 * net2.n == pytest.approx(800.0)
    assert net2.p.sigma0 == net.p.sigma0 and net2.p.mass == net.p.mass
    # tip_velocity is the mean tip speed of every sample: it integrates to the final mean u_x
    from shoe_contact.core.fingertip import run_fingertip
    run = run_fingertip(FingertipSetup(), 0.3, sample=0.01, profile_every=0.1)
    vn, _, _ = FingertipSetup().build_network()
    vn.advance(0.3, np.array([8.8e-4, 0.0]), max_steps=None)
    assert float(np.sum(run.tip_velocity) * 0.01) == pytest.approx(float(vn.u[:, 0].mean()),
                                                                   rel=1e-3)
    # first loading, all stuck: the tips lag the stage (bristles and bending take the load)
    assert 0.0 < run.tip_velocity[-1] < 8.8e-4
