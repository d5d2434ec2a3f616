"""ackermann_cmd (ackermann_msgs/AckermannDriveStamped) in every interface profile.

drive.steering_angle (rad, + = left: the virtual front wheel's steer angle) reaches the road
wheels through the steering actuator of steering.system and drive.speed (m/s) is the speed
law's target (vehicle_sim.interfaces.steering_actuator); both become the model's own commands,
validated, applied at the next step boundary and recorded under their names. steering_angle_
velocity, acceleration and jerk are not applied (the actuator's and the speed law's own
dynamics act; docs/autoware.md). Where ackermann_msgs cannot be imported the node says so in
one line at start-up and runs without the topic.
"""
from __future__ import annotations

from .optional_msgs import MissingMessages, message_classes

TOPIC = 'ackermann_cmd'
TYPE = 'ackermann_msgs/msg/AckermannDriveStamped'


def subscribe(node, qos):
    """The subscription to ackermann_cmd on `node` (a VehicleSimNode), or None (logged) where
    ackermann_msgs is missing."""
    try:
        cls = message_classes([TYPE], TOPIC)[TYPE]
    except MissingMessages as exc:
        node.get_logger().info(f'{exc}; running without {TOPIC}')
        return None

    def on_drive(msg) -> None:
        node.submit_drive(sub.topic_name, msg.drive.steering_angle, msg.drive.speed,
                          angle_field='drive.steering_angle', speed_field='drive.speed')
    sub = node.create_subscription(cls, TOPIC, on_drive, qos)
    return sub
