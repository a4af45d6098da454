"""Normal-load model (2.1)-(2.5), COP and RCOF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import legendre
from shoe_contact.core.errors import GeometryError
from shoe_contact.core.geometry import BeamGrid, Contour
from shoe_contact.core.normal_load import (
    NormalLoadConfig,
    NormalLoadModel,
    Wrench,
    centre_of_pressure,
    fit_lateral,
    lateral_factor,
    resultant_forces,
)
from shoe_contact.core.synthetic import SyntheticShoe, stance_pressure

GEOM = yaml.safe_load(
    (Path(__file__).resolve().parents[3] / "config" / "shoe_geometry.yaml").read_text()
)["/**"]["ros__parameters"]["shoe"]


def _shoe(mirror: bool = False) -> SyntheticShoe:
    return SyntheticShoe.from_geometry(GEOM["contour_x"], GEOM["contour_y"],
                                       GEOM["pressure_rows_x"], GEOM["pressure_cols_y"],
                                       GEOM["pressure_cell_area"], mirror)


def test_contour_bounds_and_area_of_a_rectangle() -> None:
    c = Contour.from_lists([0.0, 0.2, 0.2, 0.0], [-0.05, -0.05, 0.04, 0.04])
    assert c.area == pytest.approx(0.2 * 0.09)
    lo, hi = c.y_bounds(np.array([0.1, 0.3]))
    assert lo[0] == pytest.approx(-0.05) and hi[0] == pytest.approx(0.04)
    assert np.isnan(lo[1]) and np.isnan(hi[1])
    assert c.contains(np.array([0.1, 0.1, 0.25]), np.array([0.0, 0.045, 0.0])).tolist() == [
        True, False, False]


def test_degenerate_contour_is_refused() -> None:
    with pytest.raises(GeometryError, match="no area"):
        Contour.from_lists([0.0, 0.1, 0.2], [0.0, 0.0, 0.0])
    with pytest.raises(GeometryError):
        Contour.from_lists([0.0, 0.1], [0.0, 0.1])


def test_right_shoe_mirrors_the_contour() -> None:
    left = Contour.from_lists(GEOM["contour_x"], GEOM["contour_y"])
    right = Contour.from_lists(GEOM["contour_x"], GEOM["contour_y"], mirror_y=True)
    assert right.area == pytest.approx(left.area)
    lo_l, hi_l = left.y_bounds(np.array([0.1]))
    lo_r, hi_r = right.y_bounds(np.array([0.1]))
    assert hi_r[0] == pytest.approx(-lo_l[0]) and lo_r[0] == pytest.approx(-hi_l[0])


def test_cop_of_point_loads() -> None:
    # two point forces 300 N at (0.05, 0.01) and 100 N at (0.20, -0.02): M = r x F by hand
    heel = Wrench.from_sequence([0, 0, 300, 0.01 * 300, -0.05 * 300, 0])
    fore = Wrench.from_sequence([20, -15, 100, -0.02 * 100, -0.20 * 100, 0])
    r = resultant_forces(heel, fore)
    assert r.cop[0] == pytest.approx((0.05 * 300 + 0.20 * 100) / 400)
    assert r.cop[1] == pytest.approx((0.01 * 300 - 0.02 * 100) / 400)
    assert r.rcof == pytest.approx(25.0 / 400)
    assert centre_of_pressure(Wrench.from_sequence([0, 0, 0, 0, 0, 0]))[0] != 0.0  # NaN


def test_legendre_fit_recovers_an_admissible_shape() -> None:
    c = Contour.from_lists([0.0, 0.1, 0.1, 0.0], [-0.04, -0.04, 0.04, 0.04])
    # shape with a_0 = 1 and zero at both edges: a = (1, a1, a2, a3, -1 - a2, -a1 - a3)
    a = np.array([1.0, 0.2, -0.7, 0.1, -0.3, -0.3])
    assert np.polynomial.legendre.legval(1.0, a) == pytest.approx(0.0, abs=1e-12)
    assert np.polynomial.legendre.legval(-1.0, a) == pytest.approx(0.0, abs=1e-12)
    y = np.array([-0.03, -0.01, 0.01, 0.03])
    u = -1.0 + 2.0 * (y + 0.04) / 0.08
    p = 5e4 * legendre.legval(u, a)
    fit = fit_lateral(c, np.full(4, 0.05), y, p, np.ones(4, bool), ridge=0.0)
    # 4 cells, 4 free parameters: exact; the fitted shape reproduces the cells and the mean
    assert fit.strip_mean_pressure[0] == pytest.approx(5e4, rel=1e-6)
    np.testing.assert_allclose(lateral_factor(fit, np.full(4, 0.05), u) * 5e4, p, rtol=1e-6)
    uu = np.linspace(-1, 1, 2001)
    mean = np.trapezoid(lateral_factor(fit, np.full(uu.size, 0.05), uu), uu) / 2.0
    assert mean == pytest.approx(1.0, abs=1e-6)  # (2.4) with a_0 = 1


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(50.0, 1500.0), st.booleans())
def test_distribution_integrates_to_measured_normal_force(phase: float, fn: float,
                                                          right: bool) -> None:
    shoe = _shoe(right)
    sample, truth = shoe.frame(1.0, stance_pressure(phase), normal_force=fn)
    forces = resultant_forces(Wrench.from_sequence(sample.heel),
                              Wrench.from_sequence(sample.forefoot))
    assert forces.normal_force == pytest.approx(truth["normal_force"], rel=1e-9)
    grid = BeamGrid.over_contour(shoe.contour, 0.0075)
    gx, gy = grid.centres
    m = NormalLoadModel(shoe.contour)
    load = m.estimate(forces, sample.cell_x, sample.cell_y, sample.pressure,
                      np.ones(sample.pressure.size, bool), gx[grid.inside], gy[grid.inside],
                      grid.cell_size**2)
    assert np.all(load.pressure >= 0.0)
    assert float(load.pressure.sum()) * grid.cell_size**2 == pytest.approx(fn, rel=1e-9)


@pytest.mark.parametrize("phase", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_model_cop_follows_the_known_distribution(phase: float) -> None:
    shoe = _shoe()
    sample, truth = shoe.frame(1.0, stance_pressure(phase), normal_force=700.0)
    forces = resultant_forces(Wrench.from_sequence(sample.heel),
                              Wrench.from_sequence(sample.forefoot))
    # F/T COP is exact by construction of the wrenches
    assert forces.cop[0] == pytest.approx(truth["cop_x"], abs=1e-9)
    assert forces.cop[1] == pytest.approx(truth["cop_y"], abs=1e-9)
    grid = BeamGrid.over_contour(shoe.contour, 0.005)
    gx, gy = grid.centres
    m = NormalLoadModel(shoe.contour, NormalLoadConfig())
    load = m.estimate(forces, sample.cell_x, sample.cell_y, sample.pressure,
                      np.ones(sample.pressure.size, bool), gx[grid.inside], gy[grid.inside],
                      grid.cell_size**2)
    # the distribution's own COP (what the beams see) stays within 5 mm of the truth
    assert abs(load.model_cop[0] - truth["cop_x"]) < 0.005
    assert abs(load.model_cop[1] - truth["cop_y"]) < 0.005
