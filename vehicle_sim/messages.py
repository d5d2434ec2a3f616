"""Model output vector -> ROS 2 messages (no node needed; rclpy is only used to serialise).

Each builder is a function of (stamp, model outputs y, inputs u, ...) that fills a message; pass
`msg=` to refill an existing one (what `Codec` does, so per-period work is a few attribute sets).

Conventions (REP 103 = ISO 8855): x forward, y left, z up; angles, yaw rate and lateral
acceleration are positive in a left turn. SI units everywhere.

* odom (nav_msgs/Odometry), frame_id -> child_frame_id (odom -> base_link, base_link at the CG):
  pose: position (x, y, 0) of the CG in the odom frame, orientation = yaw quaternion
  (0, 0, sin(psi/2), cos(psi/2)); twist in the child frame: linear (v cos(beta), v sin(beta), 0),
  angular (0, 0, yaw rate). Covariances all 0: the simulation is exact (noise-free).
* imu (sensor_msgs/Imu), frame child_frame_id, at the CG: orientation from yaw as above,
  angular_velocity (0, 0, yaw rate), linear_acceleration = specific force in the body frame as an
  accelerometer measures it (REP 145): x = a_t - a_r*beta, y = lateral acceleration
  (a_t*beta + a_r, 5.12/5.16), z = +g (9.80665, flat road); a_t tangential, a_r = v(dbeta/dt +
  dpsi/dt). All covariances 0 (noise-free; orientation is provided, so not -1).
* steering/joint_states (sensor_msgs/JointState): names ['steering_wheel', 'road_wheel'];
  position [steering-wheel angle dH, road-wheel steer angle d] (rad), velocity [their rates]
  (rad/s), effort [steering-wheel torque MH (driver torque, N m), aligning torque MS about the
  steering axes (5.21, N m)].
* Float64: yaw_rate (rad/s), sideslip_angle (rad), steering_wheel_torque (N m, the torque the driver
  applies; positive turns the wheel left), steering_wheel_angle (rad), lateral_acceleration (m/s^2).
* applied_inputs (std_msgs/Float64MultiArray): data = [k, u_0 .. u_{NU-1}] (model.U_* order:
  mode (0 angle, 1 torque), steering-wheel angle, steering-wheel torque, speed command, rear steer
  angle, side force, yaw moment).
"""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Wrench
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from . import model
from .session import FLOAT_OUTPUTS

GRAVITY = 9.80665
JOINT_NAMES = ['steering_wheel', 'road_wheel']
_FLOAT_INDEX = {'yaw_rate': model.Y_YAW_RATE, 'sideslip_angle': model.Y_SIDESLIP,
                'steering_wheel_torque': model.Y_SW_TORQUE,
                'steering_wheel_angle': model.Y_SW_ANGLE,
                'lateral_acceleration': model.Y_LAT_ACC}


def stamp(t_ns: int, msg: Time | None = None) -> Time:
    msg = msg or Time()
    msg.sec, msg.nanosec = divmod(int(t_ns), 1_000_000_000)
    return msg


def float64(value: float, msg: Float64 | None = None) -> Float64:
    msg = msg or Float64()
    msg.data = float(value)
    return msg


def _yaw_quaternion(q, yaw: float) -> None:
    q.x = 0.0
    q.y = 0.0
    q.z = math.sin(0.5 * yaw)
    q.w = math.cos(0.5 * yaw)


def odometry(t_ns: int, y, frame_id: str = 'odom', child_frame_id: str = 'base_link',
             msg: Odometry | None = None) -> Odometry:
    msg = msg or Odometry()
    stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    pos = msg.pose.pose.position
    pos.x, pos.y = float(y[model.Y_POS_X]), float(y[model.Y_POS_Y])
    _yaw_quaternion(msg.pose.pose.orientation, float(y[model.Y_YAW]))
    v, beta = float(y[model.Y_SPEED]), float(y[model.Y_SIDESLIP])
    lin = msg.twist.twist.linear
    lin.x, lin.y = v * math.cos(beta), v * math.sin(beta)
    msg.twist.twist.angular.z = float(y[model.Y_YAW_RATE])
    return msg


def imu(t_ns: int, y, frame_id: str = 'base_link', msg: Imu | None = None) -> Imu:
    msg = msg or Imu()
    stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    _yaw_quaternion(msg.orientation, float(y[model.Y_YAW]))
    msg.angular_velocity.z = float(y[model.Y_YAW_RATE])
    a_t, a_y, beta = float(y[model.Y_LON_ACC]), float(y[model.Y_LAT_ACC]), \
        float(y[model.Y_SIDESLIP])
    a_r = a_y - a_t * beta
    acc = msg.linear_acceleration
    acc.x, acc.y, acc.z = a_t - a_r * beta, a_y, GRAVITY
    return msg


def joint_states(t_ns: int, y, msg: JointState | None = None) -> JointState:
    msg = msg or JointState()
    stamp(t_ns, msg.header.stamp)
    msg.name = JOINT_NAMES
    msg.position = [float(y[model.Y_SW_ANGLE]), float(y[model.Y_RW_ANGLE])]
    msg.velocity = [float(y[model.Y_SW_RATE]), float(y[model.Y_RW_RATE])]
    msg.effort = [float(y[model.Y_SW_TORQUE]), float(y[model.Y_ALIGNING_TORQUE])]
    return msg


def applied_inputs(k: int, u, msg: Float64MultiArray | None = None) -> Float64MultiArray:
    if msg is None:
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label='k,u', size=1 + model.NU,
                                              stride=1 + model.NU)]
    msg.data = [float(k)] + [float(v) for v in u]
    return msg


def clock(t_ns: int, msg: Clock | None = None) -> Clock:
    msg = msg or Clock()
    stamp(t_ns, msg.clock)
    return msg


def diagnostics(t_ns: int, name: str, level: int, message: str, values, hardware_id='vehicle_sim'
                ) -> DiagnosticArray:
    status = DiagnosticStatus(level=bytes([level]), name=name, message=message,
                              hardware_id=hardware_id,
                              values=[KeyValue(key=k, value=v) for k, v in values])
    msg = DiagnosticArray(status=[status])
    stamp(t_ns, msg.header.stamp)
    return msg


def command(name: str, value) -> Float64 | Wrench:
    """The input message for a command value (for recording commands given without a message)."""
    if name == 'disturbance':
        msg = Wrench()
        msg.force.y, msg.torque.z = float(value[0]), float(value[1])
        return msg
    return float64(value)


class Codec:
    """What Session needs: builds (reused) output messages and serialises them.

    The returned messages are refilled on the next call: publish or serialise them right away."""

    def __init__(self, frame_id: str | None = None, child_frame_id: str | None = None):
        self.frame_id, self.child_frame_id = frame_id, child_frame_id
        self._floats = [(name, _FLOAT_INDEX[name], Float64()) for name in FLOAT_OUTPUTS]
        self._odom, self._imu, self._joints = Odometry(), Imu(), JointState()
        self._applied = applied_inputs(0, [0.0] * model.NU)
        self._clock = Clock()

    def outputs(self, t_ns: int, y, u, params):
        frame = self.frame_id or params.node.frame_id
        child = self.child_frame_id or params.node.child_frame_id
        out = []
        for name, index, msg in self._floats:
            msg.data = float(y[index])
            out.append((name, msg))
        out.append(('odom', odometry(t_ns, y, frame, child, self._odom)))
        out.append(('imu', imu(t_ns, y, child, self._imu)))
        out.append(('joint_states', joint_states(t_ns, y, self._joints)))
        return out

    def applied_inputs(self, k: int, u):
        return applied_inputs(k, u, self._applied)

    def clock(self, t_ns: int):
        return clock(t_ns, self._clock)

    @staticmethod
    def command(name: str, value):
        return command(name, value)

    @staticmethod
    def diagnostics(t_ns, name, level, message, values):
        return diagnostics(t_ns, name, level, message, values)

    @staticmethod
    def serialize(msg) -> bytes:
        return serialize_message(msg)
