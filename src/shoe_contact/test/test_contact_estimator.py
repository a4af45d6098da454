"""ContactEstimator pipeline: patches, bad input, image."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml
from shoe_contact.core.errors import GeometryError
from shoe_contact.core.estimator import (
    CELL_OUTSIDE,
    CELL_SLIP,
    CELL_STICK,
    ERROR,
    MODEL_LUGRE,
    MODEL_NONE,
    MODEL_QUASI_STATIC,
    OK,
    WARN,
    ContactEstimator,
    EstimatorConfig,
)
from shoe_contact.core.geometry import Contour
from shoe_contact.core.image import render_patch
from shoe_contact.core.synthetic import SyntheticShoe, stance_pressure

GEOM = yaml.safe_load(
    (Path(__file__).resolve().parents[3] / "config" / "shoe_geometry.yaml").read_text()
)["/**"]["ros__parameters"]["shoe"]
SHOE = SyntheticShoe.from_geometry(GEOM["contour_x"], GEOM["contour_y"],
                                   GEOM["pressure_rows_x"], GEOM["pressure_cols_y"],
                                   GEOM["pressure_cell_area"])


def _est(**kw: object) -> ContactEstimator:
    return ContactEstimator(SHOE.contour, EstimatorConfig(**kw))  # type: ignore[arg-type]


def _assert_no_patch(e) -> None:
    assert e.model == MODEL_NONE and e.rows == 0 and e.cols == 0
    assert e.normal_pressure.size == 0 and e.cell_state.size == 0
    assert e.slip_ratio == 0.0 and not e.whole_patch_slip


@pytest.mark.parametrize("model,code", [("quasi_static", MODEL_QUASI_STATIC),
                                        ("lugre", MODEL_LUGRE)])
def test_patch_fields(model: str, code: int) -> None:
    est = _est(model=model, available_mu=0.5)
    for k, ph in enumerate((0.3, 0.35, 0.4)):
        s, truth = SHOE.frame(1.0 + 0.01 * k, stance_pressure(ph), shear=(60.0, 5.0),
                              normal_force=650.0)
        e = est.process(s)
    assert e.model == code and e.in_contact
    n = e.rows * e.cols
    for arr in (e.normal_pressure, e.friction_x, e.friction_y, e.deformation_x,
                e.deformation_y, e.cell_state):
        assert arr.shape == (n,)
    assert e.normal_force == pytest.approx(650.0)
    assert e.cop[0] == pytest.approx(truth["cop_x"], abs=1e-6)
    assert e.rcof == pytest.approx(np.hypot(60, 5) / 650)
    loaded = e.cell_state != CELL_OUTSIDE
    assert float(e.normal_pressure.sum()) * e.cell_size**2 == pytest.approx(650.0, rel=1e-6)
    assert np.all(e.normal_pressure[~loaded] == 0.0)
    assert set(np.unique(e.cell_state)) <= {CELL_OUTSIDE, CELL_STICK, CELL_SLIP}
    if model == "quasi_static":
        fx = float(e.friction_x.sum()) * e.cell_size**2
        assert fx == pytest.approx(60.0, rel=1e-3)
    assert est.health.level == OK


def test_swing_gives_no_patch() -> None:
    est = _est()
    s, _ = SHOE.frame(1.0, stance_pressure(0.5), normal_force=5.0)
    e = est.process(s)
    _assert_no_patch(e)
    assert not e.in_contact and np.isnan(e.rcof)
    assert "swing" in est.health.message


def test_saturated_cell_is_excluded_with_a_warning() -> None:
    est = _est()
    s, _ = SHOE.frame(1.0, stance_pressure(0.5), normal_force=700.0)
    p = s.pressure.copy()
    p[5] = 5e6
    e = est.process(dataclasses.replace(s, pressure=p))
    assert e.model == MODEL_QUASI_STATIC
    assert est.health.level == WARN and 5 in est.health.saturated_cells


def test_dead_cell_is_detected_after_some_frames() -> None:
    est = _est(dead_cell_frames=3)
    dead = int(np.argmax(SHOE.frame(1.0, stance_pressure(0.5), normal_force=700.0)[0].pressure))
    for k in range(4):
        s, _ = SHOE.frame(1.0 + 0.01 * k, stance_pressure(0.5), normal_force=700.0)
        p = s.pressure.copy()
        p[dead] = 0.0
        e = est.process(dataclasses.replace(s, pressure=p))
    assert dead in est.health.dead_cells and est.health.level == WARN
    assert e.model == MODEL_QUASI_STATIC


def test_mostly_broken_array_gives_no_patch() -> None:
    est = _est()
    s, _ = SHOE.frame(1.0, stance_pressure(0.5), normal_force=700.0)
    p = s.pressure.copy()
    p[:20] = np.nan
    e = est.process(dataclasses.replace(s, pressure=p))
    _assert_no_patch(e)
    assert est.health.level == ERROR


def test_non_finite_wrench_and_bad_lengths_and_stamps() -> None:
    est = _est()
    s, _ = SHOE.frame(1.0, stance_pressure(0.5), normal_force=700.0)
    bad = dataclasses.replace(s, heel=(0.0, 0.0, float("nan"), 0.0, 0.0, 0.0))
    _assert_no_patch(est.process(bad))
    assert est.health.level == ERROR and "wrench" in est.health.message
    short = dataclasses.replace(s, stamp=2.0, cell_x=s.cell_x[:-1])
    _assert_no_patch(est.process(short))
    assert est.process(dataclasses.replace(s, stamp=3.0)).model == MODEL_QUASI_STATIC
    _assert_no_patch(est.process(dataclasses.replace(s, stamp=3.0)))  # duplicate
    assert "stamp" in est.health.message


def test_contour_without_area_is_refused() -> None:
    with pytest.raises(GeometryError):
        ContactEstimator(Contour.from_lists([0.0, 0.1, 0.2], [0.0, 0.0, 0.0]))


def test_config_validation() -> None:
    assert EstimatorConfig(model="magic").validate() is not None
    assert EstimatorConfig(available_mu=-1.0).validate() is not None
    assert EstimatorConfig().validate() is None


def test_slippery_floor_slips_front_edge_first_and_whole_patch_at_mu() -> None:
    # heel strike on soap (μ = 0.1): load on the heel, the front edge carries little
    est = _est(available_mu=0.1, cell_size=0.006)
    field = stance_pressure(0.12)
    ratios = np.linspace(0.2, 1.05, 18)
    slip_first = None
    whole_at = None
    for k, r in enumerate(ratios):
        s, _ = SHOE.frame(1.0 + 0.01 * k, field, shear=(0.1 * r * 700.0, 0.0),
                          normal_force=700.0)
        e = est.process(s)
        slipping = e.cell_state == CELL_SLIP
        loaded = e.cell_state != CELL_OUTSIDE
        if slip_first is None and slipping.any():
            slip_first = e.normal_pressure[slipping].mean() / e.normal_pressure[loaded].mean()
        if whole_at is None and e.whole_patch_slip:
            whole_at = e.rcof
    assert slip_first is not None and slip_first < 0.5
    assert whole_at is not None and 0.08 <= whole_at <= 0.106


def test_image_orientation_and_size() -> None:
    state = np.zeros(6, dtype=np.uint8)
    state[5] = CELL_SLIP  # cell (row 2, col 1): toe end, left side
    img = render_patch(3, 2, np.arange(6.0), state, scale=2, gap=2)
    assert img.shape == (6, 2 * 2 + 2 + 2 * 2, 3) and img.dtype == np.uint8
    right_panel = img[:, 6:]
    assert tuple(right_panel[0, 0]) == (220, 50, 47)  # top-left of the map = toe, left


@pytest.mark.parametrize("scheme", ["split", "verlet"])
def test_lugre_mode_follows_the_measured_shear(scheme: str) -> None:
    # the network's total friction tracks the sensors' tangential force while the load
    # moves from heel to toe (normal loads change every frame: bristles must stay bounded)
    est = _est(model="lugre", available_mu=0.5, lugre_scheme=scheme)
    got, want = [], []
    for k in range(30):
        shear = 60.0 + 2.0 * k
        s, _ = SHOE.frame(1.0 + 0.01 * k, stance_pressure(0.3 + 0.01 * k),
                          shear=(shear, 5.0), normal_force=650.0)
        e = est.process(s)
        got.append(float(e.friction_x.sum()) * e.cell_size**2)
        want.append(shear)
    assert np.all(np.isfinite(got))
    assert np.allclose(got[5:], want[5:], rtol=0.06)
    assert est.health.level == OK
