"""The pytest plugin (vehicle_sim.testing) as a user gets it: from a throwaway project that
only has vehicle_sim installed, from the shipped example, and its in-process fixture."""
from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import textwrap

import pytest

from conftest import ROOT

pytest.importorskip('rclpy')

CONTROLLER = '''
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64

GAIN = {gain}   # rad of steering-wheel angle per m of lateral offset


class OffsetController(Node):
    """Steers back to the path from lateral_offset and heading_error, once per period."""

    def __init__(self, **kwargs):
        super().__init__('offset_controller', **kwargs)
        self.pub = self.create_publisher(Float64, 'steering_wheel_angle_cmd', QoSProfile(depth=100))
        self.got = {{}}
        for name in ('lateral_offset', 'heading_error'):
            self.create_subscription(Float64, name, self.on(name), QoSProfile(depth=100))
        self.periods = 0

    def on(self, name):
        def callback(msg):
            self.got[name] = msg.data
            if len(self.got) == 2:
                e, self.got = self.got, {{}}
                self.periods += 1
                cmd = -(GAIN * e['lateral_offset'] + 7.0 * e['heading_error'])
                self.pub.publish(Float64(data=max(-9.0, min(9.0, cmd))))
        return callback
'''

TEST = '''
from my_controller import OffsetController
from vehicle_sim.testing import read_bag, wait_for


def test_the_car_returns_to_the_path(vehicle_sim_node):
    # a straight path 1 m to the left of the start: the controller must steer onto it
    sim = vehicle_sim_node(overrides={'simulation.sync': 'lockstep', 'real_time_factor': 0.0,
                                      'reference_path.points': [-10.0, 1.0, 5000.0, 1.0]})
    ctl = OffsetController(context=sim.ros.context)
    sim.ros.add(ctl)
    wait_for(lambda: ctl.periods >= 1500, 120.0, '15 s of simulation')
    sim.stop()
    t, cols = read_bag(sim.bag, ['/lateral_offset'])['/lateral_offset']
    late = cols['data'][t > 10.0]
    assert cols['data'][0] == -1.0
    assert abs(late).max() < 0.01, f'still {abs(late).max():.3f} m off the path after 10 s'
'''


def run_project(tmp_path: pathlib.Path, gain: float) -> subprocess.CompletedProcess:
    project = tmp_path / f'project_{gain:+g}'
    project.mkdir()
    (project / 'my_controller.py').write_text(CONTROLLER.format(gain=gain))
    (project / 'test_my_controller.py').write_text(TEST)
    env = {k: v for k, v in os.environ.items() if k not in ('PYTHONPATH', 'ROS_DOMAIN_ID')}
    return subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                           '--vehicle-sim-keep-bags', str(project / 'kept')],
                          cwd=project, env=env, capture_output=True, text=True, timeout=600)


def test_a_throwaway_project_passes_with_a_stable_controller_and_fails_with_an_unstable_one(
        tmp_path):
    good = run_project(tmp_path, 0.5)
    assert good.returncode == 0, good.stdout[-3000:] + good.stderr[-2000:]
    assert '1 passed' in good.stdout
    assert not (tmp_path / 'project_+0.5' / 'kept').exists()      # passed: no bag kept
    bad = run_project(tmp_path, -0.5)
    assert bad.returncode == 1, bad.stdout[-3000:]
    assert 'off the path after 10 s' in bad.stdout
    kept = list((tmp_path / 'project_-0.5' / 'kept').glob('*/run/*.mcap'))
    assert kept, 'the failed test kept no bag'
    assert 'bag kept:' in bad.stdout


def test_the_lane_keeping_example_passes():
    env = {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}
    run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                          str(ROOT / 'examples' / 'lane_keeping')], cwd=ROOT / 'examples',
                         env=env, capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert '4 passed' in run.stdout


def test_the_in_process_fixture_steps_exactly_the_answered_periods(vehicle_sim_inprocess):
    from vehicle_sim.testing import PeriodController, wait_for
    sim = vehicle_sim_inprocess(overrides={'simulation.sync': 'lockstep', 'real_time_factor': 0.0,
                                           'simulation.lockstep_timeout': 30.0})
    ctl = PeriodController(sim.ros, 'inproc_ctl', ['yaw_rate'],
                           lambda m: {'steering_wheel_angle_cmd': 0.05},
                           ['steering_wheel_angle_cmd'], periods=200)
    wait_for(lambda: ctl.answered >= 200, 60.0, '200 periods')
    wait_for(lambda: sim.session.k == 2000, 10.0, 'the last period')
    import time
    time.sleep(0.5)
    assert sim.session.k == 2000        # waits for the answer to period 200, does not run on
    assert sim.stop() == 0


def test_the_helpers_steady_state_sim_time_and_step_response_kpis(vehicle_sim_node):
    """A 0.01 rad step answered to period 0 (applied at step 1, t = 1 ms) in lockstep: the
    steady yaw rate is the closed form 5.45, the KPIs on the bag those of analysis.step_response
    (the offline model, step at t = 0) shifted by the 1 ms."""
    from conftest import CONFIG, steady_state
    from vehicle_sim import analysis, params
    from vehicle_sim.testing import (PeriodController, step_response_kpis, wait_for,
                                     wait_for_sim_time, wait_for_steady_state)
    p = params.load(str(CONFIG / 'analytic.yaml'))
    v = p.simulation.initial_speed
    sim = vehicle_sim_node(params_file=CONFIG / 'analytic.yaml', overrides={
        'simulation.sync': 'lockstep', 'real_time_factor': 0.0, 'command_timeout': 0.0})
    PeriodController(sim.ros, 'stepper', ['yaw_rate'],
                     lambda m: {'steering_wheel_angle_cmd': 0.01}, ['steering_wheel_angle_cmd'])
    assert wait_for_sim_time(sim.ros, 1.0) >= 1.0
    yaw = wait_for_steady_state(sim.ros, 'yaw_rate', tolerance=1e-9, window=1.0)
    expected_yaw = steady_state(p, v, sw_angle=0.01)[0]
    assert yaw == pytest.approx(expected_yaw, rel=1e-6)
    assert sim.stop() == 0
    kpis = step_response_kpis(sim.bag, step_time=0.0015)
    ref = analysis.step_response(p, v, amplitude=0.01)
    # the bag has 100 Hz samples (crossings interpolated over 10 ms), the reference 1 kHz
    assert kpis.response_time_63 == pytest.approx(ref.response_time_63, abs=2e-3)
    assert kpis.response_time_90 == pytest.approx(ref.response_time_90, abs=2e-3)
    assert kpis.yaw_rate_steady == pytest.approx(expected_yaw, rel=1e-6)
    if ref.peak_time is not None:
        assert kpis.peak_time == pytest.approx(ref.peak_time, abs=3e-3)
        assert kpis.overshoot == pytest.approx(ref.overshoot, abs=2e-3)
