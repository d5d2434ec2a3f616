"""vehicle_sim_bag check: re-simulation from the bag alone, pass on consistent bags, fail on
tampered ones, clean errors on bags it cannot check."""
from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from helpers_bag import (F64, cdr_float64, default_params, params_yaml, simulated_bag,
                         step_commands)
from vehicle_sim import model
from vehicle_sim.bags.check import RTOL, check
from vehicle_sim.bags.cli import main
from vehicle_sim.bags.reader import BagError, BagReader
from vehicle_sim.bags.writer import Recorder

ROOT = pathlib.Path(__file__).resolve().parents[2]


def checked_bit_for_bit(bag, expected_signals):
    """check(bag): every signal re-simulated with error exactly 0, expected_signals among them;
    returns {signal name: peak}."""
    result = check(bag)
    assert result.ok, [(x.name, x.max_error) for x in result.signals if not x.ok]
    assert set(expected_signals) <= {x.name for x in result.signals}
    assert all(x.max_error == 0.0 for x in result.signals)
    return {x.name: x.peak for x in result.signals}


def run_cli(*args):
    return subprocess.run([sys.executable, '-m', 'vehicle_sim.bags.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)


def test_check_passes_on_a_bag_built_from_the_simulator(tmp_path, capsys):
    simulated_bag(str(tmp_path / 'ok'), seconds=3.0)
    assert main(['check', str(tmp_path / 'ok')]) == 0
    out = capsys.readouterr().out
    for name in ('/yaw_rate', '/sideslip_angle', '/steering_wheel_torque',
                 '/steering_wheel_angle', '/lateral_acceleration'):
        line = next(ln for ln in out.splitlines() if ln.startswith(name + ' '))
        assert line.split()[1] == '301' and line.split()[2] == '0' and line.endswith('ok')
    assert 'identical: 5/5 signals' in out


def test_check_fails_on_a_tampered_sample(tmp_path, capsys):
    def tamper(name, k, v):
        return v * (1 + 1e-7) if name == 'yaw_rate' and k == 1500 else v
    simulated_bag(str(tmp_path / 'bad'), seconds=3.0, tamper=tamper)
    assert main(['check', str(tmp_path / 'bad')]) == 1
    out = capsys.readouterr().out
    yaw = next(ln for ln in out.splitlines() if ln.startswith('/yaw_rate '))
    assert yaw.endswith('MISMATCH')
    assert next(ln for ln in out.splitlines() if ln.startswith('/sideslip_angle ')).endswith('ok')
    assert 'MISMATCH: 4/5 signals' in out
    # a looser, documented tolerance accepts it
    assert main(['check', str(tmp_path / 'bad'), '--rtol', '1e-6']) == 0


def test_check_fails_when_the_recorded_parameters_are_not_the_ones_simulated(tmp_path):
    simulated_bag(str(tmp_path / 'p'), seconds=2.0)
    # same outputs, but claim a heavier car in the metadata
    from vehicle_sim.bags.reader import BagReader
    with BagReader(str(tmp_path / 'p')) as bag:
        tabs = bag.tables(list(bag.topics))
        head = dict(bag.metadata_named('vehicle_sim')[0])
    head['params_yaml'] = params_yaml(default_params(**{'vehicle.mass': 1750.0}))
    rec = Recorder(str(tmp_path / 'p2'))
    rec.write_metadata('vehicle_sim', head)
    from helpers_bag import cdr_float64_array
    for topic, tab in tabs.items():
        for i, t in enumerate(tab.times.tolist()):
            if tab.type == F64:
                rec.write(topic, F64, cdr_float64(float(tab.columns['data'][i])), t)
            else:
                rec.write(topic, tab.type, cdr_float64_array(
                    [tab.columns[f'data[{j}]'][i] for j in range(1 + model.NU)]), t)
    rec.close()
    with BagReader(str(tmp_path / 'p2')) as bag:
        result = check(bag)
    assert not result.ok
    assert {s.name for s in result.signals if not s.ok} >= {'/yaw_rate', '/sideslip_angle'}


def test_check_handles_irregular_output_stamps(tmp_path):
    """Outputs at uneven steps (e.g. a publish rate change) are re-simulated step by step."""
    p = default_params()
    sim = model.Simulator(p)
    rec = Recorder(str(tmp_path / 'irr'))
    rec.write_metadata('vehicle_sim', {'params_yaml': params_yaml(p),
                                       'initial_state': json.dumps(sim.x.tolist()),
                                       'start_step': '0', 'physics_rate_hz': '1000.0'})
    from helpers_bag import cdr_float64_array
    sim.set_inputs(steering_wheel_angle=0.3, speed=20.0)
    rec.write('/applied_inputs', 'std_msgs/msg/Float64MultiArray',
              cdr_float64_array([0, *sim.u]), 0)
    k = 0
    for nxt in (0, 3, 7, 20, 21, 50, 130, 131, 132, 400):
        sim.advance(nxt - k)
        k = nxt
        rec.write('/yaw_rate', F64, cdr_float64(sim.output('yaw_rate')), k * 1_000_000)
    rec.close()
    with BagReader(str(tmp_path / 'irr')) as bag:
        result = check(bag)
    assert result.ok and result.signals[0].max_error == 0.0


def test_check_of_a_session_run_with_parameter_change_and_reset(tmp_path):
    pytest.importorskip('rclpy')
    from vehicle_sim.ros.messages import Codec
    from vehicle_sim.session import Session
    rec = Recorder(str(tmp_path / 's'))
    s = Session(default_params(), codec=Codec(), recorder=rec)
    s.submit('speed_cmd', 22.0, at_step=0)
    s.submit('steering_wheel_angle_cmd', 0.5, at_step=500)
    s.run_to(1500)
    assert s.set_params({'vehicle.mass': 1900.0, 'publish_rate_hz': 50.0}) is None
    s.run_to(2500)
    s.submit('steering_wheel_torque_cmd', 0.0)
    s.run_to(3000)
    s.request_reset()
    s.run_to(3300)
    s.submit('steering_wheel_angle_cmd', -0.2)
    s.submit('disturbance', (500.0, 100.0))
    s.run_to(4000)
    rec.close()
    with BagReader(str(tmp_path / 's')) as bag:
        assert len(bag.metadata_named('vehicle_sim.params_change')) == 1
        assert len(bag.metadata_named('vehicle_sim.reset')) == 1
        checked_bit_for_bit(bag, {'/yaw_rate', '/odom pose.pose.position.x',
                                  '/imu linear_acceleration.y',
                                  '/steering/joint_states effort[1]', '/odom header.stamp'})


def test_check_of_a_session_run_with_the_eps_motor_and_hands_on_driver(tmp_path):
    """The EPS motor command (with dead time, lag and rate limit, whose discrete
    states are part of x), the hands-on driver and the four stamped JointState outputs
    re-simulate bit for bit, across a parameter change and a reset."""
    pytest.importorskip('rclpy')
    from vehicle_sim.ros.messages import Codec
    from vehicle_sim.session import Session
    p = default_params(**{'steering.model': 'complex', 'steering.eps_dead_time_steps': 3.0,
                          'steering.eps_bandwidth': 30.0, 'steering.eps_max_torque_rate': 200.0,
                          'steering.driver_model': 'hands_on'})
    rec = Recorder(str(tmp_path / 'eps'))
    s = Session(p, codec=Codec(), recorder=rec)
    s.submit('steering_wheel_torque_cmd', 0.0, at_step=0)        # the hands-on driver holds
    s.submit('eps_motor_torque_cmd', 0.3, at_step=200)           # lane-keeping overlay
    s.run_to(1200)
    s.submit('eps_motor_torque_cmd', -0.2)
    s.run_to(1800)
    assert s.set_params({'steering.assist_source': 'external', 'steering.eps_type': 'rack',
                         'steering.eps_ratio': 2500.0}) is None
    s.run_to(2500)
    s.request_reset()                                   # the motor's register starts empty
    s.run_to(2600)
    s.submit('eps_motor_torque_cmd', 0.1)
    s.submit('steering_wheel_angle_cmd', 0.05)
    s.run_to(3200)
    rec.close()
    with BagReader(str(tmp_path / 'eps')) as bag:
        peak = checked_bit_for_bit(bag, {
            '/torsion_bar_torque effort[0]', '/torsion_bar_torque position[0]',
            '/motor_torque effort[0]', '/motor_torque velocity[0]', '/rack_force effort[0]',
            '/rack_force position[0]', '/steering_wheel_rate velocity[0]',
            '/steering_wheel_rate effort[0]', '/motor_torque header.stamp'})
    assert peak['/motor_torque effort[0]'] > 0.1          # the motor did act


def test_check_of_a_steer_by_wire_session_run(tmp_path):
    """Steer-by-wire: the rack reference's and the feedback actuator's registers and the
    rack loop re-simulate bit for bit, with the new signals and a switch back to mechanical."""
    pytest.importorskip('rclpy')
    from vehicle_sim.ros.messages import Codec
    from vehicle_sim.session import Session
    p = default_params(**{'steering.system': 'steer_by_wire',
                          'steering.rack_actuator_dead_time_steps': 4.0,
                          'steering.rack_actuator_max_rate': 0.3,
                          'steering.feedback_dead_time_steps': 2.0,
                          'steering.feedback_bandwidth': 20.0})
    rec = Recorder(str(tmp_path / 'sbw'))
    s = Session(p, codec=Codec(), recorder=rec)
    s.submit('steering_wheel_torque_cmd', 0.0, at_step=0)
    s.submit('road_wheel_angle_cmd', 0.01, at_step=100)
    s.run_to(800)
    s.submit('feedback_torque_cmd', -1.5)
    s.submit('road_wheel_angle_cmd', -0.004)
    s.run_to(1600)
    assert s.set_params({'steering.system': 'mechanical'}) is None
    s.run_to(2200)
    rec.close()
    with BagReader(str(tmp_path / 'sbw')) as bag:
        peak = checked_bit_for_bit(bag, {
            '/steering/rack_actuator_force', '/steering/road_wheel_angle_reference',
            '/steering/feedback_torque', '/rack_force effort[0]'})
    assert peak['/steering/rack_actuator_force'] > 10.0 and peak['/steering/feedback_torque'] > 1.0


def _bag_of_an_older_model(path, n_inputs, n_states, **inputs):
    """A bag as an older model version wrote it: its applied_inputs record holds n_inputs
    inputs, its initial state n_states states; yaw rate recorded for 1 s."""
    p = default_params()
    sim = model.Simulator(p)
    rec = Recorder(path)
    rec.write_metadata('vehicle_sim', {'params_yaml': params_yaml(p),
                                       'initial_state': json.dumps(sim.x[:n_states].tolist()),
                                       'start_step': '0', 'physics_rate_hz': '1000.0'})
    from helpers_bag import cdr_float64_array
    sim.set_inputs(**inputs)
    rec.write('/applied_inputs', 'std_msgs/msg/Float64MultiArray',
              cdr_float64_array([0, *sim.u[:n_inputs]]), 0)
    for k in range(0, 1001, 10):
        rec.write('/yaw_rate', F64, cdr_float64(sim.output('yaw_rate')), k * 1_000_000)
        sim.advance(10)
    rec.close()
    with BagReader(path) as bag:
        return check(bag)


def test_check_of_a_bag_from_before_the_eps_motor(tmp_path):
    """A bag of the previous model version (7 inputs per applied_inputs record, 19 states)
    re-simulates with the motor command and states at 0."""
    result = _bag_of_an_older_model(str(tmp_path / 'old'), model.NU_BEFORE_EPS, model.NX_RK,
                                    steering_wheel_angle=0.2)
    assert result.ok and result.signals[0].max_error == 0.0 and result.signals[0].peak > 0.01


def test_check_of_a_bag_from_before_coasting(tmp_path):
    """A bag of the model version before coasting (10 inputs per applied_inputs record: no
    U_COAST) re-simulates with the speed law, U_COAST 0: a speed command below the speed the
    car runs at slows it as the speed law does."""
    assert model.NU_BEFORE_COAST == model.U_COAST < model.NU_BEFORE_LON
    result = _bag_of_an_older_model(str(tmp_path / 'old'), model.NU_BEFORE_COAST, model.NX,
                                    steering_wheel_angle=0.2, speed=15.0)
    assert result.ok and result.signals[0].max_error == 0.0 and result.signals[0].peak > 0.01


def test_check_of_a_bag_from_before_the_force_model(tmp_path):
    """A bag of the model version before the force longitudinal model (11 inputs per
    applied_inputs record, the states up to X_LON) re-simulates with its speed law: the
    force model's inputs (all appended after U_COAST) and states at 0."""
    assert model.NU_BEFORE_LON == model.U_COAST + 1 == model.U_DRIVE_TORQUE
    assert model.U_LON_SOURCE == model.NU - 1 and model.X_LON + model.NX_LON == model.NX
    result = _bag_of_an_older_model(str(tmp_path / 'old'), model.NU_BEFORE_LON, model.X_LON,
                                    steering_wheel_angle=0.2, speed=15.0)
    assert result.ok and result.signals[0].max_error == 0.0 and result.signals[0].peak > 0.01


@pytest.mark.slow
def test_check_of_an_offline_manoeuvre_run(tmp_path):
    """The manoeuvre engineer's offline runner writes bags that check re-simulates exactly."""
    pytest.importorskip('rclpy')
    r = subprocess.run([sys.executable, '-m', 'vehicle_sim.ros.maneuver', 'step_steer',
                        '--amplitude-deg', '30', '--speed-kmh', '80', '--duration', '3',
                        '--offline', '--params', str(ROOT / 'config' / 'default.yaml'),
                        '-o', str(tmp_path / 'off')],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    # the runner's options are part of its interface (docs/maneuvers.md): a changed option is a
    # regression to fail on, not a reason to skip
    assert r.returncode == 0, r.stderr
    c = run_cli('check', tmp_path / 'off')
    assert c.returncode == 0, c.stdout + c.stderr
    assert 'identical' in c.stdout


@pytest.mark.slow
def test_check_plot(tmp_path):
    pytest.importorskip('matplotlib')
    simulated_bag(str(tmp_path / 'pl'), seconds=1.0)
    assert main(['check', str(tmp_path / 'pl'), '--plot', str(tmp_path / 'o.png')]) == 0
    assert (tmp_path / 'o.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.slow
def test_check_refuses_bags_it_cannot_resimulate(tmp_path):
    # not a vehicle_sim bag
    rec = Recorder(str(tmp_path / 'plain'))
    rec.write('/yaw_rate', F64, cdr_float64(1.0), 0)
    rec.close()
    r = run_cli('check', tmp_path / 'plain')
    assert r.returncode == 2 and 'not a vehicle_sim bag' in r.stderr
    assert 'Traceback' not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    # no command stream
    simulated_bag(str(tmp_path / 'noin'), seconds=0.5, write_inputs=False)
    r = run_cli('check', tmp_path / 'noin')
    assert r.returncode == 2 and 'applied_inputs' in r.stderr
    assert 'Traceback' not in r.stderr


def test_check_of_a_long_bag_resimulates_every_step_and_sample(tmp_path):
    """A 2-minute 100 Hz bag: every one of its 120000 physics steps re-simulated from the 300
    recorded input changes (an angle or torque command every 0.4 s), every 100 Hz sample of
    each signal (12001) compared, all identical. How long it takes is bench/bag.py's (a
    10-minute bag), not a test's: a wall-clock bound fails on a loaded machine, not on a bug."""
    info = simulated_bag(str(tmp_path / 'long'), seconds=120.0)
    with BagReader(str(tmp_path / 'long')) as bag:
        result = check(bag)
    assert result.ok and result.steps == info['steps'] == 120000
    assert result.input_changes == len(step_commands(120000)) == 300
    assert len(result.signals) == 5
    for sig in result.signals:
        assert len(sig.times) == 12001 and sig.max_error == 0.0, sig.name
    assert RTOL == 1e-9


def test_check_of_a_split_bag(tmp_path):
    simulated_bag(str(tmp_path / 'split'), seconds=3.0, split_duration=0.7)
    with BagReader(str(tmp_path / 'split')) as bag:
        assert len(bag.files) >= 4
        result = check(bag)
    assert result.ok and all(s.max_error == 0.0 for s in result.signals)
    assert len(result.signals[0].times) == 301
