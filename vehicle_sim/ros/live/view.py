"""LiveView: the node-side adapter of the live view (markers, URDF, joint states, /tf, Foxglove).

The node makes one after its publishers exist and forwards every published output to it:

    self.live = LiveView(self, self.session, topic_types)   # in VehicleSimNode.__init__
    self.live.forward(name, msg_or_cdr)                      # in VehicleSimNode._publish

The pacing thread only hands over numbers: at each publish boundary (a Session frame listener) the state
drawn is copied and the path extended (a point every PATH_SPACING m). Markers, joint_states and
/tf are built and published by a wall-clock timer at LIVE_RATE_HZ on the executor's thread, each
stamped with the simulation time of the state it draws, so the live view costs the pacing nothing
but a copy. Markers, joint_states and /tf are built only while someone subscribes (DDS or
Foxglove; /tf goes to every Foxglove client).
"""
from __future__ import annotations

import math
import threading
import time

from geometry_msgs.msg import Point
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from ... import model, reference_path
from .. import messages
from ..publishers import quiet_publisher
from ...params import ParameterError
from . import robot
from .geometry import Pose2D
from .markers import TOPIC as MARKER_TOPIC
from .markers import CarMarkers

LIVE_RATE_HZ = 20.0        # wall clock: markers, joint_states, /tf
PATH_SPACING = 0.25        # m between two points of the driven path
MAX_PATH_POINTS = 20000    # the oldest points are dropped beyond (5 km at PATH_SPACING)
DESCRIPTION_PERIOD_S = 1.0  # robot_description re-sent to Foxglove clients (no latching there)


# the state the view draws, as on_frame hands it over: (stamp_ns, x, y, yaw, d, dd, dR, dH, ddH)
_Frame = tuple[int, float, float, float, float, float, float, float, float]


def _tf_class():
    try:
        from tf2_msgs.msg import TFMessage
        return TFMessage
    except ImportError:
        return None


class LiveView:
    def __init__(self, node, session, topic_types: dict[str, str]):
        """node: the rclpy node; session: its Session; topic_types: resolved output topic ->
        ROS type name (what the node publishes, each served over Foxglove)."""
        self.node, self.session = node, session
        p = session.params
        self.frame_id, self.child_frame_id = p.node.frame_id, p.node.child_frame_id
        lf, lr = p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
        self.markers = CarMarkers(self.frame_id, lf, lr)
        self.description = robot.urdf(lf, lr, p.steering.max_wheel_angle / p.steering.ratio)
        qos = QoSProfile(depth=10)
        self._marker_pub = quiet_publisher(node, MarkerArray, MARKER_TOPIC, qos)
        self._joint_pub = quiet_publisher(node, JointState, 'joint_states', qos)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._description_pub = quiet_publisher(node, String, 'robot_description', latched)
        self._description_msg = String(data=self.description)
        self._description_pub.publish(self._description_msg)
        tf_class = _tf_class()
        self._tf_pub = quiet_publisher(node, tf_class, '/tf', QoSProfile(depth=100)) \
            if tf_class is not None else None
        self.topics = {
            'markers': self._marker_pub.topic_name, 'joint_states': self._joint_pub.topic_name,
            'robot_description': self._description_pub.topic_name, 'tf': '/tf'}
        self._lock = threading.Lock()
        self._frame: _Frame | None = None
        self._drawn_stamp: int | None = None
        self._reference_drawn = (None, '')   # (reference path object, cones file) drawn
        self._path: list[Point] = []
        self._resets_seen = session.resets
        self._output_topics = dict(session.topic_names)
        self.foxglove = None
        self._description_due = 0.0
        port = p.foxglove.port
        if port:
            if port != math.floor(port):
                raise ParameterError(f"parameter 'foxglove.port' = {port:g} must be a whole number")
            from .foxglove import FoxgloveServer
            try:
                self.foxglove = FoxgloveServer(p.foxglove.host, int(port),
                                               node.get_fully_qualified_name())
            except ParameterError:
                raise
            except Exception as exc:  # noqa: BLE001 - e.g. port in use: simulate without it
                node.get_logger().error('Foxglove server not started on '
                                        f'{p.foxglove.host}:{int(port)}: '
                                        + (str(exc).splitlines() or [repr(exc)])[0])
            else:
                for topic, type_name in topic_types.items():
                    self.foxglove.add_channel(topic, type_name)
                self.foxglove.add_channel(self.topics['markers'],
                                          'visualization_msgs/msg/MarkerArray')
                self.foxglove.add_channel(self.topics['joint_states'], 'sensor_msgs/msg/JointState')
                self.foxglove.add_channel(self.topics['robot_description'], 'std_msgs/msg/String')
                self.foxglove.add_channel('/tf', robot.TF_TYPE)
                node.get_logger().info(f'Foxglove live view on ws://{p.foxglove.host}:'
                                       f'{self.foxglove.port}')
        session.add_frame_listener(self.on_frame)
        self._timer = node.create_timer(1.0 / LIVE_RATE_HZ, self.publish)

    # ----- pacing thread -----
    def on_frame(self, k: int, stamp_ns: int, y, u) -> None:
        x, yy = float(y[model.Y_POS_X]), float(y[model.Y_POS_Y])
        frame = (stamp_ns, x, yy, float(y[model.Y_YAW]), float(y[model.Y_RW_ANGLE]),
                 float(y[model.Y_RW_RATE]), float(u[model.U_REAR_STEER]),
                 float(y[model.Y_SW_ANGLE]), float(y[model.Y_SW_RATE]))
        with self._lock:
            if self.session.resets != self._resets_seen:
                self._resets_seen = self.session.resets
                self._path = []
            last = self._path[-1] if self._path else None
            if last is None or math.hypot(x - last.x, yy - last.y) >= PATH_SPACING:
                self._path.append(Point(x=x, y=yy, z=0.02))
                if len(self._path) > MAX_PATH_POINTS:
                    self._path = self._path[-MAX_PATH_POINTS // 2:]
            self._frame = frame

    def forward(self, name: str, msg) -> None:
        """An output the node just published (a message or its CDR bytes), to Foxglove."""
        fox = self.foxglove
        if fox is None:
            return
        topic = self._output_topics.get(name, '/' + name)
        t_ns = self.session.time_ns
        if name == 'clock':
            fox.broadcast_time(t_ns)
        if fox.wanted(topic):
            fox.log(topic, msg if isinstance(msg, (bytes, bytearray, memoryview))
                    else serialize_message(msg), t_ns)

    # ----- executor thread -----
    def publish(self) -> None:
        with self._lock:
            frame = self._frame
        fox = self.foxglove
        if fox is not None:
            now = time.monotonic()
            if now >= self._description_due and fox.wanted(self.topics['robot_description']):
                self._description_due = now + DESCRIPTION_PERIOD_S
                fox.log(self.topics['robot_description'],
                        serialize_message(self._description_msg), self.session.time_ns)
        if frame is None or frame[0] == self._drawn_stamp:
            return
        # built only for someone: a DDS subscriber or a Foxglove client (/tf always goes to
        # Foxglove, the 3D panel needs it); three C calls when nobody watches
        want_joints = self._joint_pub.get_subscription_count() > 0 or (
            fox is not None and fox.wanted(self.topics['joint_states']))
        tf_to_dds = self._tf_pub is not None and self._tf_pub.get_subscription_count() > 0
        want_markers = self._marker_pub.get_subscription_count() > 0 or (
            fox is not None and fox.wanted(self.topics['markers']))
        if not (want_joints or tf_to_dds or want_markers or fox is not None):
            return          # (not drawn: the next subscriber gets the latest frame at once)
        self._drawn_stamp = frame[0]
        stamp_ns, x, y, yaw, d, dd, d_rear, dh, ddh = frame
        stamp = messages.stamp(stamp_ns)
        if want_joints:
            joints = JointState(name=list(robot.JOINTS),
                                position=robot.joint_positions(d, d_rear, dh),
                                velocity=[dd, dd, 0.0, 0.0, ddh], effort=[])
            joints.header.stamp = stamp
            self._joint_pub.publish(joints)
            if fox is not None and fox.wanted(self.topics['joint_states']):
                fox.log(self.topics['joint_states'], serialize_message(joints), stamp_ns)
        if tf_to_dds or fox is not None:
            tf_cdr = robot.tf_message_cdr(stamp_ns, self.frame_id, self.child_frame_id, x, y,
                                          yaw)
            if tf_to_dds and self._tf_pub is not None:
                self._tf_pub.publish(tf_cdr)      # rclpy publishes serialised bytes as they are
            if fox is not None:
                fox.log('/tf', tf_cdr, stamp_ns)
        if want_markers:
            with self._lock:
                path = list(self._path)
            self._update_reference()
            array = self.markers.build(stamp, Pose2D(x, y, yaw), d, d_rear, path)
            self._marker_pub.publish(array)
            if fox is not None and fox.wanted(self.topics['markers']):
                fox.log(self.topics['markers'], serialize_message(array), stamp_ns)

    def _update_reference(self) -> None:
        """Draw the session's reference path (topic or reference_path.* parameters) and the
        cones of reference_path.cones_file, whenever either changed."""
        path = self.session.reference_path
        cones_file = self.session.params.reference_path.cones_file
        if path is self._reference_drawn[0] and cones_file == self._reference_drawn[1]:
            return
        self._reference_drawn = (path, cones_file)
        try:
            cones = reference_path.cones_from_params(self.session.params)
        except reference_path.PathError as exc:      # checked when set; the file may be gone
            self.node.get_logger().warning(f'cones not drawn: {exc}')
            cones = []
        self.set_reference(list(zip(path.x, path.y)) if path is not None else (), cones)

    def set_reference(self, path_xy=(), cones_xy=()) -> None:
        """A reference path and cones to draw ((x, y) in m, odometry frame)."""
        with self._lock:
            self.markers.set_reference(path_xy, cones_xy)

    def close(self) -> None:
        self.node.destroy_timer(self._timer)
        if self.foxglove is not None:
            self.foxglove.close()
            self.foxglove = None

