"""The steering actuator that turns a commanded tyre angle into road-wheel angle.

Autoware's Control.lateral.steering_tire_angle and ackermann_msgs' drive.steering_angle command
the steer angle of a virtual front wheel (rad, + = left, ISO 8855): the road-wheel angle delta
of the single-track model (5.1). A real car reaches it through its steering system, so which
model command realises it depends on steering.system:

* steer_by_wire: the rack position loop (vehicle_sim.steering.steer_by_wire) takes it as its
  road-wheel angle reference, road_wheel_angle_cmd = delta_cmd. Its bandwidth, damping ratio,
  force limit, reference rate limit and dead time (steering.rack_actuator_*) are the actuator's
  dynamics; in steady state the road-wheel angle is the command exactly (the loop feeds the
  tie-rod load forward), and the car steers as with rigid steering (CaF,eff = CaF).
* mechanical (with or without EPS assist): an angle controller on the steering column, as a
  steering robot is, holds the steering-wheel angle dH = iS delta_cmd (5.19: the rack turns the
  road wheels 1/iS rad per rad of the wheel), i.e. the model's angle mode. The road wheels then
  fall short of the command by the steering compliance under the aligning torque,
      delta = dH / iS - MS / CS,  MS = r FYF            (5.21, 5.24-5.27)
  which is the real steering system a lateral controller meets: its steering report shows
  the shortfall and its integral action (or the controller's steer offset) has to take it up.

The requested steering rate (Control's steering_tire_rotation_rate, AckermannDrive's
steering_angle_velocity) is not applied: the actuator's own limit (rack_actuator_max_rate, or
the steering robot's interpolation, angle_command_interpolation) sets the rate, as
simple_planning_simulator's steer models ignore it too.
"""
from __future__ import annotations

from typing import Any

# the model commands a tyre-angle command can become (keys of topics.COMMAND_TOPICS)
ROAD_WHEEL_ANGLE = 'road_wheel_angle_cmd'
STEERING_WHEEL_ANGLE = 'steering_wheel_angle_cmd'
SPEED = 'speed_cmd'


def actuator(params: Any) -> str:
    """The model command that realises a tyre angle for this car (see the module doc)."""
    return ROAD_WHEEL_ANGLE if params.steering.system == 'steer_by_wire' else \
        STEERING_WHEEL_ANGLE


def steering_command(params: Any, tyre_angle: float) -> tuple[str, float]:
    """(command name, value) that steers the road wheels to tyre_angle (rad)."""
    name = actuator(params)
    return name, (tyre_angle if name == ROAD_WHEEL_ANGLE else params.steering.ratio * tyre_angle)


def drive_commands(params: Any, tyre_angle: float, speed: float) -> list[tuple[str, float]]:
    """The model commands of one drive message: the steering command of tyre_angle and the speed
    law's target speed (5.11). Each is then validated as any command (Session.check_command: a
    NaN, or a negative speed, i.e. reverse, which the model has not, is refused)."""
    return [steering_command(params, tyre_angle), (SPEED, speed)]
