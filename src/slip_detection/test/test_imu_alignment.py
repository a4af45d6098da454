import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from slip_detection.core.imu_alignment import (
    IMU_NAMES,
    MountingError,
    mounting_rotation,
    rotate,
    segment_axes,
)


@pytest.mark.parametrize("name", IMU_NAMES)
@pytest.mark.parametrize("side", ["left", "right"])
def test_default_mounting_is_identity(name, side):
    assert np.allclose(mounting_rotation(name, side, segment_axes(name)), np.eye(3))


def test_right_leg_lateral_mounting_flips_y_and_z():
    r = mounting_rotation("shank_distal", "right", ["superior", "posterior", "lateral"])
    assert np.allclose(r, np.diag([1.0, -1.0, -1.0]))
    # a gravity reading along the sensor's x stays along the segment x
    assert np.allclose(r @ [9.81, 0, 0], [9.81, 0, 0])


def test_heel_frame_from_a_sensor_lying_flat():
    # sensor x forward, y left, z up (REP-103 on the shoe) -> heel frame x ant, y inf, z left
    r = mounting_rotation("heel", "left", ["anterior", "left", "superior"])
    # specific force of a shoe at rest points up: +z sensor -> -y heel frame (y is inferior)
    assert np.allclose(r @ [0, 0, 9.81], [0, -9.81, 0])
    # a pitch rate about body-left stays a z rate
    assert np.allclose(r @ [0, 1.0, 0], [0, 0, 1.0])


@pytest.mark.parametrize("axes", [["superior", "superior", "left"],
                                  ["superior", "anterior", "right"],
                                  ["up", "anterior", "left"], ["superior", "anterior"]])
def test_bad_mountings_are_refused_with_a_message(axes):
    with pytest.raises(MountingError):
        mounting_rotation("thigh_proximal", "left", axes)


@given(st.tuples(*[st.floats(-0.2, 0.2)] * 3), st.tuples(*[st.floats(-50, 50)] * 3))
def test_rotation_is_proper_and_fast_path_agrees(rpy, v):
    r = mounting_rotation("thigh_distal", "left", ["anterior", "inferior", "left"], list(rpy))
    assert np.allclose(r.T @ r, np.eye(3))
    assert np.isclose(np.linalg.det(r), 1.0)
    assert np.allclose(rotate(r.tolist(), *v), r @ np.array(v))
