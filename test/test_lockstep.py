"""Lockstep stepping (issue 11): the bookkeeping class, its parameters, and the node over DDS.

The node tests run the installed vehicle_sim_node as a subprocess through the pytest plugin's
fixture (vehicle_sim.testing), with controllers in this process."""
from __future__ import annotations

import threading
import time

import pytest

from vehicle_sim import params
from vehicle_sim.lockstep import Lockstep
from vehicle_sim.params import ParameterError

from conftest import CONFIG

P = params.load(str(CONFIG / 'default.yaml'))


def test_a_period_is_answered_only_when_every_declared_topic_delivered():
    ls = Lockstep(['steering_wheel_angle_cmd', 'speed_cmd'], timeout=1.0)
    assert ls.apply_step() is None            # before the first period: the next boundary
    ls.begin(10)
    assert ls.apply_step() == 11              # answers act from the boundary after K
    ls.answered('steering_wheel_angle_cmd')
    ls.answered('disturbance')                # not declared: does not count
    assert ls.missing() == ['speed_cmd']
    assert ls.wait(0.01) == ['speed_cmd']     # times out
    threading.Timer(0.05, ls.answered, ('speed_cmd',)).start()
    t0 = time.monotonic()
    assert ls.wait(5.0) == []
    assert time.monotonic() - t0 < 4.0        # woken by the answer, not by the timeout
    ls.begin(20)
    assert ls.missing() == ['steering_wheel_angle_cmd', 'speed_cmd']


def test_a_timeout_is_counted_and_described_in_one_line():
    ls = Lockstep(['steering_wheel_angle_cmd'], timeout=0.5)
    ls.begin(0)
    text = ls.timed_out(ls.wait(0.0), lambda t: '/' + t, 1.25)
    assert '\n' not in text and '/steering_wheel_angle_cmd' in text and '1.250000 s' in text
    assert ls.timeouts == 1 and ls.fresh_timeouts() == 1 and ls.fresh_timeouts() == 0
    assert ls.diagnostics()['lockstep_timeouts'] == '1'


def test_wake_ends_a_wait_early():
    ls = Lockstep(['speed_cmd'], timeout=10.0)
    ls.begin(0)
    threading.Timer(0.05, ls.wake).start()
    t0 = time.monotonic()
    assert ls.wait(5.0) == ['speed_cmd']
    assert time.monotonic() - t0 < 4.0


def test_stepping_parameters_are_validated_with_one_line_errors():
    assert P.simulation.sync == 'realtime'
    assert P.simulation.lockstep_topics == ('steering_wheel_angle_cmd',)
    p = P.replace(**{'simulation.sync': 'lockstep', 'simulation.control_rate_hz': 50.0,
                     'simulation.lockstep_topics': ['steering_wheel_torque_cmd', 'speed_cmd']})
    assert p.simulation.lockstep_topics == ('steering_wheel_torque_cmd', 'speed_cmd')
    for change, words in (({'simulation.sync': 'fast'}, "'simulation.sync'"),
                          ({'simulation.lockstep_topics': ['yaw_rate']}, "'yaw_rate'"),
                          ({'simulation.lockstep_topics': ['speed_cmd', 'speed_cmd']}, 'twice'),
                          ({'simulation.lockstep_topics': [1.0]}, 'list of strings'),
                          ({'simulation.sync': 'lockstep', 'simulation.lockstep_topics': []},
                           'at least one'),
                          ({'simulation.control_rate_hz': 30.0}, 'must divide publish_rate_hz'),
                          ({'simulation.lockstep_timeout': 0.0}, 'lockstep_timeout')):
        with pytest.raises(ParameterError) as err:
            P.replace(**change)
        assert words in str(err.value) and '\n' not in str(err.value)


def test_the_lockstep_topics_are_the_session_command_topics():
    from vehicle_sim.session import COMMAND_TOPICS
    assert params.LOCKSTEP_TOPICS == tuple(COMMAND_TOPICS)
