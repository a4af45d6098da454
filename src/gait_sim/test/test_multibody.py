"""Equations of motion of the 7-link walker: mass matrix and passive energy conservation."""

import numpy as np
from gait_sim.core.anthropometrics import Subject, subject_from_height_mass
from gait_sim.core.multibody import GRAVITY, NDOF, PlanarBiped
from hypothesis import given, settings
from hypothesis import strategies as st

BIPED = PlanarBiped(Subject())

angles = st.lists(st.floats(-1.5, 1.5), min_size=7, max_size=7)


def _com_positions(q):
    c, s = BIPED.trig(q)
    return BIPED.coms.evaluate(c, s, q, np.zeros(NDOF)).pos


@settings(max_examples=30, deadline=None)
@given(angles)
def test_mass_matrix_symmetric_positive_definite(th):
    q = np.concatenate(([0.3, 1.0], th))
    M, _ = BIPED.dynamics(q, np.zeros(NDOF))
    assert np.allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 1e-4


@settings(max_examples=15, deadline=None)
@given(angles)
def test_mass_matrix_matches_finite_difference_jacobians(th):
    # independent reference: Jacobians of the COM positions by central differences
    q = np.concatenate(([0.0, 1.0], th))
    eps = 1e-6
    J = np.zeros((7, 2, NDOF))
    for k in range(NDOF):
        dq = np.zeros(NDOF)
        dq[k] = eps
        J[:, :, k] = (_com_positions(q + dq) - _com_positions(q - dq)) / (2 * eps)
    M_ref = sum(BIPED.mass[i] * J[i].T @ J[i] for i in range(7))
    M_ref[2:, 2:] += np.diag(BIPED.inertia)
    M, _ = BIPED.dynamics(q, np.zeros(NDOF))
    assert np.allclose(M, M_ref, atol=1e-6)


def test_gravity_force_is_minus_potential_gradient():
    rng = np.random.default_rng(1)
    q = np.concatenate(([0.0, 1.0], rng.uniform(-1, 1, 7)))
    _, f = BIPED.dynamics(q, np.zeros(NDOF))
    eps = 1e-6
    grad = np.zeros(NDOF)
    for k in range(NDOF):
        dq = np.zeros(NDOF)
        dq[k] = eps
        grad[k] = (BIPED.energy(q + dq, np.zeros(NDOF))[1]
                   - BIPED.energy(q - dq, np.zeros(NDOF))[1]) / (2 * eps)
    assert np.allclose(f, -grad, atol=1e-5)
    assert np.isclose(f[1], -BIPED.total_mass * GRAVITY)


def _rk4(q, v, h):
    def acc(q, v):
        M, f = BIPED.dynamics(q, v)
        return np.linalg.solve(M, f)

    k1q, k1v = v, acc(q, v)
    k2q, k2v = v + 0.5 * h * k1v, acc(q + 0.5 * h * k1q, v + 0.5 * h * k1v)
    k3q, k3v = v + 0.5 * h * k2v, acc(q + 0.5 * h * k2q, v + 0.5 * h * k2v)
    k4q, k4v = v + h * k3v, acc(q + h * k3q, v + h * k3v)
    return (q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
            v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))


def test_passive_model_conserves_energy():
    # no contact, no actuation: a tumbling 7-link chain in free flight
    rng = np.random.default_rng(7)
    q = np.concatenate(([0.0, 2.0], rng.uniform(-1.0, 1.0, 7)))
    v = np.concatenate(([1.0, 0.5], rng.uniform(-3.0, 3.0, 7)))
    e0 = sum(BIPED.energy(q, v))
    scale = BIPED.energy(q, v)[0]
    for _ in range(400):
        q, v = _rk4(q, v, 5e-4)
    e1 = sum(BIPED.energy(q, v))
    assert abs(e1 - e0) < 1e-6 * max(scale, 1.0) * 100
    # and the motion was not trivial
    assert np.max(np.abs(v[2:])) > 0.5


def test_momentum_free_flight_com_parabola():
    # with no external force other than gravity the COM follows a parabola exactly
    q = np.concatenate(([0.0, 2.0], np.linspace(-0.5, 0.5, 7)))
    v = np.concatenate(([0.7, 0.0], np.linspace(2.0, -2.0, 7)))
    c0, cv0 = BIPED.com(q, v)
    T = 0.1
    for _ in range(200):
        q, v = _rk4(q, v, T / 200)
    c1, _ = BIPED.com(q, v)
    expect = c0 + cv0 * T + np.array([0.0, -0.5 * GRAVITY * T**2])
    assert np.allclose(c1, expect, atol=1e-7)


def test_subject_scaling_follows_winter_table():
    s = subject_from_height_mass(1.80, 80.0)
    assert np.isclose(s.thigh_length, 0.245 * 1.80)
    assert np.isclose(s.hat_mass, 0.678 * 80.0)
    assert np.isclose(s.thigh_inertia, s.thigh_mass * (0.323 * s.thigh_length) ** 2)
    total = s.hat_mass + 2 * (s.thigh_mass + s.shank_mass + s.foot_mass)
    assert np.isclose(total, 80.0, rtol=1e-9)
    assert s.validate() is None
