"""The installed executable `vehicle_sim_node` (next to this Python, i.e. what pip put in the
venv's bin/) as a real subprocess, driven over DDS by a test node."""
from __future__ import annotations

import math
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from conftest import CONFIG, close, steady_state, wait_for
from vehicle_sim import params

rclpy = pytest.importorskip('rclpy')
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402

EXE = pathlib.Path(sys.executable).parent / 'vehicle_sim_node'
pytestmark = pytest.mark.skipif(not EXE.exists(), reason=f'{EXE} not installed')
P = params.load(str(CONFIG / 'default.yaml'))
V = 80 / 3.6
FAST = ['-p', 'real_time_factor:=0.0', '-p', 'command_timeout:=0.0']


def start(*ros_args: str, params_file=CONFIG / 'default.yaml') -> subprocess.Popen:
    cmd = [str(EXE), '--ros-args', '--params-file', str(params_file), *ros_args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout=30.0) -> tuple[int, str]:
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f'node did not exit within {timeout} s of {sig!r}: {err}')
    return proc.returncode, err


def drive(probe, prefix, value, timeout=60.0):
    """Publish a steering-wheel angle until the periodic steering_wheel_angle output shows it."""
    topic = f'{prefix}steering_wheel_angle_cmd'
    shows = f'{prefix}steering_wheel_angle'

    def done():
        probe.publish(topic, Float64(data=value))
        msg = probe.last.get(shows)
        if msg is not None and msg.data == value:
            return True
        time.sleep(0.05)
        return False
    wait_for(done, timeout)


def sim_time(probe) -> float:
    c = probe.last.get('/clock')
    return -1.0 if c is None else c.clock.sec + c.clock.nanosec * 1e-9


def test_angle_step_closed_forms_then_sigint(ros):
    proc = start(*FAST)
    try:
        probe = ros.probe('probe_sub', {'yaw_rate': Float64, 'sideslip_angle': Float64,
                                        'steering_wheel_torque': Float64, '/clock': Clock,
                                        'steering_wheel_angle': Float64})
        dH = math.radians(30)
        drive(probe, '', dH)
        wait_for(lambda: sim_time(probe) > 0, 30)
        t = sim_time(probe)
        wait_for(lambda: sim_time(probe) > t + 8.0, 30)
        yaw_rate, beta, _, torque = steady_state(P, V, sw_angle=dH)
        assert close(probe.last['yaw_rate'].data, yaw_rate)
        assert close(probe.last['sideslip_angle'].data, beta)
        assert close(probe.last['steering_wheel_torque'].data, torque)
        ros.remove(probe.node)
    finally:
        code, err = stop(proc, signal.SIGINT)
    assert code == 0, err
    assert 'Traceback' not in err


def test_two_cars_isolated_by_namespace_then_sigterm(ros):
    cars = {'/car1': 0.2, '/car2': -0.1}
    procs = {ns: start(*FAST, '-p', 'publish_clock:=false', '-r', f'__ns:={ns}') for ns in cars}
    try:
        topics = {}
        for ns in cars:
            topics[f'{ns}/yaw_rate'] = Float64
            topics[f'{ns}/applied_inputs'] = Float64MultiArray
            topics[f'{ns}/steering_wheel_angle'] = Float64
        probe = ros.probe('probe_ns', topics)
        for ns, angle in cars.items():
            drive(probe, ns + '/', angle)
        # each car only follows its own command; then 8 s of each car's simulation time (800
        # outputs at 100 Hz; a dropped message only makes it more) for the steady state
        wait_for(lambda: probe.last['/car1/yaw_rate'].data > 0.05
                 and probe.last['/car2/yaw_rate'].data < -0.025, 30)
        n0 = dict(probe.count)
        wait_for(lambda: all(probe.count[f'{ns}/yaw_rate'] >= n0[f'{ns}/yaw_rate'] + 800
                             for ns in cars), 60)
        r1, r2 = probe.last['/car1/yaw_rate'].data, probe.last['/car2/yaw_rate'].data
        assert r1 / r2 == pytest.approx(-2.0, rel=0.01)
        assert probe.last['/car1/steering_wheel_angle'].data == 0.2
        assert probe.last['/car2/steering_wheel_angle'].data == -0.1
        ros.remove(probe.node)
    finally:
        results = {ns: stop(p, signal.SIGTERM) for ns, p in procs.items()}
    for ns, (code, err) in results.items():
        assert code == 0, (ns, err)


def _bad_files(tmp: pathlib.Path):
    text = (CONFIG / 'default.yaml').read_text()
    cases = {
        'negative_mass': (text.replace('mass: 1700.0', 'mass: -5.0'), 'vehicle.mass'),
        'missing_required': (text.replace('      yaw_inertia: 2600.0\n', ''),
                             'vehicle.yaw_inertia'),
        'unknown_key': (text.replace('mass: 1700.0', 'mas: 1700.0'), 'vehicle.mas'),
        'wrong_type': (text.replace('ratio: 16.0', 'ratio: sixteen'), 'steering.ratio'),
        'bad_choice': (text.replace('model: simple', 'model: quantum'), 'steering.model'),
        'bad_yaml': (text + '    vehicle: [1,\n', 'YAML'),
        'bad_rate': (text.replace('physics_rate_hz: 1000.0', 'physics_rate_hz: 999.0'),
                     'simulation.physics_rate_hz'),
    }
    for name, (body, word) in cases.items():
        path = tmp / f'{name}.yaml'
        path.write_text(body)
        yield name, path, word
    yield 'no_file', tmp / 'does_not_exist.yaml', 'does_not_exist.yaml'


def test_invalid_params_file_one_line_error(tmp_path):
    procs = [(name, word, start(params_file=path)) for name, path, word in _bad_files(tmp_path)]
    for name, word, proc in procs:
        out, err = proc.communicate(timeout=30)
        lines = [line for line in err.splitlines() if line.strip()]
        assert proc.returncode not in (0, None), (name, err)
        assert len(lines) == 1, (name, err)
        assert word in lines[0] and 'Traceback' not in err, (name, err)
        assert lines[0].startswith('vehicle_sim_node: error: ')


@pytest.mark.parametrize('delay', [0.4, 2.5])   # during the imports; running
def test_sigterm_while_starting_or_idle_exits_cleanly(delay):
    proc = start()   # real time, default parameters
    time.sleep(delay)
    assert proc.poll() is None, proc.stderr.read() if proc.stderr else ''
    code, err = stop(proc, signal.SIGTERM)
    assert code == 0 and 'Traceback' not in err, err



def test_without_params_file_runs_the_installed_default_car(ros, tmp_path):
    """`vehicle_sim_node` with no --params-file (as `ros2 run vehicle_sim vehicle_sim_node`):
    the installed config/default.yaml, logged, and the default car's closed-form steady state.
    Started in an empty folder, so no relative config/ can be what it found."""
    proc = subprocess.Popen([str(EXE), '--ros-args', *FAST], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        probe = ros.probe('probe_default', {'yaw_rate': Float64, '/clock': Clock,
                                            'steering_wheel_angle': Float64})
        dH = math.radians(30)
        drive(probe, '', dH)
        t = sim_time(probe)
        wait_for(lambda: sim_time(probe) > t + 8.0, 30)
        assert close(probe.last['yaw_rate'].data, steady_state(P, V, sw_angle=dH)[0])
        ros.remove(probe.node)
    finally:
        code, err = stop(proc, signal.SIGINT)
    assert code == 0, err
    said = [line for line in err.splitlines() if 'no --params-file given: the default car, '
            in line]
    assert len(said) == 1, err
    used = pathlib.Path(said[0].split('the default car, ', 1)[1].strip())
    assert used.name == 'default.yaml' and used.is_file()
    assert used.read_bytes() == (CONFIG / 'default.yaml').read_bytes()
