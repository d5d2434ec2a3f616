"""simple_planning_simulator's interface, as vehicle_sim's autoware profile speaks it.

Topic names are those of Autoware's planning simulation (simple_planning_simulator's launch
remaps its input/ and output/ names to them); types from autoware_msgs (autoware_control_msgs,
autoware_vehicle_msgs) and common_interfaces. QoS: reliable, volatile, keep last 1 for the
reports (rclcpp::QoS{1}, as simple_planning_simulator has them); the subscriptions are reliable
and volatile too (deeper, so no command is lost between two executor turns). Frames as
simple_planning_simulator's defaults: the odometry's parent is origin_frame_id (here the node's
frame_id, odom) and its child and the velocity report's frame simulated_frame_id (here
child_frame_id, base_link); Autoware's planning simulation adds a static map -> odom.

The constants are autoware_vehicle_msgs' (GearReport.DRIVE = 2, ControlModeReport.AUTONOMOUS =
1, ...), repeated here so the core needs no message package.
"""
from __future__ import annotations

import threading

# name -> (topic, type)
SUBSCRIPTIONS = {
    'control_cmd': ('/control/command/control_cmd', 'autoware_control_msgs/msg/Control'),
    'gear_cmd': ('/control/command/gear_cmd', 'autoware_vehicle_msgs/msg/GearCommand'),
    'turn_indicators_cmd': ('/control/command/turn_indicators_cmd',
                            'autoware_vehicle_msgs/msg/TurnIndicatorsCommand'),
    'hazard_lights_cmd': ('/control/command/hazard_lights_cmd',
                          'autoware_vehicle_msgs/msg/HazardLightsCommand'),
}
PUBLICATIONS = {
    'steering_status': ('/vehicle/status/steering_status',
                        'autoware_vehicle_msgs/msg/SteeringReport'),
    'velocity_status': ('/vehicle/status/velocity_status',
                        'autoware_vehicle_msgs/msg/VelocityReport'),
    'control_mode': ('/vehicle/status/control_mode', 'autoware_vehicle_msgs/msg/ControlModeReport'),
    'gear_status': ('/vehicle/status/gear_status', 'autoware_vehicle_msgs/msg/GearReport'),
    'turn_indicators_status': ('/vehicle/status/turn_indicators_status',
                               'autoware_vehicle_msgs/msg/TurnIndicatorsReport'),
    'hazard_lights_status': ('/vehicle/status/hazard_lights_status',
                             'autoware_vehicle_msgs/msg/HazardLightsReport'),
    'kinematic_state': ('/localization/kinematic_state', 'nav_msgs/msg/Odometry'),
    'acceleration': ('/localization/acceleration', 'geometry_msgs/msg/AccelWithCovarianceStamped'),
}
PACKAGES = ('autoware_control_msgs', 'autoware_vehicle_msgs')

GEAR_DRIVE = 2                  # GearCommand/GearReport.DRIVE
CONTROL_MODE_AUTONOMOUS = 1     # ControlModeReport.AUTONOMOUS
# simple_planning_simulator's estimate covariances: pose x_stddev, y_stddev (its parameters'
# defaults, written into the xx and yy entries as it does), acceleration 0.001 on the diagonal
POSE_COVARIANCE_XY = 0.0001
ACCELERATION_COVARIANCE = 0.001


class Acknowledgements:
    """The gear, turn-indicator and hazard-light state the vehicle reports back.

    The car always drives forward (no reverse gear in the model), so the gear report starts at
    DRIVE and then echoes the latest gear command, as simple_planning_simulator's gear report
    does; the lights are reported once commanded (their reports have no 'no command' value),
    each the latest command. Written by the executor's callbacks, read by the pacing thread."""

    def __init__(self):
        self._lock = threading.Lock()
        self.gear = GEAR_DRIVE
        self.turn_indicators: int | None = None
        self.hazard_lights: int | None = None

    def set(self, name: str, value: int) -> None:
        with self._lock:
            setattr(self, name, int(value))

    def snapshot(self) -> tuple[int, int | None, int | None]:
        with self._lock:
            return self.gear, self.turn_indicators, self.hazard_lights
