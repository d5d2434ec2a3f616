"""vehicle_sim_maneuver: options, offline runs into bags, and live runs against the node.

Expected values come from conftest.steady_state (closed forms derived in the tests) and from the
profiles worked out by hand; the CLI itself uses vehicle_sim.analysis for its summary.

Tolerances: the default car (simple steering level, no friction) settles to its exact linear
equilibrium (an RK4 fixed point of a linear system is the exact one); the slowest mode at 80 km/h
(yaw, time constant ~0.1 s; steering 7 Hz with D 0.83) has decayed by far more than 1e-6 in the
3 s steady tail, so 1e-5 relative is a safe bound for offline bags. The live summary prints six
significant digits (5e-6 relative), so it is checked to 1e-4.
"""
import math
import os
import pathlib
import signal
import subprocess
import sys

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import steady_state
from vehicle_sim import params
from vehicle_sim.ros import maneuver

ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULT = str(ROOT / 'config' / 'default.yaml')
BIN = pathlib.Path(sys.executable).parent
V80 = 80 / 3.6
DEG = math.pi / 180
OFFLINE_REL = 1e-5
LIVE_REL = 1e-4


def read_bag(bag: pathlib.Path):
    """{topic: [(log_time_ns, decoded)]} and {metadata name: dict} of the bag's MCAP files."""
    topics, metadata = {}, {}
    for path in sorted(bag.glob('*.mcap')):
        with open(path, 'rb') as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for _, channel, message, decoded in reader.iter_decoded_messages():
                topics.setdefault(channel.topic, []).append((message.log_time, decoded))
            fh.seek(0)
            for record in make_reader(fh).iter_metadata():
                metadata[record.name] = record.metadata
    return topics, metadata


def last(topics, name):
    return topics[name][-1][1].data


def run_main(argv, capsys):
    rc = maneuver.main(['vehicle_sim_maneuver', *argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize('argv, words', [
    (['step_steer', '--speed-kmh', '80'], "option 'amplitude' [rad] is required"),
    (['step_steer', '--speed-kmh', '80', '--amplitude-deg', '3', '--mode', 'torque'],
     '--amplitude-deg is for angle mode'),
    (['step_steer', '--speed-kmh', '80', '--amplitude', 'x'], "invalid float value: 'x'"),
    (['step_steer', '--speed', '20', '--amplitude', 'nan'], "'amplitude' must be finite"),
    (['slalom'], "invalid choice: 'slalom'"),
    (['hold', '--speed', '20', '--amplitude', '0.1', '--offline'], '--offline needs --params'),
    (['hold', '--speed', '20', '--amplitude', '0.1', '--params', '/nonexistent.yaml'],
     '/nonexistent.yaml: cannot read params file'),
    (['hold', '--speed', '20', '--amplitude', '0.1', '--publish-rate-hz', '0'],
     '--publish-rate-hz = 0 must be > 0'),
    (['hold', '--speed-kmh', '400', '--amplitude', '0.1'],
     "option 'speed' = 111.111 m/s is above the simulator's 100 m/s"),
    (['hold', '--speed', '20', '--amplitude', '0.1', '-o', 'bag'], '-o BAG is for --offline'),
])
def test_bad_options_give_one_line_and_exit_2(argv, words, capsys):
    rc, out, err = run_main(argv, capsys)
    assert rc == 2
    assert err.count('\n') == 1 and words in err, err


def test_offline_step_steer_bag_matches_closed_forms(tmp_path, capsys):
    bag = tmp_path / 'step'
    rc, out, err = run_main(['step_steer', '--speed-kmh', '80', '--amplitude-deg', '30',
                             '--offline', '--params', DEFAULT, '-o', str(bag)], capsys)
    assert rc == 0, err
    topics, metadata = read_bag(bag)
    assert (bag / 'metadata.yaml').is_file()
    p = params.load(DEFAULT)
    yaw_rate, beta, _, torque = steady_state(p, V80, sw_angle=30 * DEG)
    assert last(topics, '/yaw_rate') == pytest.approx(yaw_rate, rel=OFFLINE_REL)
    assert last(topics, '/sideslip_angle') == pytest.approx(beta, rel=OFFLINE_REL)
    assert last(topics, '/steering_wheel_torque') == pytest.approx(torque, rel=OFFLINE_REL)
    # the commands as recorded: 100 Hz, speed 80 km/h; the car starts at 80 km/h
    # (default.yaml), so the profile starts at t = 0 and the 500 deg/s ramp from t = 1 s
    # is at 15 deg at t = 1.03 s and at 30 deg from 1.06 s on
    angle = dict(topics['/steering_wheel_angle_cmd'])
    assert angle[1_030_000_000].data == pytest.approx(15 * DEG, abs=1e-12)
    assert angle[1_060_000_000].data == pytest.approx(30 * DEG, abs=1e-12)
    assert angle[990_000_000].data == 0.0
    assert sorted(angle)[:3] == [0, 10_000_000, 20_000_000]
    assert {m.data for _, m in topics['/speed_cmd']} == {V80}
    # the steady tail: 3 s after the command shows at the 10 ms tick after the ramp's end
    assert sorted(angle)[-1] == pytest.approx(1.07e9 + 3e9, abs=1e3)
    assert metadata['vehicle_sim']['start_step'] == '0'
    assert 'yaw_rate' in out and 'closed form' in out


def test_offline_torque_step_gives_the_matching_steering_wheel_angle(tmp_path, capsys):
    bag = tmp_path / 'torque'
    rc, _, err = run_main(['step_steer', '--speed-kmh', '80', '--mode', 'torque',
                           '--amplitude', '2.0', '--offline', '--params', DEFAULT,
                           '-o', str(bag)], capsys)
    assert rc == 0, err
    topics, _ = read_bag(bag)
    yaw_rate, beta, sw_angle, _ = steady_state(params.load(DEFAULT), V80, sw_torque=2.0)
    assert last(topics, '/steering_wheel_angle') == pytest.approx(sw_angle, rel=OFFLINE_REL)
    assert last(topics, '/yaw_rate') == pytest.approx(yaw_rate, rel=OFFLINE_REL)
    assert last(topics, '/steering_wheel_torque') == 2.0     # the driver torque, as commanded
    # 100 N m/s default torque rate: 1 N m at t = 1.01 s
    torque = dict(topics['/steering_wheel_torque_cmd'])
    assert torque[1_010_000_000].data == pytest.approx(1.0, abs=1e-12)
    assert '/steering_wheel_angle_cmd' not in topics


def test_offline_release_switches_to_free_control(tmp_path, capsys):
    bag = tmp_path / 'release'
    rc, _, err = run_main(['release', '--speed-kmh', '80', '--amplitude-deg', '20',
                           '--release-time', '2', '--duration', '2.5', '--offline',
                           '--params', DEFAULT, '-o', str(bag)], capsys)
    assert rc == 0, err
    topics, _ = read_bag(bag)
    angle = dict(topics['/steering_wheel_angle_cmd'])
    torque = dict(topics['/steering_wheel_torque_cmd'])
    assert max(angle) == 1_990_000_000 and min(torque) == 2_000_000_000
    assert {m.data for m in torque.values()} == {0.0}
    # free control: the driver torque output is 0 from the release on
    wheel_torque = [(t, m.data) for t, m in topics['/steering_wheel_torque'] if t >= 2e9]
    assert wheel_torque and all(v == 0.0 for _, v in wheel_torque)


def test_offline_at_standstill_prints_no_closed_forms(tmp_path, capsys):
    # below vehicle.kinematic_speed the simulator blends in the kinematic model: the linear
    # closed forms (and their 1/v terms) do not apply
    rc, out, _ = run_main(['hold', '--speed', '0', '--amplitude', '0.1', '--duration', '0.5',
                           '--offline', '--params', DEFAULT, '-o', str(tmp_path / 'b')], capsys)
    assert rc == 0
    header = next(line for line in out.splitlines() if line.startswith('signal'))
    assert 'no closed forms' in out and header.split() == ['signal', 'simulated']


def test_offline_refuses_an_existing_bag(tmp_path, capsys):
    argv = ['hold', '--speed-kmh', '80', '--amplitude', '0.01', '--duration', '0.1',
            '--offline', '--params', DEFAULT, '-o', str(tmp_path / 'b')]
    assert run_main(argv, capsys)[0] == 0
    rc, _, err = run_main(argv, capsys)
    assert rc == 2 and err.count('\n') == 1 and 'already holds a bag' in err


# ----- live, against the installed node executable ------------------------------------------

def start_node(*ros_args):
    return subprocess.Popen(
        [str(BIN / 'vehicle_sim_node'), '--ros-args', '--params-file', DEFAULT, *ros_args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=os.environ.copy())


def stop_node(node):
    node.send_signal(signal.SIGINT)
    try:
        return node.wait(timeout=20)
    except subprocess.TimeoutExpired:
        node.kill()
        node.wait()
        raise


def run_cli(*argv):
    return subprocess.run([str(BIN / 'vehicle_sim_maneuver'), *argv], capture_output=True,
                          text=True, timeout=120, env=os.environ.copy())


def simulated(summary: str) -> dict:
    """signal name -> the 'simulated' column of the CLI's summary rows 'name [unit]  value ...'."""
    rows = {}
    for line in summary.splitlines():
        if ' [' in line and ']' in line:
            name, rest = line.split(' [', 1)
            rows[name] = float(rest.split(']', 1)[1].split()[0])
    return rows


def test_live_step_steer_in_sim_time_at_real_time_factor_0():
    node = start_node('-p', 'real_time_factor:=0.0')
    try:
        result = run_cli('step_steer', '--speed-kmh', '80', '--amplitude-deg', '30',
                         '--params', DEFAULT)
    finally:
        assert stop_node(node) == 0
    assert result.returncode == 0, result.stderr
    assert 'simulation time (/clock)' in result.stderr
    values = simulated(result.stdout)
    yaw_rate, beta, _, torque = steady_state(params.load(DEFAULT), V80, sw_angle=30 * DEG)
    assert values['yaw_rate'] == pytest.approx(yaw_rate, rel=LIVE_REL)
    assert values['sideslip_angle'] == pytest.approx(beta, rel=LIVE_REL)
    assert values['steering_wheel_torque'] == pytest.approx(torque, rel=LIVE_REL)


def test_live_torque_hold_in_wall_time_without_clock_in_a_namespace():
    node = start_node('-p', 'publish_clock:=false', '-r', '__ns:=/car1')
    try:
        result = run_cli('hold', '--speed-kmh', '80', '--mode', 'torque', '--amplitude', '1.5',
                         '--duration', '3', '--params', DEFAULT, '--ros-args', '-r',
                         '__ns:=/car1')
    finally:
        assert stop_node(node) == 0
    assert result.returncode == 0, result.stderr
    assert 'wall-clock time' in result.stderr
    values = simulated(result.stdout)
    _, _, sw_angle, _ = steady_state(params.load(DEFAULT), V80, sw_torque=1.5)
    assert values['steering_wheel_angle'] == pytest.approx(sw_angle, rel=LIVE_REL)
    assert values['steering_wheel_torque'] == 1.5


def test_live_without_a_simulator_times_out_with_exit_1():
    result = run_cli('hold', '--speed', '10', '--amplitude', '0.1', '--wait-timeout', '1',
                     '--ros-args', '-r', '__ns:=/nobody_here')
    assert result.returncode == 1
    assert result.stderr.strip() == ('vehicle_sim_maneuver: error: no simulator seen '
                                     '(/nobody_here/odom) for 1 s')
