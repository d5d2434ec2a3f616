"""The node in-process: VehicleSimNode in an executor thread, driven over DDS by test publishers.

real_time_factor 0 (as fast as possible) keeps these fast; outputs are still published at
publish_rate_hz in simulation time, and /clock tells the test how far the simulation got.
"""
from __future__ import annotations

import math
import time

import pytest

from conftest import CONFIG, Probe, close, steady_state, wait_for
from vehicle_sim import model, params

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from vehicle_sim.ros.node import VehicleSimNode  # noqa: E402

P = params.load(str(CONFIG / 'default.yaml'))
V = 80 / 3.6
TOPICS = {'yaw_rate': Float64, 'sideslip_angle': Float64, 'steering_wheel_torque': Float64,
          'steering_wheel_angle': Float64, 'lateral_acceleration': Float64, 'odom': Odometry,
          'imu': Imu, 'steering/joint_states': JointState, '/clock': Clock,
          'applied_inputs': Float64MultiArray, '/diagnostics': DiagnosticArray}


def overrides(**extra):
    flat = params.flat_from_yaml_text((CONFIG / 'default.yaml').read_text())
    # 5x real time: fast, yet the in-process probe (same executor) is not flooded the way an
    # as-fast-as-possible run (~100x on a quiet machine) floods it, delaying service replies
    # past their timeout
    flat.update({'real_time_factor': 5.0, 'command_timeout': 0.0})
    flat.update(extra)
    return [Parameter(k, value=float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
            for k, v in flat.items()]


@pytest.fixture
def sim(ros):
    node = VehicleSimNode(context=ros.context, parameter_overrides=overrides())
    ros.add(node)
    probe = ros.probe('probe', TOPICS)
    probe.keep_history.add('applied_inputs')
    node.start()
    yield node, probe
    node.stop()
    ros.remove(node)
    ros.remove(probe.node)


def sim_time(probe) -> float:
    c = probe.last.get('/clock')
    return c.clock.sec + c.clock.nanosec * 1e-9 if c else -1.0


def command(probe, topic, value, shows='steering_wheel_angle', timeout=30.0):
    """Publish until the periodic output `shows` carries the value (so the command was applied,
    whatever the discovery order); returns the simulation time then."""
    wait_for(lambda: probe.connected(topic) or probe.publish(topic, Float64(data=value)), timeout)

    def applied():
        probe.publish(topic, Float64(data=value))
        msg = probe.last.get(shows)
        if msg is not None and msg.data == value and sim_time(probe) >= 0:
            return True
        time.sleep(0.02)
        return False
    wait_for(applied, timeout)
    return sim_time(probe)


def settle(probe, t_applied, seconds=8.0):
    wait_for(lambda: sim_time(probe) >= t_applied + seconds, 30)


def test_angle_step_matches_closed_forms(sim, ros):
    node, probe = sim
    dH = math.radians(30)
    t = command(probe, 'steering_wheel_angle_cmd', dH)
    settle(probe, t)
    yaw_rate, beta, _, torque = steady_state(P, V, sw_angle=dH)
    got = {t: probe.last[t].data for t in ('yaw_rate', 'sideslip_angle',
                                            'steering_wheel_torque', 'steering_wheel_angle')}
    assert close(got['yaw_rate'], yaw_rate), (got, yaw_rate)
    assert close(got['sideslip_angle'], beta), (got, beta)
    assert close(got['steering_wheel_torque'], torque), (got, torque)
    assert got['steering_wheel_angle'] == dH
    assert close(probe.last['lateral_acceleration'].data, V * yaw_rate)
    # the structured outputs agree with the scalar ones
    odom, imu, js = probe.last['odom'], probe.last['imu'], probe.last['steering/joint_states']
    assert odom.header.frame_id == 'odom' and odom.child_frame_id == 'base_link'
    assert close(odom.twist.twist.angular.z, yaw_rate)
    assert close(math.atan2(odom.twist.twist.linear.y, odom.twist.twist.linear.x), beta)
    assert close(math.hypot(odom.twist.twist.linear.x, odom.twist.twist.linear.y), V)
    q = odom.pose.pose.orientation
    assert abs(q.x) + abs(q.y) == 0 and q.z ** 2 + q.w ** 2 == pytest.approx(1.0)
    assert close(imu.angular_velocity.z, yaw_rate) and close(imu.linear_acceleration.y,
                                                             V * yaw_rate)
    assert imu.linear_acceleration.z == pytest.approx(9.80665)
    assert list(js.name) == ['steering_wheel', 'road_wheel']
    assert js.position[0] == dH and close(js.effort[0], torque)
    assert js.position[1] > 0 and js.effort[1] > 0      # left steer, aligning torque positive
    # every output is stamped with the simulation time of its frame, which /clock carries just
    # before the frame's outputs: each odom stamp received (between the first and the last
    # /clock seen, so that discovery and the in-flight last frame do not count) is a /clock value
    stamps = Probe(ros.node('stamp_probe'), {'/clock': Clock, 'odom': Odometry},
                   deep=('/clock', 'odom'))
    stamps.keep_history |= {'/clock', 'odom'}
    wait_for(lambda: len(stamps.history['odom']) >= 30, 30)
    clocks = [c.clock.sec * 10**9 + c.clock.nanosec for c in list(stamps.history['/clock'])]
    odoms = [o.header.stamp.sec * 10**9 + o.header.stamp.nanosec
             for o in list(stamps.history['odom'])]
    inside = [t for t in odoms if clocks and clocks[0] <= t <= clocks[-1]]
    assert len(inside) >= 20 and set(inside) <= set(clocks), (inside[:5], clocks[:5])
    assert all(t % 10_000_000 == 0 for t in odoms)              # on the 100 Hz publish grid
    ros.remove(stamps.node)


def test_torque_command_gives_matching_angle(sim):
    node, probe = sim
    torque = 4.0
    t = command(probe, 'steering_wheel_torque_cmd', torque, shows='steering_wheel_torque')
    settle(probe, t, 10.0)
    yaw_rate, beta, dH, _ = steady_state(P, V, sw_torque=torque)
    assert close(probe.last['steering_wheel_angle'].data, dH), (probe.last, dH)
    assert close(probe.last['yaw_rate'].data, yaw_rate)
    assert close(probe.last['steering_wheel_torque'].data, torque)


def _set(probe, name, value: ParameterValue):
    # one client per probe: a client made for each call could send its request before the
    # server had matched the client's reply reader (wait_for_service only sees the request
    # side), and the reply was lost
    client = getattr(probe, 'param_client', None)
    if client is None:
        client = probe.param_client = probe.node.create_client(SetParameters,
                                                               '/vehicle_sim/set_parameters')
    assert client.wait_for_service(timeout_sec=10)
    req = SetParameters.Request(parameters=[ParameterMsg(name=name, value=value)])
    future = client.call_async(req)
    wait_for(future.done, 10)
    return future.result().results[0]


def test_param_set_accepted_and_rejected(sim):
    node, probe = sim
    res = _set(probe, 'vehicle.mass', ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=1800.0))
    assert res.successful
    wait_for(lambda: node.session.params.vehicle.mass == 1800.0, 5)
    assert node.get_parameter('vehicle.mass').value == 1800.0
    res = _set(probe, 'steering.ratio', ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                                       integer_value=15))
    assert res.successful        # an integer for a double parameter is accepted
    wait_for(lambda: node.session.params.steering.ratio == 15.0, 5)
    # rejections through rclpy's set_parameters, the same on-set callback the service runs: in
    # this in-process setup the service's reply to a rejected set was intermittently never
    # delivered (not seen with a separate client process; the subprocess tests cover that path)
    for name, value, words in (('vehicle.mass', -3.0, ('vehicle.mass', 'range')),
                               ('steering.model', 'quantum', ('steering.model',)),
                               ('simulation.physics_rate_hz', 500.0, ('startup',))):
        res = node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful and all(w in res.reason for w in words), res.reason
    assert node.get_parameter('vehicle.mass').value == 1800.0
    assert node.session.params.vehicle.mass == 1800.0


def test_nan_command_rejected_node_alive(sim):
    node, probe = sim
    command(probe, 'steering_wheel_angle_cmd', 0.1)
    for bad in (math.nan, math.inf, -math.inf):
        probe.publish('steering_wheel_angle_cmd', Float64(data=bad))
    probe.publish('speed_cmd', Float64(data=-4.0))
    wait_for(lambda: node.session.rejected_total >= 4, 10)
    assert node.session.rejected['steering_wheel_angle_cmd'] == 3
    assert node.session.u[model.U_SW_ANGLE] == 0.1
    # a finite angle beyond the lock saturates at it (steering.max_wheel_angle = 9 rad)
    probe.publish('steering_wheel_angle_cmd', Float64(data=50.0))
    wait_for(lambda: node.session.saturated['steering_wheel_angle_cmd'] == 1, 10)
    wait_for(lambda: node.session.u[model.U_SW_ANGLE] == 9.0, 10)
    count = probe.count['yaw_rate']
    wait_for(lambda: probe.count['yaw_rate'] > count + 5, 10)
    assert math.isfinite(probe.last['yaw_rate'].data)

    def diag_shows_rejections():
        d = probe.last.get('/diagnostics')
        if d is None:
            return False
        values = {kv.key: kv.value for kv in d.status[0].values}
        return int(values['rejected_inputs']) >= 4 and d.status[0].level != b'\x00'
    wait_for(diag_shows_rejections, 5)
    assert node._thread.is_alive()


def test_float64_data_reads_every_encapsulation():
    """The node takes Float64 commands as serialized CDR; their double by hand-packed bytes in
    each encapsulation, and as rclpy serializes it."""
    import struct
    from rclpy.serialization import serialize_message
    from vehicle_sim.ros.node import float64_data
    assert float64_data(serialize_message(Float64(data=-0.125))) == -0.125
    assert float64_data(b'\x00\x00\x00\x00' + struct.pack('>d', 2.5)) == 2.5   # CDR, BE
    assert float64_data(b'\x00\x07\x00\x00' + struct.pack('<d', 3.5)) == 3.5   # PLAIN_CDR2
    assert float64_data(b'\x00\x09\x00\x00' + struct.pack('<Id', 8, 4.5)) == 4.5  # DELIMITED
    for bad in (b'', b'\x00\x01\x00\x00\x00', b'\x00\x03\x00\x00' + bytes(8),
                b'\x01\x01\x00\x00' + bytes(8)):
        assert float64_data(bad) is None


def test_raw_command_bytes_applied_or_rejected(sim):
    """Bytes published on a command topic: a big-endian Float64 is applied, too few bytes are
    rejected (counted, the node runs on)."""
    import struct
    node, probe = sim
    command(probe, 'steering_wheel_angle_cmd', 0.1)
    probe.publish('steering_wheel_angle_cmd', b'\x00\x00\x00\x00' + struct.pack('>d', 0.05))
    wait_for(lambda: node.session.u[model.U_SW_ANGLE] == 0.05, 10)
    probe.publish('steering_wheel_angle_cmd', b'\x00\x01\x00\x00\x9a\x99')
    wait_for(lambda: node.session.rejected['steering_wheel_angle_cmd'] == 1, 10)
    assert node.session.u[model.U_SW_ANGLE] == 0.05
    count = probe.count['yaw_rate']
    wait_for(lambda: probe.count['yaw_rate'] > count + 5, 10)
    assert node._thread.is_alive()


def test_reset_service(sim):
    node, probe = sim
    t = command(probe, 'steering_wheel_angle_cmd', 0.2)
    settle(probe, t, 2.0)
    assert probe.last['yaw_rate'].data > 0.02
    client = probe.node.create_client(Trigger, 'reset')
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(Trigger.Request())
    wait_for(future.done, 10)
    assert future.result().success
    wait_for(lambda: node.session.resets == 1, 5)
    assert node.session.u[model.U_SW_ANGLE] == 0.0
    wait_for(lambda: abs(probe.last['yaw_rate'].data) < 1e-9, 5)


def test_recording_to_a_bag(ros, tmp_path):
    pytest.importorskip('vehicle_sim.bags.writer')
    from mcap.reader import make_reader
    node = VehicleSimNode(context=ros.context, parameter_overrides=overrides(
        record=True, record_dir=str(tmp_path), bag_name='run1'))
    ros.add(node)
    probe = ros.probe('probe_rec', {'/clock': Clock, 'applied_inputs': Float64MultiArray,
                                    'steering_wheel_angle': Float64})
    probe.keep_history.add('applied_inputs')
    node.start()
    try:
        t = command(probe, 'steering_wheel_angle_cmd', 0.1)
        settle(probe, t, 1.0)
        res = _set(probe, 'vehicle.mass', ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                         double_value=1750.0))
        assert res.successful
        wait_for(lambda: node.session.param_changes == 1, 5)
    finally:
        node.stop()
        ros.remove(node)
        ros.remove(probe.node)
    assert node.session.recorder_error == ''
    files = sorted((tmp_path / 'run1').glob('*.mcap'))
    assert files and (tmp_path / 'run1' / 'metadata.yaml').exists()
    from rclpy.serialization import deserialize_message
    topics, metadata, cmd_times, changes = {}, [], [], []
    with open(files[0], 'rb') as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages():
            topics[channel.topic] = topics.get(channel.topic, 0) + 1
            if channel.topic == '/steering_wheel_angle_cmd':
                cmd_times.append(message.log_time)
            if channel.topic == '/applied_inputs':
                data = deserialize_message(message.data, Float64MultiArray).data
                changes.append((message.log_time, int(data[0]), data[1 + model.U_SW_ANGLE]))
        metadata = [m.name for m in reader.iter_metadata()]
    for topic in ('/yaw_rate', '/odom', '/imu', '/steering/joint_states', '/applied_inputs',
                  '/steering_wheel_angle_cmd', '/diagnostics'):
        assert topic in topics, topics
    assert metadata[0] == 'vehicle_sim' and 'vehicle_sim.params_change' in metadata
    # the command is logged at the t_k of the boundary that applied it, as applied_inputs says
    applied_at = [t for t, k, angle in changes if angle == 0.1 and t == k * 1_000_000]
    assert applied_at and applied_at[0] in cmd_times


def test_cdr_codec_equals_message_codec():
    """The node's fast CDR templates decode to exactly what the message builders make."""
    import numpy as np
    from rclpy.serialization import deserialize_message, serialize_message
    from vehicle_sim.ros import messages
    from vehicle_sim.session import Session
    from vehicle_sim.topics import TOPICS
    rng = np.random.default_rng(3)
    slow, fast = messages.Codec(), messages.CdrCodec()
    s = Session(P)
    s.submit('steering_wheel_angle_cmd', 0.4)
    s.run_to(3000)
    for trial in range(3):
        y = s.outputs.copy() if trial == 0 else rng.normal(size=model.NY)
        y[model.Y_STATUS] = abs(round(y[model.Y_STATUS] * 10))    # a bit mask: an integer >= 0
        u = s.u.copy() if trial == 0 else rng.normal(size=model.NU)
        t_ns = 1_234_567_890_123 + trial
        p = P if trial < 2 else P.replace(frame_id='map', child_frame_id='car')
        pairs = zip(slow.outputs(t_ns, y, u, p), fast.outputs(t_ns, y, u, p))
        for (name_a, msg), (name_b, data) in pairs:
            assert name_a == name_b and isinstance(data, bytes)
            assert deserialize_message(data, type(msg)) == msg, name_a   # (padding may differ)
            assert len(data) == len(serialize_message(msg))
        k = 987654 + trial
        ref = slow.applied_inputs(k, u)
        assert deserialize_message(fast.applied_inputs(k, u), type(ref)) == ref
        ref = slow.clock(t_ns)
        assert deserialize_message(fast.clock(t_ns), type(ref)) == ref
        assert TOPICS['odom'][1] == 'nav_msgs/msg/Odometry'
