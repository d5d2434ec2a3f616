"""Autoware's interface (interface.profile autoware) and ackermann_cmd over DDS.

PyPI has no autoware_control_msgs, autoware_vehicle_msgs or ackermann_msgs, so
helpers_msg_packages builds messages-only copies (TEST-ONLY, from the public .msg files vendored
in test/ros_packages/, README.md there) with the rosidl generators of the PyPI wheels, once per
venv (cached). The node is started with them importable (PYTHONPATH, LD_LIBRARY_PATH, as a
sourced ROS install has them). Skipped, with the reason, where CMake or a C/C++ compiler is
missing; in CI (CI=true) that is a failure instead: .ci/run installs them.

Expectations come from outside the code under test: the steady yaw rate and road-wheel angle
from the chapter's closed forms (derived here and in conftest), the reports' road-wheel angle
against the model's own output recorded in the bag at the same stamp, frames and QoS against
simple_planning_simulator's (read from its source, docs/autoware.md).
"""
from __future__ import annotations

import importlib.util
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import helpers_msg_packages
from conftest import CLOSE_REL, CONFIG, steady_state, wait_for
from vehicle_sim import params as params_mod
from vehicle_sim.bags.cdr import float64_data
from vehicle_sim.testing.sim import bag_messages, node_executable, ros_env

rclpy = pytest.importorskip('rclpy')
from nav_msgs.msg import Odometry  # noqa: E402
from geometry_msgs.msg import AccelWithCovarianceStamped  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

pytestmark = pytest.mark.slow          # builds three message packages with cmake first

PACKAGES = ('autoware_control_msgs', 'autoware_vehicle_msgs', 'ackermann_msgs')
V = 10.0
# the commands' fields are float32: the tyre angle the model receives is float32(0.05)
DELTA = float(np.float32(0.05))
SETTLE_S = 8.0      # as test_tyre_angle_commands: the step has decayed to rounding by then
DEEP = QoSProfile(depth=1000)


@pytest.fixture(scope='module')
def msgs_prefix():
    return helpers_msg_packages.built_or_skip(*PACKAGES)


@pytest.fixture
def msgs(msgs_prefix, monkeypatch):
    """{package: package.msg} in this process and in the node's environment."""
    with helpers_msg_packages.activated(msgs_prefix, monkeypatch) as modules:
        yield modules


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Collector:
    """Every message of some topics, in arrival order, thread-safe."""

    def __init__(self, node, topics):
        self.lock = threading.Lock()
        self.msgs = {topic: [] for topic in topics}
        for topic, cls in topics.items():
            node.create_subscription(cls, topic, self._callback(topic), DEEP)

    def _callback(self, topic):
        def callback(msg):
            with self.lock:
                self.msgs[topic].append(msg)
        return callback

    def get(self, topic):
        with self.lock:
            return list(self.msgs[topic])


def _latest_stamp(collector, topic, stamp_of):
    msgs = collector.get(topic)
    return stamp_of(msgs[-1]) if msgs else None


def _drive_until_settled(cmd_pub, msg, collector, topic, stamp_of, sim):
    """Publish msg (once our publisher is matched) and wait until SETTLE_S of simulation time
    passed after the last report before it; returns that report's stamp."""
    wait_for(lambda: cmd_pub.get_subscription_count() > 0, 30.0, 'the node to subscribe')
    wait_for(lambda: _latest_stamp(collector, topic, stamp_of) is not None, 30.0,
             f'a first {topic}')
    t_before = _latest_stamp(collector, topic, stamp_of)
    cmd_pub.publish(msg)
    t_end = time.monotonic() + 120.0
    while _latest_stamp(collector, topic, stamp_of) < t_before + (SETTLE_S + 0.5) * 1e9:
        assert time.monotonic() < t_end and sim.proc.poll() is None, sim.log()[-2000:]
        time.sleep(0.05)
    return t_before


def _bag_floats(bag, topic):
    """{log time ns: value} of a Float64 topic of the bag."""
    return {t: float64_data(data) for name, t, data in bag_messages(bag) if name == topic}


def _bag_check(bag):
    return subprocess.run([sys.executable, '-m', 'vehicle_sim.bags.cli', 'check', str(bag)],
                          capture_output=True, text=True, timeout=300)


def _rigid_yaw_rate(p, delta):
    """5.45 with iS = 1 and the tyres' own stiffnesses (rigid steering, steer_by_wire.py)."""
    m, lF, lR = p.vehicle.mass, p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
    CF, CR, l = p.tyres.cornering_stiffness_front, p.tyres.cornering_stiffness_rear, lF + lR
    K = m * (CR * lR - CF * lF) / (CF * CR * l * l)                          # 5.42
    return V * delta / (l * (1.0 + K * V * V))


AUTOWARE_CAR = {'interface.profile': 'autoware', 'steering.system': 'steer_by_wire',
                'simulation.initial_speed': V, 'real_time_factor': 2.0}


def test_autoware_control_reaches_the_road_wheels_through_the_rack_loop(
        msgs, vehicle_sim_node, vehicle_sim_ros):
    cm, vm = msgs['autoware_control_msgs'], msgs['autoware_vehicle_msgs']
    node = vehicle_sim_ros.node('autoware_probe')
    topics = {'/vehicle/status/steering_status': vm.SteeringReport,
              '/vehicle/status/velocity_status': vm.VelocityReport,
              '/vehicle/status/control_mode': vm.ControlModeReport,
              '/vehicle/status/gear_status': vm.GearReport,
              '/vehicle/status/turn_indicators_status': vm.TurnIndicatorsReport,
              '/vehicle/status/hazard_lights_status': vm.HazardLightsReport,
              '/localization/kinematic_state': Odometry,
              '/localization/acceleration': AccelWithCovarianceStamped}
    got = Collector(node, topics)
    qos1 = QoSProfile(depth=1)          # what Autoware's controllers publish with
    control = node.create_publisher(cm.Control, '/control/command/control_cmd', qos1)
    gear = node.create_publisher(vm.GearCommand, '/control/command/gear_cmd', qos1)
    turn = node.create_publisher(vm.TurnIndicatorsCommand,
                                 '/control/command/turn_indicators_cmd', qos1)
    sim = vehicle_sim_node(overrides=AUTOWARE_CAR)
    p = params_mod.load(str(CONFIG / 'default.yaml')).replace(**{
        k: v for k, v in AUTOWARE_CAR.items() if not k.startswith('real_time')})

    # types and QoS as simple_planning_simulator has them (rclcpp::QoS{1}: reliable, volatile)
    for topic, cls in topics.items():
        if 'turn_indicators' in topic or 'hazard' in topic:
            continue            # published once commanded
        infos = wait_for(lambda: node.get_publishers_info_by_topic(topic), 30.0, topic)
        module = cls.__module__.split('.')[0]
        assert infos[0].topic_type == f'{module}/msg/{cls.__name__}'
        assert infos[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
        assert infos[0].qos_profile.durability == DurabilityPolicy.VOLATILE

    wait_for(lambda: gear.get_subscription_count() and turn.get_subscription_count(), 30.0,
             'the node to subscribe the gear and turn commands')
    assert got.get('/vehicle/status/turn_indicators_status') == []   # nothing commanded yet
    gear.publish(vm.GearCommand(command=vm.GearCommand.NEUTRAL))
    turn.publish(vm.TurnIndicatorsCommand(command=vm.TurnIndicatorsCommand.ENABLE_LEFT))
    cmd = cm.Control()
    cmd.lateral.steering_tire_angle = 0.05
    cmd.longitudinal.velocity = V
    _drive_until_settled(control, cmd, got, '/vehicle/status/steering_status',
                         lambda m: stamp_ns(m.stamp), sim)
    assert sim.stop() == 0

    steer = got.get('/vehicle/status/steering_status')
    vel = got.get('/vehicle/status/velocity_status')
    odom = got.get('/localization/kinematic_state')
    acc = got.get('/localization/acceleration')
    expected = _rigid_yaw_rate(p, DELTA)
    # acceptance: the steady yaw rate of the closed form for that road-wheel angle (1 %), and
    # to rounding: float64 in the odometry (CLOSE_REL), float32 in the report (2^-24 relative)
    assert vel[-1].heading_rate == pytest.approx(expected, rel=0.01)
    assert vel[-1].heading_rate == pytest.approx(expected, rel=2e-7)
    assert odom[-1].twist.twist.angular.z == pytest.approx(expected, rel=CLOSE_REL)
    assert vel[-1].longitudinal_velocity == pytest.approx(odom[-1].twist.twist.linear.x,
                                                          rel=2e-7)
    assert vel[-1].lateral_velocity == pytest.approx(odom[-1].twist.twist.linear.y, rel=2e-7)
    # steady lateral acceleration v r (5.12 with beta' = 0) at the CG, along the body y axis
    assert acc[-1].accel.accel.linear.y == pytest.approx(V * expected, rel=CLOSE_REL)
    assert steer[-1].steering_tire_angle == np.float32(DELTA)       # steer-by-wire: exact

    # SteeringReport is the model's road-wheel angle at its stamp: the bag's own output
    bag_rw = _bag_floats(sim.bag, '/steering/road_wheel_angle')
    moving = [m for m in steer if m.steering_tire_angle != 0.0]
    assert len(moving) > 100
    for m in steer:
        assert m.steering_tire_angle == np.float32(bag_rw[stamp_ns(m.stamp)])
    # simulation-time stamps of publish boundaries (10 ms), one per boundary, in every report
    stamps = [stamp_ns(m.stamp) for m in steer]
    assert stamps == sorted(set(stamps)) and all(t % 10_000_000 == 0 for t in stamps)
    assert {stamp_ns(m.header.stamp) for m in odom} <= set(bag_rw)
    # frames: simple_planning_simulator's origin_frame_id -> simulated_frame_id defaults
    assert (odom[-1].header.frame_id, odom[-1].child_frame_id) == ('odom', 'base_link')
    assert vel[-1].header.frame_id == acc[-1].header.frame_id == 'base_link'
    # acknowledgements
    assert {m.mode for m in got.get('/vehicle/status/control_mode')} == {
        vm.ControlModeReport.AUTONOMOUS}
    gears = [m.report for m in got.get('/vehicle/status/gear_status')]
    assert gears[0] == vm.GearReport.DRIVE and gears[-1] == vm.GearReport.NEUTRAL
    assert got.get('/vehicle/status/turn_indicators_status')[-1].report == \
        vm.TurnIndicatorsReport.ENABLE_LEFT
    assert got.get('/vehicle/status/hazard_lights_status') == []
    # recorded as the model's own commands: the bag re-simulates bit for bit
    assert set(_bag_floats(sim.bag, '/road_wheel_angle_cmd').values()) == {DELTA}
    result = _bag_check(sim.bag)
    assert result.returncode == 0, result.stdout + result.stderr


def test_ackermann_cmd_steers_the_column_of_the_mechanical_car(
        msgs, vehicle_sim_node, vehicle_sim_ros):
    """native profile, default (mechanical) car: steering_angle through the angle controller on
    the column, dH = iS delta; yaw rate and road-wheel angle of the closed forms (5.45 with
    CaF,eff; delta = dH/iS - r FYF/CS, as test_tyre_angle_commands derives)."""
    am = msgs['ackermann_msgs']
    node = vehicle_sim_ros.node('ackermann_probe')
    got = Collector(node, {'/odom': Odometry})
    pub = node.create_publisher(am.AckermannDriveStamped, '/ackermann_cmd', QoSProfile(depth=1))
    overrides = {'simulation.initial_speed': V, 'real_time_factor': 2.0}
    sim = vehicle_sim_node(overrides=overrides)
    p = params_mod.load(str(CONFIG / 'default.yaml')).replace(
        **{'simulation.initial_speed': V})
    msg = am.AckermannDriveStamped()
    msg.drive.steering_angle, msg.drive.speed = 0.05, V
    _drive_until_settled(pub, msg, got, '/odom', lambda m: stamp_ns(m.header.stamp), sim)
    assert sim.stop() == 0
    assert 'ackermann_cmd' not in sim.log()          # no "not subscribed" line: it was there
    dH = p.steering.ratio * DELTA
    yaw_rate, _, _, _ = steady_state(p, V, sw_angle=dH)
    assert got.get('/odom')[-1].twist.twist.angular.z == pytest.approx(yaw_rate, rel=0.01)
    assert got.get('/odom')[-1].twist.twist.angular.z == pytest.approx(yaw_rate, rel=CLOSE_REL)
    assert set(_bag_floats(sim.bag, '/steering_wheel_angle_cmd').values()) == {dH}
    rw = _bag_floats(sim.bag, '/steering/road_wheel_angle')
    s, v = p.steering, p.vehicle
    l = v.cg_to_front_axle + v.cg_to_rear_axle
    CS = 1.0 / (1.0 / s.axle_stiffness + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2
                                                * s.assist_ratio))             # 5.27
    FYF = v.mass * V * yaw_rate * v.cg_to_rear_axle / l
    delta = dH / s.ratio - (s.caster_trail + s.pneumatic_trail) * FYF / CS   # 5.21, 5.24
    assert rw[max(rw)] == pytest.approx(delta, rel=CLOSE_REL)
    result = _bag_check(sim.bag)
    assert result.returncode == 0, result.stdout + result.stderr


def test_missing_message_packages_give_one_line(tmp_path, vehicle_sim_ros):
    """Without the packages (this venv as pip made it): the autoware profile is refused with one
    line naming them (exit 2); the native profile runs and says once that ackermann_cmd is not
    subscribed."""
    if importlib.util.find_spec('ackermann_msgs') or importlib.util.find_spec(
            'autoware_control_msgs'):
        pytest.skip('the message packages are installed here (a ROS install): nothing missing')
    env = ros_env(vehicle_sim_ros.domain_id)      # this process's: without the packages
    base = [*node_executable(), '--ros-args', '--params-file', str(CONFIG / 'default.yaml')]
    result = subprocess.run(base + ['-p', 'interface.profile:=autoware'], env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith('vehicle_sim_node: error: interface.profile autoware needs the '
                               'ROS 2 message packages autoware_control_msgs, '
                               'autoware_vehicle_msgs, not importable here')
    log = tmp_path / 'native.log'
    with open(log, 'w') as out:
        proc = subprocess.Popen(base + ['-p', 'real_time_factor:=0.0'], env=env, stdout=out,
                                stderr=subprocess.STDOUT)
        try:
            wait_for(lambda: 'simulating at' in log.read_text() or proc.poll() is not None,
                     60.0, 'the native node to start')
        finally:
            proc.send_signal(2)
            code = proc.wait(30)
    text = log.read_text()
    assert code == 0, text
    assert text.count('ackermann_cmd needs the ROS 2 message package ackermann_msgs, not '
                      'importable here') == 1, text
