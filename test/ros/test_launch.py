"""launch/vehicle_sim.launch.py with the real `ros2 launch` (ROS 2's launch and launch_ros).

Skipped, saying why, where those are missing: they are not on PyPI (a ROS 2 install has them);
test_launch_file.py checks the launch file without them (CI). Where they are installed but the
ros2 CLI is not, the module fails in CI (CI=true) instead of skipping.
The checks are made over DDS by a receiver in this process: the namespaces the arguments ask for,
exactly one /clock publisher (the first car) with a second car, and a manoeuvre that is driven
against the car and ends the launch.
"""
import importlib.util
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from conftest import wait_for

ROOT = pathlib.Path(__file__).resolve().parents[2]
LAUNCH_FILE = ROOT / 'launch' / 'vehicle_sim.launch.py'
ROS2 = pathlib.Path(sys.executable).parent / 'ros2'

if importlib.util.find_spec('launch_ros') is None or importlib.util.find_spec('launch') is None:
    # not on PyPI, so never in the pip venv (CI's included): the launch file is checked there
    # without them, by test_launch_file.py
    pytest.skip('ROS 2 launch packages (launch, launch_ros) are not installed: they are not on '
                'PyPI; a ROS 2 install provides them (test_launch_file.py checks the launch file '
                'without them)', allow_module_level=True)
if not ROS2.exists():
    # launch_ros is there, so this is a ROS 2 install: in CI a missing ros2 CLI is a broken
    # environment to fail on, not a reason to skip the real launch
    why = f'no ros2 CLI beside {sys.executable} (ros2launch): `ros2 launch` cannot run'
    if os.environ.get('CI') == 'true':
        pytest.fail(why, pytrace=False)
    pytest.skip(why, allow_module_level=True)

import rclpy  # noqa: E402
import yaml  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402


def ros2_launch(*args: str) -> subprocess.Popen:
    env = dict(os.environ, PATH=f'{ROS2.parent}{os.pathsep}{os.environ.get("PATH", "")}')
    return subprocess.Popen([str(ROS2), 'launch', str(LAUNCH_FILE), *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def stop(proc: subprocess.Popen, timeout: float = 30.0) -> tuple[int, str]:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
    return proc.returncode, out


@pytest.fixture(scope='module')
def receiver():
    rclpy.init()
    node = rclpy.create_node('launch_test_receiver')
    yield node
    node.destroy_node()
    rclpy.shutdown()


def collect(node, topics):
    got = {t: [] for t in topics}
    for t in topics:
        node.create_subscription(Float64, t, lambda m, t=t: got[t].append(m.data),
                                 QoSProfile(depth=100))
    return got


def spin_until(node, predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if predicate():
            return True
    return False


def test_params_file_namespace_and_second_car_without_clock(receiver, tmp_path):
    doc = yaml.safe_load((ROOT / 'config' / 'default.yaml').read_text())
    (section,) = doc.values()            # the shipped files use the '/**' section
    section['ros__parameters']['frame_id'] = 'odom_from_launch_test'
    params_file = tmp_path / 'car.yaml'
    params_file.write_text(yaml.safe_dump(doc))
    ror = ros2_launch(f'params_file:={params_file}', 'namespace:=car1', 'second_car:=true')
    try:
        got = collect(receiver, ['/car1/yaw_rate', '/car2/yaw_rate', '/yaw_rate'])
        frames = {}
        for car in ('car1', 'car2'):
            receiver.create_subscription(
                Odometry, f'/{car}/odom',
                lambda m, car=car: frames.setdefault(car, m.header.frame_id), QoSProfile(depth=10))
        assert spin_until(receiver, lambda: got['/car1/yaw_rate'] and got['/car2/yaw_rate']
                          and len(frames) == 2, 60.0), stop(ror)[1]
        # the second car reads the same params file (second_car_params_file defaults to it)
        assert frames == {'car1': 'odom_from_launch_test', 'car2': 'odom_from_launch_test'}
        assert spin_until(receiver, lambda: len(receiver.get_publishers_info_by_topic(
            '/clock')) >= 1, 10.0)
        time.sleep(1.0)      # discovery of a second /clock publisher, if there were one
        clocks = receiver.get_publishers_info_by_topic('/clock')
        assert [(c.node_namespace, c.node_name) for c in clocks] == [('/car1', 'vehicle_sim')]
        assert not got['/yaw_rate']                    # nothing left in the root namespace
    finally:
        code, out = stop(ror)
    assert code == 0, out
    assert out.count('process has finished cleanly') == 2, out


def test_maneuver_drives_the_car_and_ends_the_launch(receiver):
    amplitude = 0.05   # rad at the steering wheel, held
    got = collect(receiver, ['/steering_wheel_angle'])
    speed = 22.222222222222221       # config/default.yaml's initial speed
    proc = ros2_launch('maneuver:=hold',
                       f'maneuver_args:=--speed {speed!r} --amplitude {amplitude!r} --duration 1')
    try:
        wait_for(lambda: proc.poll() is not None or rclpy.spin_once(receiver, timeout_sec=0.05),
                 90.0)
    finally:
        code, out = stop(proc)
    assert code == 0, out
    assert 'manoeuvre done' in out, out
    # the node held the commanded angle (angle mode: the output is the command, to rounding)
    assert any(math.isclose(v, amplitude, rel_tol=0, abs_tol=1e-12)
               for v in got['/steering_wheel_angle']), (got['/steering_wheel_angle'][-5:], out)
