"""Reference path and the car's lateral errors to it: pure geometry, no ROS.

A path is the polyline through points (x_i, y_i) in the odom frame (metres); it is closed when
its last point repeats its first (to 1e-9 of its extent). For a controller the node publishes, at every publish
boundary and stamped like the other outputs (docs/testing.md):

  lateral_offset  e_y  signed distance from the nearest point Q of the polyline to the CG,
                       + when the CG is left of the path (ISO 8855 y, seen along the path);
  heading_error   e_psi = psi - theta(Q), wrapped to [-pi, pi): + when the car points left
                       of the path direction;
  path_curvature  kappa(Q), and path_curvature_preview kappa at arc length s(Q) + preview
                       distance (clamped to the ends of an open path, wrapped on a closed one).

theta and kappa along a polyline (its own heading jumps at the vertices):
  * vertex tangent theta_i: the bisector of the two adjacent segment directions (the segment
    direction at the ends of an open path);
  * theta on segment i at fraction t: theta_i + t * wrap(theta_{i+1} - theta_i), i.e. the
    heading turns at a constant rate along each segment;
  * kappa on segment i: wrap(theta_{i+1} - theta_i) / L_i, the derivative d theta / d s of
    that heading, so heading and curvature agree (+ = turning left).
For points sampled on a circle of radius R every delta_phi, theta is exact at the vertices and
kappa = delta_phi / (2 R sin(delta_phi / 2)) = (1 + delta_phi^2 / 24) / R; the polyline lies
inside the arc by at most the sagitta R (1 - cos(delta_phi / 2)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .errors import InvalidInput

OUTPUTS = ('lateral_offset', 'heading_error', 'path_curvature', 'path_curvature_preview')


class PathError(InvalidInput):
    """An unusable path; str() is one line naming what is wrong."""


def _wrap(a):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class PathErrors:
    lateral_offset: float     # m, + = left of the path
    heading_error: float      # rad, psi - path heading
    curvature: float          # 1/m at the nearest point, + = path turns left
    curvature_preview: float  # 1/m, preview distance ahead along the path
    arc_length: float         # m, s of the nearest point

    def values(self) -> tuple[float, float, float, float]:
        """In OUTPUTS order."""
        return (self.lateral_offset, self.heading_error, self.curvature, self.curvature_preview)


class ReferencePath:
    """A polyline path; errors(x, y, yaw) gives the car's PathErrors to it."""

    def __init__(self, x: Sequence[float], y: Sequence[float], source: str = 'reference_path'):
        try:
            px, py = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
        except (TypeError, ValueError):
            raise PathError(f'{source}: points must be numbers') from None
        if px.shape != py.shape:
            raise PathError(f'{source}: {px.size} x values but {py.size} y values')
        if px.size < 2:
            raise PathError(f'{source}: needs at least 2 points, got {px.size}')
        bad = np.nonzero(~(np.isfinite(px) & np.isfinite(py)))[0]
        if bad.size:
            raise PathError(f'{source}: point {int(bad[0])} is not finite '
                            f'({px[bad[0]]!r}, {py[bad[0]]!r})')
        dx, dy = np.diff(px), np.diff(py)
        length = np.hypot(dx, dy)
        same = np.nonzero(length == 0.0)[0]
        if same.size:
            i = int(same[0])
            raise PathError(f'{source}: points {i} and {i + 1} coincide ({px[i]:g}, {py[i]:g})')
        # closed when the last point repeats the first (to rounding: a sampled 2 pi)
        extent = max(float(np.ptp(px)), float(np.ptp(py)), 1.0)
        self.closed = bool(px.size > 3 and math.hypot(px[-1] - px[0], py[-1] - py[0])
                           <= 1e-9 * extent)
        if self.closed:
            px[-1], py[-1] = px[0], py[0]
            dx, dy = np.diff(px), np.diff(py)
            length = np.hypot(dx, dy)
        self.x, self.y = px, py
        self.source = source
        self.seg_length = length
        self.s = np.concatenate(([0.0], np.cumsum(length)))     # arc length at each vertex
        self.total_length = float(self.s[-1])
        seg_heading = np.arctan2(dy, dx)
        n = seg_heading.size
        tangent = np.empty(n + 1)
        if n > 1:
            tangent[1:n] = seg_heading[:-1] + 0.5 * _wrap(seg_heading[1:] - seg_heading[:-1])
        if self.closed:
            tangent[0] = seg_heading[-1] + 0.5 * _wrap(seg_heading[0] - seg_heading[-1])
            tangent[n] = tangent[0]
        else:
            tangent[0], tangent[n] = seg_heading[0], seg_heading[-1]
        self.vertex_heading = tangent
        self.turn = _wrap(tangent[1:] - tangent[:-1])            # heading change per segment
        self.curvature = self.turn / length                     # 1/m per segment

    @classmethod
    def from_csv(cls, path: str) -> 'ReferencePath':
        """Two columns x, y (m), comma or whitespace separated; '#' comments and one header
        line allowed."""
        xs, ys = read_points_csv(path, 'path')
        return cls(xs, ys, source=path)

    def _segment_at(self, s: float) -> int:
        return min(max(int(np.searchsorted(self.s, s, side='right')) - 1, 0),
                   self.seg_length.size - 1)

    def heading_at(self, i: int, t: float) -> float:
        return float(self.vertex_heading[i] + t * self.turn[i])

    def errors(self, x: float, y: float, yaw: float, preview_distance: float = 0.0
               ) -> PathErrors:
        """The car's errors at CG (x, y), yaw angle yaw (rad)."""
        ax, ay = self.x[:-1], self.y[:-1]
        dx, dy = self.x[1:] - ax, self.y[1:] - ay
        t = ((x - ax) * dx + (y - ay) * dy) / (self.seg_length ** 2)
        t = np.clip(t, 0.0, 1.0)
        qx, qy = ax + t * dx, ay + t * dy
        d2 = (x - qx) ** 2 + (y - qy) ** 2
        i = int(np.argmin(d2))
        ti = float(t[i])
        theta = self.heading_at(i, ti)
        ex, ey = x - float(qx[i]), y - float(qy[i])
        cross = math.cos(theta) * ey - math.sin(theta) * ex
        offset = math.copysign(math.sqrt(float(d2[i])), cross) if d2[i] > 0.0 else 0.0
        s = float(self.s[i] + ti * self.seg_length[i])
        ahead = s + preview_distance
        if self.closed:
            ahead %= self.total_length
        return PathErrors(offset, float(_wrap(yaw - theta)), float(self.curvature[i]),
                          float(self.curvature[self._segment_at(ahead)]), s)


def read_points_csv(path: str, what: str = 'path') -> tuple[list[float], list[float]]:
    """(xs, ys) of a CSV of two columns x, y (m), comma or whitespace separated; '#' comments and
    one header line allowed. PathError (one line naming the file and line) if unusable."""
    try:
        with open(path, encoding='utf-8') as fh:
            lines = fh.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise PathError(f'{path}: cannot read the {what} file: '
                        f'{getattr(exc, "strerror", None) or exc}') from None
    xs, ys, first = [], [], True
    for number, line in enumerate(lines, 1):
        text = line.split('#', 1)[0].replace(',', ' ').split()
        if not text:
            continue
        try:
            if len(text) != 2:
                raise ValueError
            x, y = float(text[0]), float(text[1])
            if not (math.isfinite(x) and math.isfinite(y)):
                raise ValueError
        except ValueError:
            if first:
                first = False
                continue      # a header line (x, y)
            raise PathError(f'{path}: line {number}: expected two numbers x, y, got '
                            f'{line.strip()[:60]!r}') from None
        first = False
        xs.append(x)
        ys.append(y)
    return xs, ys


def cones_from_params(params) -> list[tuple[float, float]]:
    """The cones of reference_path.cones_file, (x, y) in m (drawn by the live view only)."""
    name = params.reference_path.cones_file
    if not name:
        return []
    xs, ys = read_points_csv(name, 'cones')
    return list(zip(xs, ys))


def from_params(params) -> ReferencePath | None:
    """The path given by the reference_path.* parameters (None when there is none)."""
    rp = params.reference_path
    if rp.file:
        return ReferencePath.from_csv(rp.file)
    if rp.points:
        return ReferencePath(rp.points[0::2], rp.points[1::2],
                             source="parameter 'reference_path.points'")
    return None
