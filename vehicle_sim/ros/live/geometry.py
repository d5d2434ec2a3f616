"""Where the car's body and wheels are, in the odometry frame (no ROS; SI units, ISO 8855 axes:
x forward, y left, z up, yaw positive counter-clockwise seen from above).

The car is the single-track model drawn with two wheels per axle: both front wheels at the
road-wheel steer angle d (no Ackermann geometry: the model has one front wheel), both rear wheels
at the rear steer angle dR. base_link is at the centre of gravity (messages.py), so the front axle
is cg_to_front_axle ahead of it and the rear axle cg_to_rear_axle behind.

The dimensions below only draw the car: they do not enter the physics.
"""
from __future__ import annotations

import math
from typing import NamedTuple

TRACK = 1.6               # m, distance between the left and right wheel centres (drawing only)
BODY_WIDTH = 1.8          # m
BODY_HEIGHT = 1.4         # m
FRONT_OVERHANG = 0.9      # m, body ahead of the front axle
REAR_OVERHANG = 1.0       # m, body behind the rear axle
WHEEL_RADIUS = 0.32       # m
WHEEL_WIDTH = 0.22        # m
WHEELS = ('front_left', 'front_right', 'rear_left', 'rear_right')


class Pose2D(NamedTuple):
    x: float      # m
    y: float      # m
    yaw: float    # rad


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by yaw about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def wheel_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a cylinder (axis along z) turned to a wheel (axis along y) steered by yaw:
    q = q_z(yaw) * q_x(pi/2), so its ZYX Euler angles are (yaw, 0, pi/2)."""
    c, s = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    r = math.sqrt(0.5)                       # cos(pi/4) = sin(pi/4)
    # (w1 + k z1)(w2 + i x2) with w1 = c, z1 = s, w2 = x2 = r
    return c * r, s * r, s * r, c * r


def body_outline(lf: float, lr: float) -> tuple[float, float, float, float]:
    """(front x, rear x, left y, right y) of the body in base_link."""
    return lf + FRONT_OVERHANG, -(lr + REAR_OVERHANG), 0.5 * BODY_WIDTH, -0.5 * BODY_WIDTH


def wheel_poses(pose: Pose2D, lf: float, lr: float, front_steer: float,
                rear_steer: float) -> dict[str, Pose2D]:
    """Each wheel's centre and heading in the odometry frame."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    out = {}
    for name in WHEELS:
        bx = lf if name.startswith('front') else -lr
        by = 0.5 * TRACK if name.endswith('left') else -0.5 * TRACK
        steer = front_steer if name.startswith('front') else rear_steer
        out[name] = Pose2D(pose.x + c * bx - s * by, pose.y + s * bx + c * by, pose.yaw + steer)
    return out
