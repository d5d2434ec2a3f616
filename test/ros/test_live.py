"""Live view (vehicle_sim.ros.live): geometry, URDF, /tf bytes, and the running node's markers,
joint_states, robot_description and Foxglove WebSocket server.

Expectations come from outside the code under test: yaw from a quaternion by the textbook ZYX
formula; /tf's CDR bytes against rosbags' serialiser (an independent implementation of ROS 2's
CDR); the Foxglove side is read as any client would (websockets, the protocol's subscribe
handshake, decoded with the advertised ros2msg schema by mcap-ros2-support) and compared with what
the same node publishes on DDS (/yaw_rate, /odom, steering/joint_states).
"""
from __future__ import annotations

import asyncio
import json
import math
import os
import pathlib
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from conftest import wait_for
from vehicle_sim.ros.live import geometry, robot

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXE = pathlib.Path(sys.executable).parent / 'vehicle_sim_node'


def quaternion_yaw(x, y, z, w) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_roll(x, y, z, w) -> float:
    return math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))


# ----- plain geometry, URDF, /tf bytes -----
@pytest.mark.parametrize('yaw', [0.0, 0.3, -1.2, 3.0, -3.1])
def test_wheel_quaternion_is_a_steered_upright_wheel(yaw):
    q = geometry.wheel_quaternion(yaw)
    assert math.isclose(sum(c * c for c in q), 1.0, abs_tol=1e-15)
    assert math.isclose(quaternion_yaw(*q), yaw, abs_tol=1e-12)
    assert math.isclose(quaternion_roll(*q), math.pi / 2, abs_tol=1e-12)


def test_wheel_positions_rotate_with_the_car():
    pose = geometry.Pose2D(10.0, -3.0, math.pi / 2)     # heading along +y
    wheels = geometry.wheel_poses(pose, 1.2, 1.6, 0.1, -0.02)
    # facing +y: forward is +y, left is -x
    fl = wheels['front_left']
    assert math.isclose(fl.x, 10.0 - geometry.TRACK / 2, abs_tol=1e-12)
    assert math.isclose(fl.y, -3.0 + 1.2, abs_tol=1e-12)
    rr = wheels['rear_right']
    assert math.isclose(rr.x, 10.0 + geometry.TRACK / 2, abs_tol=1e-12)
    assert math.isclose(rr.y, -3.0 - 1.6, abs_tol=1e-12)
    assert fl.yaw == pose.yaw + 0.1 and rr.yaw == pose.yaw - 0.02


def test_urdf_has_the_steering_joints_at_the_axles():
    root = ET.fromstring(robot.urdf(1.3, 1.5))
    joints = {j.get('name'): j for j in root.iter('joint')}
    assert set(robot.JOINTS) <= set(joints)
    links = {link.get('name') for link in root.iter('link')}
    for j in joints.values():     # a tree rooted at base_link
        assert j.find('parent').get('link') in links and j.find('child').get('link') in links
    fl = joints['front_left_steer_joint']
    assert fl.get('type') == 'revolute' and fl.find('axis').get('xyz') == '0 0 1'
    x, y, _ = map(float, fl.find('origin').get('xyz').split())
    assert (x, y) == (1.3, geometry.TRACK / 2)
    x, y, _ = map(float, joints['rear_right_steer_joint'].find('origin').get('xyz').split())
    assert (x, y) == (-1.5, -geometry.TRACK / 2)
    assert joints['steering_wheel_joint'].get('type') == 'continuous'


def test_tf_message_bytes_equal_rosbags_serialiser():
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    for stamp_ns, frame, child, x, y, yaw in [(0, 'odom', 'base_link', 0.0, 0.0, 0.0),
                                              (12_345_678_901, 'map', 'car2/base_link', 12.5,
                                               -3.25, 2.5), (7, 'o', 'b', 1e6, -1e-9, -3.0)]:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        qx, qy, qz, qw = 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)
        msg = T['tf2_msgs/msg/TFMessage'](transforms=[T['geometry_msgs/msg/TransformStamped'](
            header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
                sec=sec, nanosec=nanosec), frame_id=frame),
            child_frame_id=child,
            transform=T['geometry_msgs/msg/Transform'](
                translation=T['geometry_msgs/msg/Vector3'](x=x, y=y, z=0.0),
                rotation=T['geometry_msgs/msg/Quaternion'](x=qx, y=qy, z=qz, w=qw)))])
        expected = bytes(ts.serialize_cdr(msg, 'tf2_msgs/msg/TFMessage'))
        assert robot.tf_message_cdr(stamp_ns, frame, child, x, y, yaw) == expected


# ----- the running node -----
def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class FoxgloveClient:
    """A Foxglove WebSocket client on a thread: subscribes to topics, decodes with the
    advertised schemas; messages[topic] = [(log_time_ns, decoded)], times = broadcast times."""

    def __init__(self, url: str, topics: list[str]):
        self.url, self.topics = url, topics
        self.messages = {t: [] for t in topics}
        self.times: list[int] = []
        self.advertised: dict[str, dict] = {}
        self.error: BaseException | None = None
        self._stop = False
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)
        self._thread.start()

    async def _main(self):
        import websockets
        try:
            for _ in range(200):         # the node may still be starting
                try:
                    ws = await websockets.connect(self.url, subprotocols=['foxglove.sdk.v1'],
                                                  max_size=None)
                    break
                except OSError:
                    await asyncio.sleep(0.2)
            else:
                raise AssertionError(f'no Foxglove server at {self.url}')
            async with ws:
                decoders = {}
                while not all(t in self.advertised for t in self.topics):
                    m = await ws.recv()
                    if isinstance(m, str) and json.loads(m)['op'] == 'advertise':
                        for c in json.loads(m)['channels']:
                            self.advertised[c['topic']] = c
                subs = []
                for i, topic in enumerate(self.topics, 1):
                    c = self.advertised[topic]
                    assert c['encoding'] == 'cdr' and c['schemaEncoding'] == 'ros2msg', c
                    decoders[i] = (topic, DecoderFactory().decoder_for('cdr', Schema(
                        id=i, name=c['schemaName'], encoding='ros2msg',
                        data=c['schema'].encode())))
                    subs.append({'id': i, 'channelId': c['id']})
                await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
                while not self._stop:
                    try:
                        m = await asyncio.wait_for(ws.recv(), 0.2)
                    except asyncio.TimeoutError:
                        continue
                    if isinstance(m, bytes) and m[0] == 1:        # message data
                        sub, t = struct.unpack_from('<IQ', m, 1)
                        topic, decode = decoders[sub]
                        self.messages[topic].append((t, decode(m[13:])))
                    elif isinstance(m, bytes) and m[0] == 2:      # time
                        self.times.append(struct.unpack_from('<Q', m, 1)[0])
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            self.error = exc

    def close(self):
        self._stop = True
        self._thread.join(timeout=10)


def start_node(*params: str) -> subprocess.Popen:
    return subprocess.Popen([str(EXE), '--ros-args', '--params-file',
                             str(ROOT / 'config' / 'default.yaml'), *params],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop_node(proc) -> str:
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return err


@pytest.fixture(scope='module')
def ros():
    import rclpy
    rclpy.init()
    node = rclpy.create_node('live_test_receiver')
    yield node
    node.destroy_node()
    rclpy.shutdown()


def stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def check_markers(array, odom, joints):
    """Body pose = /odom pose, steered-wheel yaw - body yaw = road-wheel angle, at that stamp."""
    checked = 0
    for m in array.markers:
        if m.ns != 'body':
            continue
        t = stamp_ns(m.header)
        if t not in odom or t not in joints:
            return 0
        assert m.header.frame_id == 'odom'
        pose = odom[t]
        p, q = m.pose.position, m.pose.orientation
        assert (p.x, p.y, p.z) == (pose.position.x, pose.position.y, pose.position.z)
        o = pose.orientation
        assert (q.x, q.y, q.z, q.w) == (o.x, o.y, o.z, o.w)
        body_yaw = quaternion_yaw(q.x, q.y, q.z, q.w)
        road_wheel = joints[t]
        for w in array.markers:
            if w.ns == 'wheels' and w.text.startswith('front'):
                wq = w.pose.orientation
                steer = math.remainder(quaternion_yaw(wq.x, wq.y, wq.z, wq.w) - body_yaw,
                                       2 * math.pi)
                assert math.isclose(steer, road_wheel, abs_tol=1e-9), (steer, road_wheel)
                checked += 1
    return checked


def test_markers_joint_states_and_foxglove_match_dds(ros):
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, String
    from visualization_msgs.msg import MarkerArray

    port = free_port()
    qos = QoSProfile(depth=1000)
    dds = {'yaw_rate': [], 'markers': [], 'odom': {}, 'odom_yaw_rate': {}, 'joints': {},
           'urdf_joints': {}}
    subs = [
        ros.create_subscription(Float64, '/yaw_rate', lambda m: dds['yaw_rate'].append(m.data),
                                qos),
        ros.create_subscription(MarkerArray, '/vehicle_markers',
                                lambda m: dds['markers'].append(m), qos),
        ros.create_subscription(Odometry, '/odom', lambda m: (
            dds['odom'].__setitem__(stamp_ns(m.header), m.pose.pose),
            dds['odom_yaw_rate'].__setitem__(stamp_ns(m.header), m.twist.twist.angular.z)), qos),
        ros.create_subscription(JointState, '/steering/joint_states', lambda m: dds[
            'joints'].__setitem__(stamp_ns(m.header), m.position[1]), qos),
        ros.create_subscription(JointState, '/joint_states', lambda m: dds[
            'urdf_joints'].__setitem__(stamp_ns(m.header), (list(m.name), list(m.position))),
            qos)]
    cmd = ros.create_publisher(Float64, '/steering_wheel_angle_cmd', 10)
    proc = start_node('-p', f'foxglove.port:={port}')
    client = FoxgloveClient(f'ws://127.0.0.1:{port}', ['/yaw_rate', '/vehicle_markers', '/tf'])
    try:
        wait_for(lambda: rclpy.spin_once(ros, timeout_sec=0.05) or len(dds['yaw_rate']) > 20,
                 60.0)
        t_end = time.monotonic() + 4.0
        while time.monotonic() < t_end:      # a steering wheel that keeps moving: varied values
            cmd.publish(Float64(data=0.3 * math.sin(3.0 * (t_end - time.monotonic()))))
            rclpy.spin_once(ros, timeout_sec=0.02)
        # a late subscriber still gets robot_description (transient local)
        got = []
        ros.create_subscription(String, '/robot_description', lambda m: got.append(m.data),
                                QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        wait_for(lambda: rclpy.spin_once(ros, timeout_sec=0.05) or got, 10.0)
    finally:
        client.close()
        err = stop_node(proc)
        for s in subs:
            ros.destroy_subscription(s)
    assert client.error is None, (repr(client.error), err)
    # /yaw_rate over Foxglove: the very values DDS carried, in the same order
    fox = [msg.data for _, msg in client.messages['/yaw_rate']]
    assert len(fox) > 100 and len(set(fox)) > 50, (len(fox), err)
    # Float64 has no stamp: match by log time (= simulation time) against /odom's yaw rate (the
    # same output, stamped), and check the values are among those /yaw_rate carried on DDS.
    # (Under load a slow reader loses samples on either side, so no positional match.)
    stamped = [(t, msg.data) for t, msg in client.messages['/yaw_rate']
               if t in dds['odom_yaw_rate']]
    assert len(stamped) > 100, (len(stamped), len(fox))
    assert all(v == dds['odom_yaw_rate'][t] for t, v in stamped)
    on_dds = set(dds['yaw_rate'])
    assert sum(v in on_dds for v in fox) > 100
    assert len({v for _, v in stamped}) > 50
    times = [t for t, _ in client.messages['/yaw_rate']]
    # log time = simulation time, a publish period (10 ms) apart (or several, if a slow client
    # lost some)
    assert all(b > a and (b - a) % 10_000_000 == 0 for a, b in zip(times, times[1:]))
    # markers, over Foxglove and over DDS
    fox_markers = [msg for _, msg in client.messages['/vehicle_markers']]
    assert sum(check_markers(a, dds['odom'], dds['joints']) for a in fox_markers) >= 20
    assert sum(check_markers(a, dds['odom'], dds['joints']) for a in dds['markers']) >= 20
    for _, array in client.messages['/vehicle_markers'][-1:]:
        assert {m.ns for m in array.markers} == {'body', 'wheels', 'path'}
        path = next(m for m in array.markers if m.ns == 'path')
        assert len(path.points) > 10
    # /tf over Foxglove: odom -> base_link = the /odom pose
    tfs = [(t, msg.transforms[0]) for t, msg in client.messages['/tf']]
    assert tfs
    for t, tf in tfs:
        assert (tf.header.frame_id, tf.child_frame_id) == ('odom', 'base_link')
        if t in dds['odom']:
            assert tf.transform.translation.x == dds['odom'][t].position.x
            assert tf.transform.rotation.z == dds['odom'][t].orientation.z
    # joint_states for robot_state_publisher: [d, d, dR, dR, dH]
    common = [t for t in dds['urdf_joints'] if t in dds['joints']]
    assert len(common) > 20
    for t in common:
        names, pos = dds['urdf_joints'][t]
        assert names == list(robot.JOINTS)
        assert pos[0] == pos[1] == dds['joints'][t] and pos[2] == pos[3] == 0.0
    assert got and ET.fromstring(got[0]).get('name') == 'vehicle_sim'


def test_foxglove_free_running(ros):
    port = free_port()
    proc = start_node('-p', f'foxglove.port:={port}', '-p', 'real_time_factor:=0.0')
    client = FoxgloveClient(f'ws://127.0.0.1:{port}', ['/yaw_rate', '/clock'])
    try:
        wait_for(lambda: client.error is not None or len(client.messages['/clock']) > 500, 60.0)
    finally:
        client.close()
        err = stop_node(proc)
    assert client.error is None, (repr(client.error), err)
    clocks = [stamp_ns(type('H', (), {'stamp': msg.clock})) for _, msg in
              client.messages['/clock']]
    assert clocks == sorted(clocks) and clocks[-1] - clocks[0] >= 5 * 10_000_000
    assert client.times and client.times == sorted(client.times)   # the server's clock is sim time
    assert all(t == c for (t, _), c in zip(client.messages['/clock'], clocks))


def test_foxglove_port_must_be_whole():
    proc = subprocess.run([str(EXE), '--ros-args', '--params-file',
                           str(ROOT / 'config' / 'default.yaml'), '-p', 'foxglove.port:=8765.5'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1] == ("vehicle_sim_node: error: parameter "
                                                   "'foxglove.port' = 8765.5 must be a whole number")


def test_foxglove_layout_shows_the_outputs_the_node_serves():
    import importlib.resources

    from vehicle_sim import msg_definitions
    from vehicle_sim.ros.live.markers import TOPIC
    from vehicle_sim.topics import OUTPUT_TOPICS
    layout = json.loads(importlib.resources.files('vehicle_sim.ros.live')
                        .joinpath('foxglove_layout.json').read_text())
    panels = layout['configById']

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])
    assert sorted(leaves(layout['layout'])) == sorted(panels)
    topics = {'/' + t: ty for t, ty in OUTPUT_TOPICS.values() if not t.startswith('/')}
    plotted = set()
    for pid, config in panels.items():
        for path in config.get('paths', []):
            topic, field = path['value'].rsplit('.', 1)
            # a field of the topic's ROS 2 schema
            assert field in msg_definitions.definition(topics[topic])[1].split(), path
            plotted.add(topic[1:])
    assert plotted == {'yaw_rate', 'sideslip_angle', 'steering_wheel_angle',
                       'steering_wheel_torque', 'lateral_acceleration'}
    assert panels['3D!vehicle']['topics']['/' + TOPIC]['visible'] is True


def read_xy(path) -> list[tuple[float, float]]:
    """x, y rows of a CSV with a header line, read here with the csv module."""
    import csv
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    assert rows[0] == ['x', 'y']
    return [(float(x), float(y)) for x, y in rows[1:]]


def test_iso3888_layout_drawn_as_reference_path_and_cones(ros, tmp_path):
    """`vehicle_sim_test layout` writes the ISO 3888-2 path and cones; a node given them draws
    both in vehicle_markers (ns reference_path, cones) and reports the lateral errors."""
    import rclpy
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64
    from visualization_msgs.msg import MarkerArray
    from vehicle_sim.params import load
    from vehicle_sim.standard_tests.iso3888 import cone_layout

    test_exe = EXE.parent / 'vehicle_sim_test'
    out = subprocess.run([str(test_exe), 'layout', 'iso3888-2', '--params',
                          str(ROOT / 'config' / 'default.yaml'), '-o', str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    path_csv, cones_csv = tmp_path / 'iso3888-2_path.csv', tmp_path / 'iso3888-2_cones.csv'
    car = load(ROOT / 'config' / 'default.yaml')
    path, cones = cone_layout('iso3888-2', car.vehicle.width, vehicle_length=car.vehicle.length)
    assert read_xy(path_csv) == [tuple(map(float, p)) for p in path]
    assert read_xy(cones_csv) == [tuple(map(float, c)) for c in cones]

    got = {'markers': None, 'offset': []}
    qos = QoSProfile(depth=10)
    subs = [ros.create_subscription(MarkerArray, '/vehicle_markers',
                                    lambda m: got.__setitem__('markers', m), qos),
            ros.create_subscription(Float64, '/lateral_offset',
                                    lambda m: got['offset'].append(m.data), qos)]
    # standing at the origin (speed 0), so every offset message sees the same geometry,
    # whenever discovery lets the first one through
    proc = start_node('-p', f'reference_path.file:={path_csv}',
                      '-p', f'reference_path.cones_file:={cones_csv}',
                      '-p', 'simulation.initial_speed:=0.0')
    try:
        def drawn():
            rclpy.spin_once(ros, timeout_sec=0.05)
            m = got['markers']
            return m is not None and {'reference_path', 'cones'} <= {k.ns for k in m.markers} \
                and got['offset']
        wait_for(drawn, 60.0)
        by_ns = {m.ns: m for m in got['markers'].markers}
        assert [(p.x, p.y) for p in by_ns['reference_path'].points] == read_xy(path_csv)
        assert [(p.x, p.y) for p in by_ns['cones'].points] == read_xy(cones_csv)
        # the car stands at the origin heading along x; the path is already easing right there
        # (y_path(0) < 0, the left lane change's pre-positioning), so the car is left of it by
        # -y_path(0) times the cosine of the path's slope there (< 0.01 rad: 5e-5 relative)
        xs, ys = zip(*read_xy(path_csv))
        y0 = float(np.interp(0.0, xs, ys))
        assert y0 < 0.0
        assert all(abs(e + y0) < 1e-4 for e in got['offset']), (got['offset'][:5], y0)
    finally:
        err = stop_node(proc)
        for sub in subs:
            ros.destroy_subscription(sub)
    assert proc.returncode == 0, err


def test_layout_of_a_broken_params_file_is_one_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    vehicle:\n      mass: -1.0\n')
    out = subprocess.run([str(EXE.parent / 'vehicle_sim_test'), 'layout', 'iso3888-1',
                          '--params', str(bad), '-o', str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and 'vehicle.mass' in lines[0], out.stderr
