"""Foxglove's own client library against the node's Foxglove server: @foxglove/ws-protocol's
FoxgloveClient (subprotocol foxglove.websocket.v1, what foxglove_bridge serves and Lichtblick and
the Foxglove app's ROS connection ask for) and Foxglove's ROS 2 decoder (@foxglove/rosmsg,
@foxglove/rosmsg2-serialization), from npm at the versions of foxglove_client/package-lock.json,
installed once per venv into .venv/vehicle_sim_test_builds/ (`npm ci`, ~15 s). The client
(foxglove_client/client.cjs) runs in node and prints what it decoded; this test compares it with
what DDS delivers. Skipped, with the reason, where node or npm is missing; in CI (CI=true) that
fails instead: .ci/run installs them.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import pytest

from conftest import wait_for

rclpy = pytest.importorskip('rclpy')

pytestmark = pytest.mark.slow          # npm ci the first time, a node start, 6 s of driving
HERE = pathlib.Path(__file__).resolve().parent / 'foxglove_client'
ROOT = pathlib.Path(__file__).resolve().parents[2]
EXE = pathlib.Path(sys.executable).parent / 'vehicle_sim_node'
CACHE = pathlib.Path(sys.prefix) / 'vehicle_sim_test_builds'
FILES = ('package.json', 'package-lock.json', 'client.cjs')


def _unavailable() -> str | None:
    missing = [tool for tool in ('node', 'npm') if shutil.which(tool) is None]
    if missing:
        return f'{" and ".join(missing)} not found (Foxglove\'s client library runs in node.js)'
    return None


def _install() -> pathlib.Path:
    """The client folder with its node_modules (npm ci from the lock file), keyed by the files'
    hash; built in a temporary folder and renamed, so a half-done install is never used."""
    key = hashlib.sha256(b''.join((HERE / f).read_bytes() for f in FILES)).hexdigest()[:16]
    target = CACHE / f'foxglove_client-{key}'
    if (target / 'node_modules').is_dir():
        return target
    CACHE.mkdir(parents=True, exist_ok=True)
    work = pathlib.Path(tempfile.mkdtemp(dir=CACHE, prefix='foxglove_client-tmp'))
    for f in FILES:
        shutil.copy2(HERE / f, work / f)
    result = subprocess.run(['npm', 'ci', '--no-audit', '--no-fund', '--loglevel=error'],
                            cwd=work, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    try:
        work.rename(target)
    except OSError:          # another process installed it meanwhile
        shutil.rmtree(work, ignore_errors=True)
    return target


@pytest.fixture(scope='module')
def client_dir():
    reason = _unavailable()
    if reason is not None:
        if os.environ.get('CI') == 'true':
            pytest.fail(f'{reason} (in CI: .ci/run must install it)')
        pytest.skip(reason)
    return _install()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_foxglove_client_library_decodes_what_dds_delivers(client_dir, tmp_path):
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64

    rclpy.init()
    ros = rclpy.create_node('foxglove_client_test')
    qos = QoSProfile(depth=1000)
    dds = {'yaw_rate': [], 'odom_yaw_rate': {}, 'odom_pose': {}}
    ros.create_subscription(Float64, '/yaw_rate', lambda m: dds['yaw_rate'].append(m.data), qos)
    ros.create_subscription(Odometry, '/odom', lambda m: (
        dds['odom_yaw_rate'].__setitem__(stamp_ns(m.header.stamp), m.twist.twist.angular.z),
        dds['odom_pose'].__setitem__(stamp_ns(m.header.stamp), m.pose.pose)), qos)
    cmd = ros.create_publisher(Float64, '/steering_wheel_angle_cmd', 10)
    port = free_port()
    node = subprocess.Popen([str(EXE), '--ros-args', '--params-file',
                             str(ROOT / 'config/default.yaml'), '-p', f'foxglove.port:={port}'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # its output to a file: node writes to a pipe synchronously, and would wait for this
    # process to read it
    decoded = open(tmp_path / 'decoded.jsonl', 'w+')
    client = subprocess.Popen(['node', 'client.cjs', f'ws://127.0.0.1:{port}', '5',
                               '/yaw_rate', '/clock', '/vehicle_markers'],
                              cwd=client_dir, stdout=decoded, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: rclpy.spin_once(ros, timeout_sec=0.05) or len(dds['yaw_rate']) > 20,
                 60.0)
        graph = dict(ros.get_publisher_names_and_types_by_node('vehicle_sim', '/'))
        t0 = time.monotonic()
        while client.poll() is None and time.monotonic() - t0 < 90.0:
            # a steering wheel that keeps moving: yaw rates that differ from sample to sample
            cmd.publish(Float64(data=0.3 * math.sin(3.0 * (time.monotonic() - t0))))
            rclpy.spin_once(ros, timeout_sec=0.02)
        err = client.communicate(timeout=30)[1]
    finally:
        if client.poll() is None:
            client.kill()
        node.send_signal(signal.SIGINT)
        node_err = node.communicate(timeout=30)[1]
        ros.destroy_node()
        rclpy.shutdown()
    decoded.seek(0)
    out = decoded.read()
    decoded.close()
    events = [json.loads(line) for line in out.splitlines() if line.strip()]
    assert client.returncode == 0, (out[-2000:], err, node_err[-2000:])
    kinds = {e['event'] for e in events}
    assert 'error' not in kinds, [e for e in events if e['event'] == 'error']
    # the protocol Foxglove's client library asked for, not the sdk's name for it
    assert events[0] == {'event': 'open', 'protocol': 'foxglove.websocket.v1'}
    info = next(e['info'] for e in events if e['event'] == 'serverInfo')
    assert 'time' in info['capabilities']
    # every topic the node publishes over DDS is a channel: cdr, ros2msg schema of its DDS type
    channels = {c['topic']: c for e in events if e['event'] == 'advertise'
                for c in e['channels']}
    served = {topic: types for topic, types in graph.items()
              if topic not in ('/rosout', '/parameter_events')}
    assert {'/yaw_rate', '/clock', '/odom', '/diagnostics'} <= set(served), served
    for topic, types in served.items():
        c = channels[topic]
        assert (c['encoding'], c['schemaEncoding']) == ('cdr', 'ros2msg'), c
        assert c['schemaName'] == types[0], (c, types)
    assert channels['/vehicle_markers']['schemaName'] == 'visualization_msgs/msg/MarkerArray'
    messages: dict[str, list] = {}
    for e in events:
        if e['event'] == 'message':
            messages.setdefault(e['topic'], []).append((int(e['t']), e['message']))
    # /yaw_rate decoded by Foxglove's decoder: the doubles DDS carried. Float64 has no stamp, so
    # by log time (= simulation time) against /odom's yaw rate (the same output, stamped), and
    # each value among those /yaw_rate carried on DDS (JSON carries a double exactly).
    fox = messages['/yaw_rate']
    stamped = [(t, m['data']) for t, m in fox if t in dds['odom_yaw_rate']]
    # (A loaded machine's test process loses DDS samples: at load 17 on 2 cores ~1 in 8 of
    # /odom's arrived, so the matches asked for are well below the 500 messages of 5 s.)
    assert len(fox) > 100 and len(stamped) >= 20, (len(fox), len(stamped))
    assert all(v == dds['odom_yaw_rate'][t] for t, v in stamped)
    assert len({v for _, v in stamped}) >= 10
    on_dds = set(dds['yaw_rate'])
    assert sum(m['data'] in on_dds for _, m in fox) >= 20
    # /clock as the server's time: /clock's value is its log time, and the broadcast time
    # advances with it
    clocks = messages['/clock']
    assert clocks and all(t == m['clock']['sec'] * 1_000_000_000 + m['clock']['nanosec'] for t, m in clocks)
    times = [int(e['t']) for e in events if e['event'] == 'time']
    assert len(times) > 10 and times == sorted(times)
    assert times[0] <= clocks[-1][0] and times[-1] >= clocks[0][0]
    # markers: the body marker at a stamp has /odom's pose at that stamp
    checked = 0
    for _, array in messages['/vehicle_markers']:
        assert {m['ns'] for m in array['markers']} == {'body', 'wheels', 'path'}
        for m in array['markers']:
            stamp = m['header']['stamp']
            t = stamp['sec'] * 1_000_000_000 + stamp['nanosec']
            if m['ns'] == 'body' and t in dds['odom_pose']:
                p = dds['odom_pose'][t].position
                assert (m['pose']['position']['x'], m['pose']['position']['y']) == (p.x, p.y)
                checked += 1
    assert checked >= 5, checked
