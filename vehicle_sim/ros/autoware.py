"""interface.profile autoware: simple_planning_simulator's interface beside the node's own.

Topics, types, QoS and frames: vehicle_sim.interfaces.autoware and docs/autoware.md.

* /control/command/control_cmd (autoware_control_msgs/Control): lateral.steering_tire_angle
  through the steering actuator of steering.system (vehicle_sim.interfaces.steering_actuator)
  and longitudinal.velocity as the speed law's target, submitted as the model's own commands
  (road_wheel_angle_cmd or steering_wheel_angle_cmd, and speed_cmd): validated, applied at the
  next step boundary and recorded under those names like any other command, so a bag of an
  Autoware run replays and re-simulates as any other (vehicle_sim_bag check).
* gear, turn-indicator and hazard-light commands: acknowledged in their reports.
* at every publish boundary (simulation time stamps, like every output): steering_status (the
  model's road-wheel angle), velocity_status, control_mode (AUTONOMOUS), gear_status, the light
  reports once commanded, /localization/kinematic_state (nav_msgs/Odometry, as the node's odom)
  and /localization/acceleration. Each is built and published only while subscribed.
"""
from __future__ import annotations

from rclpy.qos import QoSProfile

from . import messages
from .. import model
from .optional_msgs import message_classes
from ..interfaces import autoware
from ..interfaces.autoware import PUBLICATIONS, SUBSCRIPTIONS

# rclcpp::QoS{1}: keep last 1, reliable, volatile (simple_planning_simulator's publishers)
REPORT_QOS = QoSProfile(depth=1)
PREFIX = 'autoware/'        # the reports' names among the node's output publishers


class AutowareInterface:
    """Subscriptions and reports of the autoware profile on `node` (a VehicleSimNode): raises
    optional_msgs.MissingMessages when autoware_control_msgs or autoware_vehicle_msgs cannot
    be imported (the node then refuses to start, exit 2)."""

    def __init__(self, node, command_qos):
        types = [t for _, t in SUBSCRIPTIONS.values()] + [t for _, t in PUBLICATIONS.values()]
        classes = message_classes(types, 'interface.profile autoware')
        self.node, self.session = node, node.session
        self.ack = autoware.Acknowledgements()
        self._outputs = node._outputs
        self._msgs = {}
        for name, (topic, type_name) in PUBLICATIONS.items():
            self._outputs.add(PREFIX + name, classes[type_name], topic, REPORT_QOS)
            self._msgs[name] = classes[type_name]()
        self._msgs['control_mode'].mode = autoware.CONTROL_MODE_AUTONOMOUS
        self._msgs['acceleration'].accel.covariance[0::7] = [autoware.ACCELERATION_COVARIANCE] * 6
        self.subscriptions = [
            node.create_subscription(classes[SUBSCRIPTIONS['control_cmd'][1]],
                                     SUBSCRIPTIONS['control_cmd'][0], self._on_control,
                                     command_qos)]
        for name, attr in (('gear_cmd', 'gear'), ('turn_indicators_cmd', 'turn_indicators'),
                           ('hazard_lights_cmd', 'hazard_lights')):
            topic, type_name = SUBSCRIPTIONS[name]
            self.subscriptions.append(node.create_subscription(
                classes[type_name], topic,
                lambda msg, attr=attr: self.ack.set(attr, msg.command), command_qos))
        self.session.add_frame_listener(lambda k, stamp_ns, y, u: self.on_frame(stamp_ns, y))

    def _on_control(self, msg) -> None:
        self.node.submit_drive(
            SUBSCRIPTIONS['control_cmd'][0], msg.lateral.steering_tire_angle,
            msg.longitudinal.velocity, angle_field='lateral.steering_tire_angle',
            speed_field='longitudinal.velocity')

    # ----- pacing thread -----
    def on_frame(self, stamp_ns: int, y) -> None:
        subscribed, publish, m = self._outputs.subscribed, self._outputs.publish, self._msgs
        node_params = self.session.params.node
        gear, turn, hazard = self.ack.snapshot()

        def wanted(name):
            return subscribed.get(PREFIX + name, False)
        if wanted('steering_status'):
            msg = m['steering_status']
            messages.stamp(stamp_ns, msg.stamp)
            msg.steering_tire_angle = float(y[model.Y_RW_ANGLE])
            publish(PREFIX + 'steering_status', msg)
        if wanted('velocity_status'):
            msg = m['velocity_status']
            messages.stamp(stamp_ns, msg.header.stamp)
            msg.header.frame_id = node_params.child_frame_id
            msg.longitudinal_velocity, msg.lateral_velocity = messages.body_velocity(y)
            msg.heading_rate = float(y[model.Y_YAW_RATE])
            publish(PREFIX + 'velocity_status', msg)
        for name, value in (('control_mode', autoware.CONTROL_MODE_AUTONOMOUS),
                            ('gear_status', gear), ('turn_indicators_status', turn),
                            ('hazard_lights_status', hazard)):
            if value is None or not wanted(name):
                continue
            msg = m[name]
            messages.stamp(stamp_ns, msg.stamp)
            if name == 'control_mode':
                msg.mode = value
            else:
                msg.report = value
            publish(PREFIX + name, msg)
        if wanted('kinematic_state'):
            msg = messages.odometry(stamp_ns, y, node_params.frame_id, node_params.child_frame_id,
                                    m['kinematic_state'])
            msg.pose.covariance[0] = msg.pose.covariance[7] = autoware.POSE_COVARIANCE_XY
            publish(PREFIX + 'kinematic_state', msg)
        if wanted('acceleration'):
            msg = m['acceleration']
            messages.stamp(stamp_ns, msg.header.stamp)
            msg.header.frame_id = node_params.child_frame_id
            acc = msg.accel.accel.linear
            acc.x, acc.y = messages.body_acceleration(y)
            publish(PREFIX + 'acceleration', msg)
