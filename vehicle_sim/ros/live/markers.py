"""visualization_msgs/MarkerArray of the car, published on `vehicle_markers` (RViz, Foxglove).

Frame: the odometry frame (parameter frame_id, default `odom`, REP 105: world-fixed, continuous,
where the car starts at the origin heading along x). Stamp: the simulation time of the state drawn.
Markers (namespace, id):
  body, 0          TRIANGLE_LIST box of the body; pose = the /odom pose (CG position, yaw)
  wheels, 0..3     CYLINDERs front_left, front_right, rear_left, rear_right (geometry.WHEELS);
                   yaw = car yaw + road-wheel angle d (front) or rear steer angle dR (rear)
  path, 0          LINE_STRIP of the CG's path driven since the start (or the last reset)
  reference_path, 0  LINE_STRIP of a reference path, when one is set (LiveView.set_reference)
  cones, 0         CUBE_LIST of cones (one box per cone), when set
Every marker has lifetime 0 (until replaced) and is replaced in each array (action ADD).
"""
from __future__ import annotations

from typing import Sequence

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from . import geometry
from .geometry import Pose2D

TOPIC = 'vehicle_markers'
CONE_HEIGHT = 0.7          # m (drawing only)
CONE_DIAMETER = 0.3        # m
_BODY_COLOUR = (0.15, 0.35, 0.75, 0.8)
_WHEEL_COLOUR = (0.05, 0.05, 0.05, 1.0)
_PATH_COLOUR = (0.9, 0.5, 0.1, 1.0)
_REFERENCE_COLOUR = (0.2, 0.8, 0.2, 1.0)
_CONE_COLOUR = (1.0, 0.45, 0.0, 1.0)


def _colour(rgba) -> ColorRGBA:
    return ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _box_triangles(front: float, rear: float, left: float, right: float, bottom: float,
                   top: float) -> list[Point]:
    """The 12 triangles (36 points) of an axis-aligned box, outward-facing."""
    corners = [(x, y, z) for x in (rear, front) for y in (right, left) for z in (bottom, top)]
    # corner index = 4 ix + 2 iy + iz
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    points = []
    for a, b, c, d in faces:
        for i in (a, b, c, a, c, d):
            x, y, z = corners[i]
            points.append(Point(x=x, y=y, z=z))
    return points


class CarMarkers:
    """Builds the MarkerArray; keeps the unchanging parts (body triangles, colours) between calls."""

    def __init__(self, frame_id: str, lf: float, lr: float):
        self.frame_id, self.lf, self.lr = frame_id, lf, lr
        front, rear, left, right = geometry.body_outline(lf, lr)
        bottom = geometry.WHEEL_RADIUS * 0.5
        self._body_points = _box_triangles(front, rear, left, right, bottom,
                                           bottom + geometry.BODY_HEIGHT)
        self.reference: list[Point] = []
        self.cones: list[Point] = []

    def set_reference(self, path_xy: Sequence[Sequence[float]] = (),
                      cones_xy: Sequence[Sequence[float]] = ()) -> None:
        """A reference path and cones to draw, (x, y) in m in the odometry frame."""
        self.reference = [Point(x=float(x), y=float(y), z=0.0) for x, y in path_xy]
        self.cones = [Point(x=float(x), y=float(y), z=0.5 * CONE_HEIGHT) for x, y in cones_xy]

    def _marker(self, stamp, ns: str, mid: int, kind: int, rgba) -> Marker:
        m = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD, lifetime=Duration(),
                   frame_locked=False, color=_colour(rgba))
        m.header.frame_id = self.frame_id
        m.header.stamp = stamp
        m.pose.orientation.w = 1.0
        return m

    def build(self, stamp, pose: Pose2D, front_steer: float, rear_steer: float,
              path: list[Point]) -> MarkerArray:
        """stamp: builtin_interfaces/Time; pose: the CG's (x, y, yaw); steer angles in rad;
        path: the CG's path so far (geometry_msgs/Point, kept by the caller between calls)."""
        markers = []
        body = self._marker(stamp, 'body', 0, Marker.TRIANGLE_LIST, _BODY_COLOUR)
        body.pose.position.x, body.pose.position.y = pose.x, pose.y
        q = body.pose.orientation
        q.x, q.y, q.z, q.w = geometry.yaw_quaternion(pose.yaw)
        body.scale.x = body.scale.y = body.scale.z = 1.0
        body.points = self._body_points
        markers.append(body)
        wheels = geometry.wheel_poses(pose, self.lf, self.lr, front_steer, rear_steer)
        for i, name in enumerate(geometry.WHEELS):
            w = self._marker(stamp, 'wheels', i, Marker.CYLINDER, _WHEEL_COLOUR)
            wp = wheels[name]
            w.pose.position.x, w.pose.position.y = wp.x, wp.y
            w.pose.position.z = geometry.WHEEL_RADIUS
            q = w.pose.orientation
            q.x, q.y, q.z, q.w = geometry.wheel_quaternion(wp.yaw)
            w.scale.x = w.scale.y = 2.0 * geometry.WHEEL_RADIUS
            w.scale.z = geometry.WHEEL_WIDTH
            w.text = name
            markers.append(w)
        line = self._marker(stamp, 'path', 0, Marker.LINE_STRIP, _PATH_COLOUR)
        line.scale.x = 0.1                                   # line width, m
        line.points = path
        markers.append(line)
        if self.reference:
            ref = self._marker(stamp, 'reference_path', 0, Marker.LINE_STRIP, _REFERENCE_COLOUR)
            ref.scale.x = 0.1
            ref.points = self.reference
            markers.append(ref)
        if self.cones:
            cones = self._marker(stamp, 'cones', 0, Marker.CUBE_LIST, _CONE_COLOUR)
            cones.scale.x = cones.scale.y = CONE_DIAMETER
            cones.scale.z = CONE_HEIGHT
            cones.points = self.cones
            markers.append(cones)
        return MarkerArray(markers=markers)
