"""Hands-on driver: the driver's arms as a spring-damper holding a target steering-wheel angle.

    M_driver = M_cmd + k_d (dH_target - dH) - d_d dH/dt                 
    (JH + J_d) d2H/dt2 = M_driver - MT - dH_col dH/dt - F_column          (model/dynamics.py, 5.23)

M_cmd is the steering_wheel_torque_cmd (the driver's own extra effort, 0 = just holding); J_d,
k_d, d_d are the arm inertia, stiffness and damping (steering.driver_arm_*), and the arm inertia
simply adds to the steering wheel's (pack() folds it into 1/JH). It acts in torque mode only
(a steering_wheel_angle_cmd is a steering robot that overrides the driver), at the simple and
complex levels (the analytic level has no steering-wheel dynamics).

Steady state against an overlay torque (derivation in docs/steering_interfaces.md and
test/test_steering_interfaces.py): dH = M_overlay,wheel / (k_d + k_steer), k_steer the
steering's static stiffness seen at the wheel.
"""
from __future__ import annotations

import numba

from ..lane_math import LANE_JIT as _LANE


@numba.njit(**_LANE)
def hands_on_torque(command, angle, rate, stiffness, damping, target):
    """M_driver above: the commanded torque plus the arms' spring and damper torque."""
    return command + stiffness * (target - angle) - damping * rate
