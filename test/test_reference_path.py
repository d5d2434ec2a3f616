"""Reference path geometry (vehicle_sim.reference_path) against hand-computed cases, and the
Session publishing and recording the errors at the publish boundaries."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_sim import params
from vehicle_sim.params import ParameterError
from vehicle_sim.reference_path import PathError, ReferencePath
from vehicle_sim.session import Session

from conftest import CONFIG

P = params.load(str(CONFIG / 'default.yaml'))
EPS = 1e-12


def test_straight_line():
    path = ReferencePath([0.0, 100.0], [0.0, 0.0])
    e = path.errors(30.0, 2.0, 0.1, preview_distance=10.0)
    assert (e.lateral_offset, e.heading_error, e.curvature, e.curvature_preview, e.arc_length) \
        == pytest.approx((2.0, 0.1, 0.0, 0.0, 30.0), abs=EPS)
    e = path.errors(30.0, -1.5, -math.pi + 0.05)          # right of it, pointing backwards
    assert e.lateral_offset == pytest.approx(-1.5, abs=EPS)
    assert e.heading_error == pytest.approx(-math.pi + 0.05, abs=EPS)
    e = path.errors(120.0, 3.0, 0.0)                      # past the end: to the end point
    assert e.lateral_offset == pytest.approx(math.hypot(20.0, 3.0), abs=EPS)
    assert e.arc_length == pytest.approx(100.0, abs=EPS)


def test_a_slanted_line_gives_the_cross_product_distance():
    # y = x/2 + 1 through (-2, 0) and (4, 3); the point (0, 3): distance |0/2 + 1 - 3| / sqrt(1.25)
    path = ReferencePath([-2.0, 4.0], [0.0, 3.0])
    e = path.errors(0.0, 3.0, math.atan2(1.0, 2.0))
    assert e.lateral_offset == pytest.approx(2.0 / math.sqrt(1.25), abs=EPS)   # left
    assert e.heading_error == pytest.approx(0.0, abs=EPS)


@pytest.mark.parametrize('closed', [False, True])
def test_circle(closed):
    R, n = 50.0, 360                          # a left-turning circle around (0, R), 1 degree
    dphi = 2.0 * math.pi / n
    phi = np.arange(n + 1 if closed else n // 2 + 1) * dphi
    path = ReferencePath(R * np.sin(phi), R - R * np.cos(phi))
    assert path.closed is closed
    kappa = dphi / (2.0 * R * math.sin(dphi / 2.0))      # the module doc's closed form
    # outside the circle on the radius through vertex k, the vertex is the nearest point
    for k, r in ((10, 50.8), (100, 51.5)):
        a = k * dphi
        e = path.errors(r * math.sin(a), R - r * math.cos(a), a + 0.02, preview_distance=5.0)
        assert e.lateral_offset == pytest.approx(R - r, abs=1e-9)      # outside = right
        assert e.heading_error == pytest.approx(0.02, abs=1e-9)
        assert e.curvature == pytest.approx(kappa, rel=1e-9)
        assert e.curvature_preview == pytest.approx(kappa, rel=1e-9)
        assert e.arc_length == pytest.approx(k * 2.0 * R * math.sin(dphi / 2.0), rel=1e-12)
    # inside, halfway between vertices 20 and 21: the chord lies R cos(dphi/2) from the centre
    a = 20.5 * dphi
    e = path.errors(49.0 * math.sin(a), R - 49.0 * math.cos(a), a)
    assert e.lateral_offset == pytest.approx(R * math.cos(dphi / 2.0) - 49.0, abs=1e-9)
    assert e.heading_error == pytest.approx(0.0, abs=1e-12)
    assert abs(kappa * R - 1.0) < dphi ** 2 / 20


def test_a_closed_path_wraps_the_preview_past_its_start():
    # a 10 m square, counter-clockwise, closed; the car near the end of the last side
    path = ReferencePath([0, 10, 10, 0, 0], [0, 0, 10, 10, 0])
    assert path.closed and path.total_length == 40.0
    e = path.errors(0.0, 2.0, -math.pi / 2, preview_distance=7.0)   # s = 38, ahead 45 -> 5
    assert e.arc_length == pytest.approx(38.0)
    # vertex tangents bisect the corners: each side turns pi/2 over 10 m
    assert e.curvature == pytest.approx(math.pi / 2 / 10.0)
    assert e.curvature_preview == pytest.approx(math.pi / 2 / 10.0)
    # heading at s = 38 on the last side: from 5pi/4 (-3pi/4) at (0,10) turning to 7pi/4
    theta = -3 * math.pi / 4 + 0.8 * math.pi / 2
    assert e.heading_error == pytest.approx((-math.pi / 2 - theta + math.pi) % (2 * math.pi)
                                            - math.pi)


def test_polyline_corner():
    path = ReferencePath([0.0, 10.0, 10.0], [0.0, 0.0, 10.0])     # left turn of 90 degrees
    q = math.pi / 4            # the corner's tangent (bisector); each leg turns q over 10 m
    e = path.errors(4.0, 1.0, 0.0, preview_distance=10.0)         # above the first leg
    assert e.lateral_offset == pytest.approx(1.0, abs=EPS)
    assert e.heading_error == pytest.approx(-0.4 * q, abs=EPS)     # theta = 0.4 q there
    assert e.curvature == pytest.approx(q / 10.0, abs=EPS)
    assert e.curvature_preview == pytest.approx(q / 10.0, abs=EPS)  # s = 14: second leg
    e = path.errors(12.0, -2.0, q)                 # outside the corner: nearest is the vertex
    assert e.lateral_offset == pytest.approx(-math.sqrt(8.0), abs=EPS)   # right of a left turn
    assert e.heading_error == pytest.approx(0.0, abs=EPS)
    e = path.errors(8.0, 1.0, 0.0)                  # inside: 1 m from the first leg, 2 from the 2nd
    assert e.lateral_offset == pytest.approx(1.0, abs=EPS)
    e = path.errors(11.0, 6.0, math.pi / 2)         # right of the second leg, at s = 16
    assert e.lateral_offset == pytest.approx(-1.0, abs=EPS)
    assert e.heading_error == pytest.approx(math.pi / 2 - (q + 0.6 * q), abs=EPS)


@pytest.mark.parametrize('x, y, words', [
    ([0.0], [0.0], 'at least 2 points'), ([0.0, 1.0], [0.0], '2 x values but 1 y'),
    ([0.0, float('nan')], [0.0, 1.0], 'point 1 is not finite'),
    ([0.0, 1.0, 1.0], [0.0, 2.0, 2.0], 'points 1 and 2 coincide')])
def test_bad_paths_give_one_line_errors(x, y, words):
    with pytest.raises(PathError) as err:
        ReferencePath(x, y)
    assert words in str(err.value) and '\n' not in str(err.value)


def test_csv_paths(tmp_path):
    f = tmp_path / 'p.csv'
    f.write_text('x, y\n0, 0\n# a comment\n10,0\n10 5\n')
    path = ReferencePath.from_csv(str(f))
    assert list(path.x) == [0, 10, 10] and list(path.y) == [0, 0, 5]
    f.write_text('x,y\n0,0\n1,oops\n')
    with pytest.raises(PathError, match=r"p.csv: line 3: expected two numbers"):
        ReferencePath.from_csv(str(f))
    with pytest.raises(PathError, match='cannot read the path file'):
        ReferencePath.from_csv(str(tmp_path / 'missing.csv'))
    with pytest.raises(ParameterError, match='missing.csv'):
        Session(P.replace(**{'reference_path.file': str(tmp_path / 'missing.csv')}))
    with pytest.raises(ParameterError, match="'reference_path.points' needs x, y pairs, got 3"):
        P.replace(**{'reference_path.points': [0.0, 1.0, 2.0]})


class _Recorder:
    def __init__(self):
        self.rows = []

    def write(self, topic, type_name, cdr, t_ns):
        self.rows.append((topic, type_name, cdr, t_ns))

    def write_metadata(self, name, data):
        pass


def test_the_session_publishes_and_records_the_errors_at_every_publish_boundary():
    pytest.importorskip('rclpy')
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64
    from vehicle_sim.ros.messages import CdrCodec
    # a straight path along y = 1 m: the car (at y = 0, yaw 0) is 1 m right of it
    p = P.replace(**{'reference_path.points': [-10.0, 1.0, 1000.0, 1.0]})
    rec = _Recorder()
    s = Session(p, codec=CdrCodec(), recorder=rec)
    s.run_to(50)
    rows = [r for r in rec.rows if r[0] == '/lateral_offset']
    assert [r[3] for r in rows] == [k * 10_000_000 for k in range(6)]     # 100 Hz, stamped t_k
    assert all(r[1] == 'std_msgs/msg/Float64' for r in rows)
    assert deserialize_message(rows[0][2], Float64).data == -1.0
    assert {r[0] for r in rec.rows} >= {'/heading_error', '/path_curvature',
                                        '/path_curvature_preview'}
    # a path set at run time takes effect (and is recorded) at the next boundary
    from nav_msgs.msg import Path
    s.set_reference_path(ReferencePath([0.0, 1000.0], [-2.0, -2.0]), Path())
    s.run_to(60)
    assert [r[3] for r in rec.rows if r[0] == '/reference_path'] == [51_000_000]
    assert s.path_errors.lateral_offset == pytest.approx(2.0, abs=1e-9)


def test_the_node_takes_a_nav_msgs_path_and_publishes_the_errors(ros):
    pytest.importorskip('rclpy')
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64
    from vehicle_sim.ros.node import VehicleSimNode
    from conftest import wait_for
    flat = params.flat_from_yaml_text((CONFIG / 'default.yaml').read_text())
    flat.update({'real_time_factor': 5.0, 'command_timeout': 0.0})
    node = VehicleSimNode(context=ros.context, parameter_overrides=[
        Parameter(k, value=float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
        for k, v in flat.items()])
    ros.add(node)
    probe = ros.probe('path_probe', {'lateral_offset': Float64, 'heading_error': Float64})
    node.start()
    try:
        def path(y, frame='odom'):
            msg = Path()
            msg.header.frame_id = frame
            for x in (-100.0, 5000.0):
                pose = PoseStamped()
                pose.pose.position.x, pose.pose.position.y = x, y
                msg.poses.append(pose)
            return msg
        assert 'lateral_offset' not in probe.last          # no path: nothing published
        wait_for(lambda: probe.connected('reference_path') or
                 probe.publish('reference_path', path(0.0)), 30.0)
        probe.publish('reference_path', path(0.75))
        wait_for(lambda: probe.last.get('lateral_offset') is not None
                 and probe.last['lateral_offset'].data == -0.75, 30.0)
        assert probe.last['heading_error'].data == 0.0       # straight ahead, no steering
        probe.publish('reference_path', path(3.0, frame='map'))
        wait_for(lambda: node.session.rejected.get('reference_path') == 1, 30.0)
        assert "frame_id 'map'" in node.session.last_rejection
        assert probe.last['lateral_offset'].data == -0.75
    finally:
        node.stop()
        ros.remove(node)
        ros.remove(probe.node)
