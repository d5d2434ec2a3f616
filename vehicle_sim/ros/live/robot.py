"""The car as ROS visualisation tools expect it: a URDF on `robot_description`, its joints on
`joint_states`, and the odometry transform on /tf.

* robot_description (std_msgs/String, QoS transient local, depth 1, published once): a URDF with
  base_link at the CG (like /odom's child frame), a body box, four wheels, steering joints
  (revolute about z) `front_left_steer_joint`, `front_right_steer_joint`, `rear_left_steer_joint`,
  `rear_right_steer_joint`, and the `steering_wheel_joint` (continuous, about the column, drawn
  in the cabin). Dimensions from the parameters (cg_to_front_axle, cg_to_rear_axle) and the
  drawing constants of geometry.py. robot_state_publisher turns it plus joint_states into /tf.
* joint_states (sensor_msgs/JointState), the topic robot_state_publisher subscribes to: positions
  [d, d, dR, dR, dH] for the joints above in that order (rad): road-wheel angle d on both front
  wheels (single-track model: no Ackermann), rear steer angle dR, steering-wheel angle dH;
  velocities [dd/dt, dd/dt, 0, 0, ddH/dt] (rad/s). (The steering system's own joint states,
  with torques, stay on steering/joint_states, messages.py.)
* /tf (tf2_msgs/TFMessage): frame_id -> child_frame_id (odom -> base_link), the /odom pose, when
  tf2_msgs is importable (every ROS install has it; PyPI does not). The same transform goes to a
  Foxglove client in either case: tf_message_cdr() encodes TFMessage without tf2_msgs.
"""
from __future__ import annotations

import math
import struct

from . import geometry

JOINTS = ('front_left_steer_joint', 'front_right_steer_joint', 'rear_left_steer_joint',
          'rear_right_steer_joint', 'steering_wheel_joint')
TF_TYPE = 'tf2_msgs/msg/TFMessage'
# the steering wheel (drawing): in the cabin, ahead of the CG, column tilted 25 deg from vertical
STEERING_WHEEL_POSITION = (0.6, 0.37, 1.0)
STEERING_WHEEL_RADIUS = 0.19
COLUMN_TILT = math.radians(65.0)     # pitch of the column axis from horizontal


def urdf(lf: float, lr: float, max_road_wheel_angle: float = 0.7) -> str:
    """The URDF text. lf, lr: CG to front and rear axle (m); joint limits +-max_road_wheel_angle."""
    g = geometry
    front, rear, left, right = g.body_outline(lf, lr)
    body_len, body_x = front - rear, 0.5 * (front + rear)
    body_z = 0.5 * g.WHEEL_RADIUS + 0.5 * g.BODY_HEIGHT
    parts = ['<?xml version="1.0"?>', '<robot name="vehicle_sim">',
             '  <material name="body"><color rgba="0.15 0.35 0.75 0.8"/></material>',
             '  <material name="tyre"><color rgba="0.05 0.05 0.05 1"/></material>',
             '  <link name="base_link">',
             f'    <visual><origin xyz="{body_x:.6g} 0 {body_z:.6g}"/>',
             f'      <geometry><box size="{body_len:.6g} {g.BODY_WIDTH:.6g} '
             f'{g.BODY_HEIGHT:.6g}"/></geometry><material name="body"/></visual>',
             '  </link>']
    for name in g.WHEELS:
        x = lf if name.startswith('front') else -lr
        y = 0.5 * g.TRACK if name.endswith('left') else -0.5 * g.TRACK
        parts += [
            f'  <link name="{name}_steer_link"/>',
            f'  <joint name="{name}_steer_joint" type="revolute">',
            f'    <parent link="base_link"/><child link="{name}_steer_link"/>',
            f'    <origin xyz="{x:.6g} {y:.6g} {g.WHEEL_RADIUS:.6g}"/><axis xyz="0 0 1"/>',
            f'    <limit lower="{-max_road_wheel_angle:.6g}" upper="{max_road_wheel_angle:.6g}" '
            'effort="1000" velocity="10"/>',
            '  </joint>',
            f'  <link name="{name}_wheel">',
            f'    <visual><origin rpy="{math.pi / 2:.9f} 0 0"/><geometry><cylinder '
            f'radius="{g.WHEEL_RADIUS:.6g}" length="{g.WHEEL_WIDTH:.6g}"/></geometry>'
            '<material name="tyre"/></visual>',
            '  </link>',
            f'  <joint name="{name}_wheel_joint" type="fixed">',
            f'    <parent link="{name}_steer_link"/><child link="{name}_wheel"/>',
            '  </joint>']
    sx, sy, sz = STEERING_WHEEL_POSITION
    parts += [
        '  <link name="steering_wheel">',
        f'    <visual><geometry><cylinder radius="{STEERING_WHEEL_RADIUS:.6g}" length="0.03"/>'
        '</geometry><material name="tyre"/></visual>',
        '  </link>',
        '  <joint name="steering_wheel_joint" type="continuous">',
        '    <parent link="base_link"/><child link="steering_wheel"/>',
        f'    <origin xyz="{sx:.6g} {sy:.6g} {sz:.6g}" rpy="0 {COLUMN_TILT:.9f} 0"/>'
        '<axis xyz="0 0 1"/>',
        '  </joint>',
        '</robot>', '']
    return '\n'.join(parts)


def joint_positions(road_wheel: float, rear_steer: float, steering_wheel: float) -> list[float]:
    return [road_wheel, road_wheel, rear_steer, rear_steer, steering_wheel]


def _cdr_string(buf: bytearray, text: str) -> None:
    data = text.encode() + b'\0'
    _align(buf, 4)
    buf += struct.pack('<I', len(data)) + data


def _align(buf: bytearray, n: int) -> None:
    """CDR alignment, relative to the payload after the 4-byte encapsulation header."""
    buf += b'\0' * (-(len(buf) - 4) % n)


def tf_message_cdr(stamp_ns: int, frame_id: str, child_frame_id: str, x: float, y: float,
                   yaw: float) -> bytes:
    """tf2_msgs/msg/TFMessage with one TransformStamped (a planar pose), as CDR (little endian),
    byte for byte what rclpy serialises (test_live checks it against an independent decoder)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    buf = bytearray(b'\x00\x01\x00\x00')
    buf += struct.pack('<I', 1)                   # sequence length
    buf += struct.pack('<iI', sec, nanosec)       # header.stamp
    _cdr_string(buf, frame_id)
    _cdr_string(buf, child_frame_id)
    _align(buf, 8)
    buf += struct.pack('<3d', x, y, 0.0)
    buf += struct.pack('<4d', *geometry.yaw_quaternion(yaw))
    return bytes(buf)
