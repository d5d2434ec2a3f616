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
* torsion_bar_torque, motor_torque, rack_force, steering_wheel_rate (sensor_msgs/JointState,
  topics.JOINT_TOPICS; docs/steering_interfaces.md): one joint each, stamped with simulation
  time: torsion_bar (twist rad, twist rate rad/s, torsion-bar torque N m), eps_motor (motor
  angle rad, rate rad/s, applied motor torque N m), rack (travel m, velocity m/s, tie-rod force
  N), steering_wheel (angle rad, rate rad/s, driver torque N m).
* Float64 (SI units, topics.SIGNAL_TOPICS): steering/torsion_bar_torque, steering/assist_torque
  (N m), steering/road_wheel_angle (rad), steering/road_wheel_rate (rad/s),
  tyres/lateral_force_front, tyres/lateral_force_rear (N, axle), tyres/slip_angle_front,
  tyres/slip_angle_rear (rad).
* status (std_msgs/UInt32): the model.STATUS_* bits (1 above critical speed, 2 diverged, 4 beyond
  linear range, 8 low-speed blend, 16 unstable in free control).
* applied_inputs (std_msgs/Float64MultiArray): data = [k, u_0 .. u_{NU-1}] (model.U_* order:
  mode (0 angle, 1 torque), steering-wheel angle, steering-wheel torque, speed command, rear steer
  angle, side force, yaw moment, EPS motor torque, road-wheel angle and feedback torque
  commands).
"""
from __future__ import annotations

import math
import struct

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Wrench
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, UInt32

from .. import model
from ..constants import G
from ..topics import FLOAT_OUTPUTS, JOINT_TOPICS, SIGNAL_TOPICS

GRAVITY = G       # the IMU at rest reads standard gravity upwards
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
    lin = msg.twist.twist.linear
    lin.x, lin.y = body_velocity(y)
    msg.twist.twist.angular.z = float(y[model.Y_YAW_RATE])
    return msg


def body_velocity(y) -> tuple[float, float]:
    """The CG's velocity in the vehicle frame (x forward, y left), m/s: v (cos beta, sin beta)."""
    v, beta = float(y[model.Y_SPEED]), float(y[model.Y_SIDESLIP])
    return v * math.cos(beta), v * math.sin(beta)


def imu(t_ns: int, y, frame_id: str = 'base_link', msg: Imu | None = None) -> Imu:
    msg = msg or Imu()
    stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    _yaw_quaternion(msg.orientation, float(y[model.Y_YAW]))
    msg.angular_velocity.z = float(y[model.Y_YAW_RATE])
    acc = msg.linear_acceleration
    (acc.x, acc.y), acc.z = body_acceleration(y), GRAVITY
    return msg


def body_acceleration(y) -> tuple[float, float]:
    """The CG's acceleration in the vehicle frame (x forward, y left), m/s^2, from the path
    tangential a_t and the lateral output a_y (along the body y axis), to first order in the
    sideslip beta as the model's lateral acceleration is."""
    a_t, a_y, beta = float(y[model.Y_LON_ACC]), float(y[model.Y_LAT_ACC]), \
        float(y[model.Y_SIDESLIP])
    a_r = a_y - a_t * beta
    return a_t - a_r * beta, a_y


def joint_states(t_ns: int, y, msg: JointState | None = None) -> JointState:
    msg = msg or JointState()
    stamp(t_ns, msg.header.stamp)
    msg.name = JOINT_NAMES
    msg.position = [float(y[model.Y_SW_ANGLE]), float(y[model.Y_RW_ANGLE])]
    msg.velocity = [float(y[model.Y_SW_RATE]), float(y[model.Y_RW_RATE])]
    msg.effort = [float(y[model.Y_SW_TORQUE]), float(y[model.Y_ALIGNING_TORQUE])]
    return msg


# joint name -> the output indices of its position, velocity, effort
JOINT_INDEX = {name: tuple(model.OUTPUT_NAMES.index(n) for n in fields)
               for name, (_, fields) in JOINT_TOPICS.items()}


def joint(t_ns: int, y, name: str, msg: JointState | None = None) -> JointState:
    """One of the EPS controller's JointState outputs (topics.JOINT_TOPICS)."""
    msg = msg or JointState()
    stamp(t_ns, msg.header.stamp)
    msg.name = [name]
    i_pos, i_vel, i_eff = JOINT_INDEX[name]
    msg.position, msg.velocity, msg.effort = [float(y[i_pos])], [float(y[i_vel])], \
        [float(y[i_eff])]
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
        self._signals = [(name, model.OUTPUT_NAMES.index(name), Float64())
                         for name in SIGNAL_TOPICS]
        self._status = UInt32()
        self._odom, self._imu, self._joints = Odometry(), Imu(), JointState()
        self._joint_msgs = [(name, JointState()) for name in JOINT_TOPICS]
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
        for name, msg in self._joint_msgs:
            out.append((name, joint(t_ns, y, name, msg)))
        for name, index, msg in self._signals:
            msg.data = float(y[index])
            out.append((name, msg))
        self._status.data = int(y[model.Y_STATUS])
        out.append(('status', self._status))
        return out

    def applied_inputs(self, k: int, u):
        return applied_inputs(k, u, self._applied)

    def clock(self, t_ns: int):
        return clock(t_ns, self._clock)

    @staticmethod
    def command(name: str, value):
        return command(name, value)

    def scalar(self, value: float):
        """A std_msgs/Float64 output (the reference-path errors)."""
        return float64(value)

    @staticmethod
    def diagnostics(t_ns, name, level, message, values):
        return diagnostics(t_ns, name, level, message, values)

    @staticmethod
    def serialize(msg) -> bytes:
        return serialize_message(msg)


# ----- fast path: CDR templates patched in place -----
_D = struct.Struct('<d')
_U32 = struct.Struct('<I')
_UINT32_CDR = b'\x00\x01\x00\x00'     # CDR little-endian encapsulation header
_STAMP = struct.Struct('<iI')


def _sentinels(n: int) -> list[float]:
    """n distinct finite doubles whose 8-byte patterns do not occur by chance."""
    return [_D.unpack(bytes([0x5A, 0xA5, 0x3C, 0xC3, i, 0x99, 0x55, 0x41]))[0] for i in range(n)]


_PRIMITIVE_SIZES = {'boolean': 1, 'octet': 1, 'byte': 1, 'char': 1, 'uint8': 1, 'int8': 1,
                    'int16': 2, 'uint16': 2, 'int32': 4, 'uint32': 4, 'float': 4,
                    'int64': 8, 'uint64': 8, 'double': 8}


def _cdr_extent(value, pos: int, used: bytearray, type_name: str | None = None) -> int:
    """Walk value's little-endian CDR (XCDR1) layout from byte pos (alignment counted from the
    payload start at 4), marking the bytes its fields occupy in `used`; returns the end."""
    def mark(start, n):
        used[start:start + n] = b'\x01' * n
        return start + n

    def align(p, n):
        return p + (-(p - 4) % n)

    def one(v, t, p):
        if t in _PRIMITIVE_SIZES:
            n = _PRIMITIVE_SIZES[t]
            return mark(align(p, n), n)
        if t.startswith('string'):
            p = mark(align(p, 4), 4)
            return mark(p, len(v.encode()) + 1)
        if t.startswith('sequence<'):
            inner = t[len('sequence<'):t.rindex('>')].split(',')[0]
            p = mark(align(p, 4), 4)
            for item in v:
                p = one(item, inner, p)
            return p
        if t.endswith(']'):
            inner = t[:t.index('[')]
            for item in v:
                p = one(item, inner, p)
            return p
        return _cdr_extent(v, p, used)

    for field, t in value.get_fields_and_field_types().items():
        pos = one(getattr(value, field), t, pos)
    return pos


class _Template:
    """A message serialised once with sentinel values; encode() patches the varying fields.

    The offsets are found by searching the real serialiser's output for the sentinels, so the
    layout (alignment, string lengths) is exactly rclpy's."""

    def __init__(self, msg, sentinels, stamp_obj=None):
        """msg holds the distinct `sentinels` where its varying doubles go (in encode order);
        stamp_obj, if given, is its builtin_interfaces/Time to patch."""
        if stamp_obj is not None:
            stamp_obj.sec, stamp_obj.nanosec = 0x3A5AA5C3, 0x0C3AA55A
        data = serialize_message(msg)
        self.offsets = [self._find(data, _D.pack(v)) for v in sentinels]
        self.stamp_offset = None if stamp_obj is None else \
            self._find(data, _STAMP.pack(0x3A5AA5C3, 0x0C3AA55A))
        self.buf = bytearray(data)
        for off in self.offsets:
            _D.pack_into(self.buf, off, 0.0)
        if self.stamp_offset is not None:
            _STAMP.pack_into(self.buf, self.stamp_offset, 0, 0)
        # the serialiser leaves alignment padding uninitialised: zero it, or the bytes (and so
        # the bags) of identical runs differ from process to process
        used = bytearray(len(self.buf))
        if _cdr_extent(msg, 4, used) != len(self.buf):
            raise RuntimeError('CDR template: the layout walk disagrees with the serialiser')
        for i in range(4, len(self.buf)):
            if not used[i]:
                self.buf[i] = 0

    @classmethod
    def of_fields(cls, msg, doubles, stamp_obj=None) -> '_Template':
        """The template of msg whose varying doubles are the (object, attribute) pairs given."""
        sentinels = _sentinels(len(doubles))
        for (obj, attr), value in zip(doubles, sentinels):
            setattr(obj, attr, value)
        return cls(msg, sentinels, stamp_obj)

    @staticmethod
    def _find(data: bytes, pattern: bytes) -> int:
        off = data.find(pattern)
        if off < 0 or data.find(pattern, off + 1) >= 0:
            raise RuntimeError('CDR template: sentinel not found exactly once')
        return off

    def encode(self, values, t_ns: int | None = None) -> bytes:
        buf, pack = self.buf, _D.pack_into
        for off, v in zip(self.offsets, values):
            pack(buf, off, v)
        if t_ns is not None:
            _STAMP.pack_into(buf, self.stamp_offset, *divmod(int(t_ns), 1_000_000_000))
        return bytes(buf)


class CdrCodec(Codec):
    """Like Codec, but outputs are CDR bytes (publishable as is, recordable without serialising):
    a few struct.pack_into calls per message instead of building and converting message objects.
    Decoded, they equal what Codec builds (test_node checks it)."""

    def __init__(self, frame_id: str | None = None, child_frame_id: str | None = None):
        super().__init__(frame_id, child_frame_id)
        # ((frame, child), odometry, imu): the templates of the frames last published
        self._frames: tuple[tuple[str, str], _Template, _Template] | None = None
        f = Float64()
        self._float = _Template.of_fields(f, [(f, 'data')])
        # sequences: set to lists of sentinels and located in the serialised bytes
        j = JointState(name=JOINT_NAMES)
        sent = _sentinels(6)
        j.position, j.velocity, j.effort = sent[0:2], sent[2:4], sent[4:6]
        self._joints_t = _Template(j, sent, j.header.stamp)
        self._joint_t = []
        for name in JOINT_TOPICS:
            j = JointState(name=[name])
            sent = _sentinels(3)
            j.position, j.velocity, j.effort = sent[0:1], sent[1:2], sent[2:3]
            self._joint_t.append((name, JOINT_INDEX[name], _Template(j, sent, j.header.stamp)))
        a = applied_inputs(0, [0.0] * model.NU)
        a.data = _sentinels(1 + model.NU)
        self._applied_t = _Template(a, list(a.data))
        c = Clock()
        self._clock_t = _Template(c, [], c.clock)
        self._signal_index = [(name, model.OUTPUT_NAMES.index(name)) for name in SIGNAL_TOPICS]

    def _frame_templates(self, frame: str, child: str
                         ) -> tuple[tuple[str, str], _Template, _Template]:
        o = Odometry()
        o.header.frame_id, o.child_frame_id = frame, child
        pose, tw = o.pose.pose, o.twist.twist
        odom = _Template.of_fields(o, [(pose.position, 'x'), (pose.position, 'y'),
                                       (pose.orientation, 'z'), (pose.orientation, 'w'),
                                       (tw.linear, 'x'), (tw.linear, 'y'), (tw.angular, 'z')],
                                   o.header.stamp)
        i = Imu()
        i.header.frame_id = child
        i.linear_acceleration.z = GRAVITY
        imu_t = _Template.of_fields(i, [(i.orientation, 'z'), (i.orientation, 'w'),
                                        (i.angular_velocity, 'z'), (i.linear_acceleration, 'x'),
                                        (i.linear_acceleration, 'y')], i.header.stamp)
        return (frame, child), odom, imu_t

    def outputs(self, t_ns: int, y, u, params):
        frame = self.frame_id or params.node.frame_id
        child = self.child_frame_id or params.node.child_frame_id
        if self._frames is None or self._frames[0] != (frame, child):
            self._frames = self._frame_templates(frame, child)
        _, odom_t, imu_t = self._frames
        yl = y.tolist()
        fl = self._float.encode
        yaw, v, beta, r = (yl[model.Y_YAW], yl[model.Y_SPEED], yl[model.Y_SIDESLIP],
                           yl[model.Y_YAW_RATE])
        qz, qw = math.sin(0.5 * yaw), math.cos(0.5 * yaw)
        a_t, a_y = yl[model.Y_LON_ACC], yl[model.Y_LAT_ACC]
        a_r = a_y - a_t * beta
        return [
            ('yaw_rate', fl((r,))),
            ('sideslip_angle', fl((beta,))),
            ('steering_wheel_torque', fl((yl[model.Y_SW_TORQUE],))),
            ('steering_wheel_angle', fl((yl[model.Y_SW_ANGLE],))),
            ('lateral_acceleration', fl((a_y,))),
            ('odom', odom_t.encode((yl[model.Y_POS_X], yl[model.Y_POS_Y], qz, qw,
                                    v * math.cos(beta), v * math.sin(beta), r), t_ns)),
            ('imu', imu_t.encode((qz, qw, r, a_t - a_r * beta, a_y), t_ns)),
            ('joint_states', self._joints_t.encode(
                (yl[model.Y_SW_ANGLE], yl[model.Y_RW_ANGLE], yl[model.Y_SW_RATE],
                 yl[model.Y_RW_RATE], yl[model.Y_SW_TORQUE], yl[model.Y_ALIGNING_TORQUE]), t_ns)),
            *[(name, tmpl.encode((yl[i], yl[v], yl[e]), t_ns))
              for name, (i, v, e), tmpl in self._joint_t],
            *[(name, fl((yl[i],))) for name, i in self._signal_index],
            ('status', _UINT32_CDR + _U32.pack(int(yl[model.Y_STATUS]))),
        ]

    def applied_inputs(self, k: int, u):
        return self._applied_t.encode([float(k)] + u.tolist())

    def scalar(self, value: float):
        return self._float.encode((float(value),))

    def clock(self, t_ns: int):
        return self._clock_t.encode((), t_ns)

    @staticmethod
    def serialize(msg) -> bytes:
        return msg if isinstance(msg, bytes) else serialize_message(msg)
