"""ROKAD specifications (seed ch. 6.6-6.7, Table 6.1) and derived safety limits, in SI units."""

from __future__ import annotations

import math

#: Max torque, Table 6.1 (from 0.9 N m/kg x 100 kg, ch. 6.6).
TORQUE_MAX = 90.0
#: Max angular velocity 360 deg/s, Table 6.1.
VELOCITY_MAX = math.radians(360.0)
#: Knee range of motion 0-120 deg (mechanical stoppers, ch. 6.7).
KNEE_MIN = 0.0
KNEE_MAX = math.radians(120.0)
#: Harmonic drive (Cone Drive CBC20) reduction, Table 6.1.
GEAR_RATIO = 80.0
#: Torsional spring stiffness, Table 6.1 [N m/rad].
SPRING_STIFFNESS = 166.0
#: Motor power, Table 6.1 [W].
MOTOR_POWER = 150.0
#: Encoder counts per revolution (Magmotor S23-150, 500 cpr, x4 quadrature decoding).
ENCODER_CPR = 500
#: Protocol version carried in the heartbeats.
PROTOCOL_VERSION = 1
