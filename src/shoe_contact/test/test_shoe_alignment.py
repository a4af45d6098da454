import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from shoe_contact.core.shoe_alignment import (
    ShoeGeometryError,
    pressure_problem,
    wrench_mounting,
    wrench_to_shoe,
)

finite = st.floats(-500, 500)


@given(st.tuples(finite, finite, finite), st.tuples(finite, finite, finite),
       st.tuples(*[st.floats(-0.3, 0.3)] * 3))
def test_moment_transport_matches_cross_product(force, torque, pos):
    # sensor rotated 180 deg about z: x backward, y right, z up
    m = wrench_mounting("s", ["backward", "right", "up"], pos)
    f, t = wrench_to_shoe(m, force, torque)
    r = np.diag([-1.0, -1.0, 1.0])
    f_ref = r @ force
    t_ref = r @ torque + np.cross(pos, f_ref)
    assert np.allclose(f, f_ref) and np.allclose(t, t_ref, atol=1e-9)


def test_pure_vertical_load_gives_cop_at_sensor():
    m = wrench_mounting("heel", ["forward", "left", "up"], [0.05, 0.01, 0.0])
    f, t = wrench_to_shoe(m, (0.0, 0.0, 700.0), (0.0, 0.0, 0.0))
    # COP = (-My / Fz, Mx / Fz)
    assert np.isclose(-t[1] / f[2], 0.05) and np.isclose(t[0] / f[2], 0.01)


def test_bad_mounting():
    with pytest.raises(ShoeGeometryError):
        wrench_mounting("s", ["forward", "forward", "up"], [0, 0, 0])
    with pytest.raises(ShoeGeometryError):
        wrench_mounting("s", ["forward", "left", "down"], [0, 0, 0])  # left-handed
    with pytest.raises(ShoeGeometryError):
        wrench_mounting("s", ["forward", "left", "up"], [0, float("nan"), 0])


def test_pressure_checks():
    ok = ([1.0, 2.0], [0.0, 0.1], [0.0, 0.0], [1e-4, 1e-4])
    assert pressure_problem(*ok, expected_cells=2, negative_limit=100) is None
    assert "malformed" in pressure_problem([1.0], [0.0, 0.1], [0.0], [1e-4], 0, 100)
    assert "expected 32" in pressure_problem(*ok, expected_cells=32, negative_limit=100)
    assert "non-finite" in pressure_problem([float("nan"), 1.0], *ok[1:], 0, 100)
    assert "negative" in pressure_problem([-1e4, 1.0], *ok[1:], 0, 100)
    assert pressure_problem([-50.0, 1.0], *ok[1:], 0, 100) is None
