"""Mirror-symmetric half of the fingertip network (issue 5 s6, lugre_mirror)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.fingertip import running_in_setup
from shoe_contact.core.lugre_mirror import (
    MirroredLugreNetwork,
    half_stiffness,
    mirror_map,
    mirror_spring_edges,
)
from shoe_contact.core.lugre_verlet import _spring_force_signed


def _patch() -> tuple[sp.csr_matrix, np.ndarray, np.ndarray, np.ndarray]:
    net, x, y = running_in_setup(slaved_unloaded=False).build()
    return sp.csr_matrix(net.K), net.f_z, x, y


def test_mirror_map_pairs_every_beam_with_its_image() -> None:
    _, _, x, y = _patch()
    upper, mirror = mirror_map(x, y)
    assert upper.size * 2 == x.size
    assert np.allclose(x[mirror], x) and np.allclose(y[mirror], -y)
    assert np.array_equal(mirror[mirror], np.arange(x.size))


@settings(max_examples=10, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1))
def test_half_forces_equal_full_forces_of_a_symmetric_state(seed: int) -> None:
    # independent reference: the full operator applied to the mirror-extended state
    k, _, x, y = _patch()
    upper, mirror = mirror_map(x, y)
    rng = np.random.default_rng(seed)
    uh = rng.normal(size=(upper.size, 2))
    full = np.zeros((x.size, 2))
    full[upper] = uh
    full[mirror[upper]] = uh * [1.0, -1.0]
    f_full = -(k @ full.ravel()).reshape(-1, 2)[upper]
    kh = half_stiffness(k, upper, mirror)
    assert abs(kh - kh.T).max() == 0.0
    assert np.allclose(-(kh @ uh.ravel()).reshape(-1, 2), f_full, rtol=1e-12,
                       atol=1e-12 * np.abs(f_full).max())
    ei, ej, ec, rd, es = mirror_spring_edges(k, upper, mirror)
    assert set(es.tolist()) == {1.0, -1.0}
    out = np.empty((2, upper.size))
    _spring_force_signed(np.ascontiguousarray(uh.T), 0.0, 0.0, 0.0, ei, ej,
                         np.ascontiguousarray(ec.T), es, np.ascontiguousarray(rd.T), out)
    assert np.allclose(out.T, f_full, rtol=1e-12, atol=1e-12 * np.abs(f_full).max())


def test_half_network_equals_full_network_before_the_symmetry_breaks() -> None:
    # 0.1 s of drag (outer ring already slipping): the full network stays symmetric to
    # round-off until ~0.12 s, then a symmetry-breaking instability amplifies it (docs)
    full_setup = running_in_setup(slaved_unloaded=False)
    full, _, _ = full_setup.build_network()
    half, _, _ = dataclasses.replace(full_setup, mirror=True).build_network()
    assert isinstance(half, MirroredLugreNetwork)
    assert half.half.n * 2 == full.n and half.h_max == full.h_max
    sd = np.array([full_setup.sliding_velocity, 0.0])
    for _ in range(10):
        assert half.advance(0.01, sd) == full.advance(0.01, sd)
        assert np.allclose(half.u, full.u, rtol=0, atol=1e-11 * np.abs(full.u).max())
        assert np.allclose(half.z, full.z, rtol=0, atol=1e-11 * np.abs(full.z).max())
        assert np.allclose(half.take_impulse(), full.take_impulse(), rtol=0, atol=1e-13)
    assert np.array_equal(half.slipping(), full.slipping())
    reach = full.coefficients()[0] * full.f_z / full.p.sigma0  # outer tips have slid
    slid = np.hypot(full.u[:, 0], full.u[:, 1]) > reach
    assert slid.any() and not slid.all()
    assert abs(half.total_friction[1]) < 1e-12
    assert np.allclose(half.distance, full.distance, rtol=1e-9, atol=1e-15)


def test_half_kernel_equals_half_reference_on_a_fast_drag() -> None:
    k, f_z, x, y = _patch()
    p = running_in_setup(slaved_unloaded=False).build()[0].p
    ri = running_in_setup(slaved_unloaded=False).running_in
    a = MirroredLugreNetwork(k, p, f_z, x, y, 0.19, ri, True)
    b = MirroredLugreNetwork(k, p, f_z, x, y, 0.19, ri, True, compiled=False)
    sd = np.array([0.03, 0.0])
    for _ in range(2):
        a.advance(0.005, sd)
        b.advance(0.005, sd)
    for u, w in ((a.u, b.u), (a.v, b.v), (a.z, b.z), (a.impulse, b.impulse)):
        assert np.allclose(u, w, rtol=0, atol=1e-9 * np.abs(w).max())
    assert a.half.newton_updates <= 3 * a.half.kicks


def test_mirror_rejects_what_breaks_the_symmetry() -> None:
    k, f_z, x, y = _patch()
    p = running_in_setup(slaved_unloaded=False).build()[0].p
    net = MirroredLugreNetwork(k, p, f_z, x, y, 0.19, None, True)
    with pytest.raises(ModelParameterError, match="along x"):
        net.advance(0.001, np.array([1e-3, 1e-4]))
    bad = f_z.copy()
    bad[int(np.argmax(y))] *= 1.1
    with pytest.raises(ModelParameterError, match="normal load"):
        MirroredLugreNetwork(k, p, bad, x, y, 0.19, None, True)
    with pytest.raises(ModelParameterError, match="implicit"):
        MirroredLugreNetwork(k, p, f_z, x, y, 0.19, None, False)
    with pytest.raises(ModelParameterError, match="axis"):
        mirror_map(np.array([0.0, 1.0]), np.array([0.0, 0.0]))
    with pytest.raises(ModelParameterError, match="not symmetric"):
        mirror_map(np.array([0.0, 1.0]), np.array([1.0, -2.0]))
    with pytest.raises(ModelParameterError, match="scheme 'verlet'"):
        dataclasses.replace(running_in_setup(slaved_unloaded=False), mirror=True,
                            scheme="exponential", running_in=None,
                            implicit_friction=False).build_network()
