"""Sensor models: static IMU reads +g up in its own frame; gyro integrates to the angle."""

import math

import numpy as np
import pytest
from gait_sim.core.errors import ConfigError
from gait_sim.core.sensors import (
    DEFAULT_AXES,
    ImuArray,
    ImuNoise,
    ImuSensor,
    ShoeSensorLayout,
    mounting_matrix,
)
from gait_sim.core.trial import DEFAULT_SHOE, Trial, TrialConfig
from hypothesis import given, settings
from hypothesis import strategies as st

G = 9.81


def _imus(side, name, misalign=(0.0, 0.0, 0.0)):
    s = ImuSensor(name=name, side=side, link=1, local=np.zeros(2),
                  frame=mounting_matrix(DEFAULT_AXES[side][name]))
    return ImuArray([s], ImuNoise(), np.random.default_rng(0),
                    {f"{side}/{name}": np.array(misalign)})


@settings(max_examples=40, deadline=None)
@given(st.floats(-1.5, 1.5))
def test_static_thigh_imu_reads_gravity_in_its_frame(theta):
    # by hand: superior axis (sinθ, 0, cosθ), anterior (cosθ, 0, -sinθ), left (0, 1, 0)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        f, w = _imus(side, "thigh_proximal").read(np.array([theta]), np.array([0.0]),
                                                  np.zeros((1, 2)), 0.001, noisy=False)
        assert f[0] == pytest.approx([G * math.cos(theta), -sign * G * math.sin(theta), 0.0],
                                     abs=1e-9)
        assert np.allclose(w, 0.0)


def test_static_heel_imu_and_gyro_axes():
    f, w = _imus("left", "heel").read(np.array([0.0]), np.array([2.0]), np.zeros((1, 2)),
                                      0.001, noisy=False)
    assert f[0] == pytest.approx([0.0, -G, 0.0])      # y points down (inferior)
    assert w[0] == pytest.approx([0.0, 0.0, 2.0])     # z left = clockwise-positive rate
    f, w = _imus("right", "heel").read(np.array([0.0]), np.array([2.0]), np.zeros((1, 2)),
                                       0.001, noisy=False)
    assert f[0] == pytest.approx([0.0, G, 0.0])
    assert w[0] == pytest.approx([0.0, 0.0, -2.0])


def test_misalignment_keeps_magnitude_and_tilts():
    f, _ = _imus("left", "shank_distal", (0.0, 0.0, math.radians(5))).read(
        np.array([0.0]), np.array([0.0]), np.zeros((1, 2)), 0.001, noisy=False)
    assert np.linalg.norm(f[0]) == pytest.approx(G)
    assert abs(f[0][1]) > 0.5  # part of g appears on the y axis


def test_bad_mounting_is_rejected():
    with pytest.raises(ConfigError):
        mounting_matrix(("superior", "superior", "left"))
    with pytest.raises(ConfigError):
        mounting_matrix(("up", "anterior", "left"))


def test_pressure_and_wrench_sum_to_contact_force():
    sole_x = np.array([0.0, 0.02, 0.05, 0.1, 0.2, 0.27])
    layout = ShoeSensorLayout.from_geometry(DEFAULT_SHOE, sole_x)
    fz = np.array([10.0, 100.0, 50.0, 200.0, 300.0, 40.0])
    fx = np.array([-5.0, -20.0, 0.0, 10.0, 30.0, 2.0])
    heel, fore = layout.wrenches(sole_x, np.zeros(6), fx, fz)
    assert heel[2] + fore[2] == pytest.approx(fz.sum())
    assert heel[0] + fore[0] == pytest.approx(fx.sum())
    # moment about the heel sensor origin (0.045, 0, 0.015): My = Σ dz Fx - dx Fz
    m = layout.heel_sensor
    mask = sole_x < 0.12
    expect = np.sum((0 - m[2]) * fx[mask] - (sole_x[mask] - m[0]) * fz[mask])
    assert heel[4] == pytest.approx(expect)
    p = layout.pressure(fz)
    assert p.shape == (32,) and np.all(p >= 0)
    # each row's pressure times its loaded area is the row's force
    rows = np.bincount(layout.row_of_point, weights=fz, minlength=8)
    assert np.allclose(p.reshape(8, 4)[:, 0] * layout.row_area, rows)


def test_gyro_integrates_to_segment_angle_in_walking():
    # ideal gyro on the left shank: ∫ω_z dt reproduces the ground-truth shank pitch
    tr = Trial(TrialConfig(duration=2.0, rate=200.0, noisy=False))
    k = tr.imu_keys.index(("left", "shank_distal"))
    angle, gyro, ts = [], [], []
    for fr in tr.run():
        angle.append(fr.segment_angles["left_shank"])
        gyro.append(fr.imu.gyro[k, 2])
        ts.append(fr.t)
    angle, gyro = np.array(angle), np.array(gyro)
    integ = angle[0] + np.concatenate(([0.0], np.cumsum(0.5 * (gyro[1:] + gyro[:-1]) / 200.0)))
    assert np.max(np.abs(integ - angle)) < math.radians(1.0)
    assert np.ptp(angle) > math.radians(30)  # the shank did swing
