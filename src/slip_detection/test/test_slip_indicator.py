"""Slip indicator (5.12): finite for every input, exact where it can be computed directly."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from slip_detection.core.config import IndicatorConfig
from slip_detection.core.slip_indicator import slip_condition, slip_indicator

CFG = IndicatorConfig()
anything = st.floats(allow_nan=True, allow_infinity=True)


@given(anything, anything)
def test_indicator_is_always_finite_and_bounded(xdd, thdd):
    s = slip_indicator(xdd, thdd, CFG)
    assert math.isfinite(s)
    assert abs(s) <= CFG.saturation
    assert isinstance(slip_condition(xdd, thdd, CFG), bool)


@given(st.floats(-50, 50), st.floats(-1000, 300))
def test_indicator_matches_the_direct_formula_where_it_fits_a_double(xdd, thdd_deg):
    """S_I = xdd / e^(thdd_deg - gamma_deg), computed directly in degrees."""
    direct = xdd / math.e ** (thdd_deg - (-377.0))
    got = slip_indicator(xdd, math.radians(thdd_deg), CFG)
    if abs(direct) < CFG.saturation:
        assert got == pytest.approx(direct, rel=1e-9, abs=1e-300)
        assert slip_condition(xdd, math.radians(thdd_deg), CFG) == (direct >= 1.57)
    else:
        assert abs(got) == pytest.approx(CFG.saturation)


def test_no_slip_for_non_finite_or_nonpositive_heel_acceleration():
    assert not slip_condition(math.nan, -1e9, CFG)
    assert not slip_condition(0.0, -1e9, CFG)
    assert not slip_condition(-5.0, -1e9, CFG)
    assert slip_condition(5.0, -1e9, CFG)
    assert slip_indicator(math.inf, 0.0, CFG) == 0.0


def test_threshold_sits_at_gamma_for_the_threshold_acceleration():
    """At thetaddot_HH = gamma the indicator equals xddot_s (seed 5.5.3)."""
    assert slip_indicator(1.57, CFG.gamma, CFG) == pytest.approx(1.57)
    assert slip_condition(1.58, CFG.gamma, CFG)
    assert not slip_condition(1.56, CFG.gamma, CFG)
