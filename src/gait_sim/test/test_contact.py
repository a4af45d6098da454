"""Friction law: a block on an incline sticks below tan(α) < μ_s and slides above it."""

import math

import numpy as np
import pytest
from gait_sim.core.contact import ContactParams, Floor, FloorPatch, PointContact
from gait_sim.core.errors import ConfigError
from hypothesis import given, settings
from hypothesis import strategies as st

G = 9.81


def _block_on_incline(alpha, mu_s, mu_d, T=1.0, h=1e-4, v0=0.0):
    """Point mass of 2 kg on a slope (slope frame: x down-slope, z normal), 4 sole points.

    Semi-implicit Euler with the implicit damping/stiffness of the contact law, as the
    walker's integrator does. Returns the positions over time.
    """
    m = 2.0
    params = ContactParams()
    contact = PointContact(4, params)
    floor = Floor(mu_s, mu_d)
    offsets = np.array([-0.03, -0.01, 0.01, 0.03])
    x, z = 0.0, -0.5 * m * G * math.cos(alpha) / (4 * params.k_normal)
    vx, vz = v0, 0.0
    gx, gz = G * math.sin(alpha), -G * math.cos(alpha)
    xs = []
    for _ in range(int(T / h)):
        pos = np.stack((x + offsets, np.full(4, z)), axis=1)
        vel = np.tile([vx, vz], (4, 1))
        cf = contact.evaluate(pos, vel, floor)
        fx, fz = cf.force[:, 0].sum(), cf.force[:, 1].sum()
        kx, kz = cf.stiffness[:, 0].sum(), cf.stiffness[:, 1].sum()
        cx, cz = cf.damping[:, 0].sum(), cf.damping[:, 1].sum()
        dvx = h * (fx + m * gx - h * kx * vx) / (m + h * cx + h * h * kx)
        dvz = h * (fz + m * gz - h * kz * vz) / (m + h * cz + h * h * kz)
        vx += dvx
        vz += dvz
        x += h * vx
        z += h * vz
        xs.append(x)
    return np.array(xs)


@pytest.mark.parametrize("alpha_deg", [5.0, 20.0, 40.0])
def test_block_sticks_below_static_friction(alpha_deg):
    alpha = math.radians(alpha_deg)
    mu_s = math.tan(alpha) * 1.15 + 0.02
    xs = _block_on_incline(alpha, mu_s, 0.8 * mu_s, T=0.5)
    # only the elastic deflection of the stick spring: well below a millimetre, no creep
    assert abs(xs[-1]) < 5e-4
    assert abs(xs[-1] - xs[len(xs) // 2]) < 1e-5


@pytest.mark.parametrize("alpha_deg,mu_s,mu_d", [(20.0, 0.3, 0.2), (30.0, 0.5, 0.1),
                                                 (10.0, 0.1, 0.05)])
def test_block_slides_with_dynamic_friction_acceleration(alpha_deg, mu_s, mu_d):
    alpha = math.radians(alpha_deg)
    assert math.tan(alpha) > mu_s
    T, h = 0.6, 1e-4
    xs = _block_on_incline(alpha, mu_s, mu_d, T=T, h=h)
    t = np.arange(1, len(xs) + 1) * h
    late = t > 0.2  # well past the Stribeck range (v >> v_s)
    coef = np.polyfit(t[late], xs[late], 2)
    a_expect = G * (math.sin(alpha) - mu_d * math.cos(alpha))
    assert 2 * coef[0] == pytest.approx(a_expect, rel=0.03)


def test_sliding_block_stops_on_flat_floor():
    # decelerates at mu_d g and then sticks: no drift afterwards
    xs = _block_on_incline(0.0, 0.6, 0.4, T=0.6, v0=1.0)
    stop = 1.0**2 / (2 * 0.4 * G)
    assert xs[-1] == pytest.approx(stop, rel=0.05)
    assert abs(xs[-1] - xs[-1000]) < 1e-5


def test_floor_patches_and_validation():
    floor = Floor(1.05, 0.75, [FloorPatch(1.0, 1.5, 0.08, 0.05)])
    mu_s, mu_d = floor.friction(np.array([0.5, 1.2, 1.6]))
    assert list(mu_s) == [1.05, 0.08, 1.05]
    assert list(mu_d) == [0.75, 0.05, 0.75]
    with pytest.raises(ConfigError):
        Floor(0.5, 0.7)
    with pytest.raises(ConfigError):
        Floor(1.0, 0.5, [FloorPatch(2.0, 1.0, 0.1, 0.05)])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.02, 0.005), st.floats(-2.0, 2.0),
                          st.floats(-1.0, 1.0)), min_size=1, max_size=30),
       st.floats(0.05, 1.2), st.floats(0.2, 1.0))
def test_friction_never_exceeds_the_coulomb_limit(steps, mu_s, ratio):
    # whatever the motion, |F_t| <= μ_s F_n, F_n >= 0, and a sliding point carries μ(v) F_n
    mu_d = mu_s * ratio
    contact = PointContact(1, ContactParams())
    floor = Floor(mu_s, mu_d)
    x = 0.0
    for z, vx, vz in steps:
        x += vx * 1e-3
        cf = contact.evaluate(np.array([[x, z]]), np.array([[vx, vz]]), floor)
        fn, ft = cf.force[0, 1], cf.force[0, 0]
        assert fn >= 0.0
        assert abs(ft) <= mu_s * fn + 1e-9
        if z >= 0.0:
            assert fn == 0.0 and ft == 0.0
        if cf.sliding[0]:
            assert abs(ft) >= mu_d * fn - 1e-9
