"""A lane-keeping controller for vehicle_sim: steers from the lateral errors to the reference path.

    python lane_keeping_controller.py --ros-args -p mode:=angle -p k_offset:=0.5

Inputs (std_msgs/Float64, from vehicle_sim): lateral_offset e_y (m, + = left of the path),
heading_error e_psi (rad), path_curvature_preview kappa (1/m). Once one message of each has
arrived for a control period it answers with one command, so it runs in vehicle_sim's lockstep
mode (`simulation.sync: lockstep`) as well as in real time:

  mode angle:  steering_wheel_angle_cmd  = -(k_offset e_y + k_heading e_psi) + k_curvature kappa
  mode torque: steering_wheel_torque_cmd = the same law, gains in N m per m, rad and 1/m

The minus signs steer back towards the path: left of it (e_y > 0) or pointing left of it
(e_psi > 0) gives a right (negative) command. docs/testing.md derives the steady offset on a
circle from these gains (the closed form the example's tests check).
"""
from __future__ import annotations

import sys

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64

INPUTS = ('lateral_offset', 'heading_error', 'path_curvature_preview')
COMMAND = {'angle': 'steering_wheel_angle_cmd', 'torque': 'steering_wheel_torque_cmd'}
DEFAULTS = {
    # rad/m, rad/rad, rad m: a closed loop of about 0.35 Hz, damping ~0.7 at 80 km/h
    'angle': {'k_offset': 0.5, 'k_heading': 7.0, 'k_curvature': 0.0},
    # N m/m, N m/rad, N m m: settles in ~5 s at 60 km/h
    'torque': {'k_offset': 3.0, 'k_heading': 100.0, 'k_curvature': 0.0},
}


def steering_law(e_y: float, e_psi: float, kappa: float, k_offset: float, k_heading: float,
                 k_curvature: float) -> float:
    """The command (rad or N m) for the errors; the law both modes use."""
    return -(k_offset * e_y + k_heading * e_psi) + k_curvature * kappa


class LaneKeepingController(Node):
    """Node `lane_keeping_controller`: one command per control period (see the module doc)."""

    def __init__(self, **kwargs):
        super().__init__('lane_keeping_controller', **kwargs)
        mode = self.declare_parameter('mode', 'angle').value
        if mode not in COMMAND:
            raise ValueError(f"parameter 'mode' = {mode!r} is not one of angle, torque")
        self.mode = mode
        self.gains = {name: float(self.declare_parameter(name, value).value)
                      for name, value in DEFAULTS[mode].items()}
        qos = QoSProfile(depth=100)
        self._pub = self.create_publisher(Float64, COMMAND[mode], qos)
        self._period: dict[str, float] = {}
        self.answered = 0
        for name in INPUTS:
            self.create_subscription(Float64, name, self._input(name), qos)

    def _input(self, name: str):
        def callback(msg: Float64) -> None:
            self._period[name] = msg.data
            if len(self._period) == len(INPUTS):      # one of each: this period is complete
                e = self._period
                self._period = {}
                command = steering_law(e['lateral_offset'], e['heading_error'],
                                       e['path_curvature_preview'], **self.gains)
                self.answered += 1
                self._pub.publish(Float64(data=command))
        return callback


def main(args=None) -> None:
    rclpy.init(args=args if args is not None else sys.argv)
    node = LaneKeepingController()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
