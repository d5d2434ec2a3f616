"""Lockstep stepping: the bookkeeping class, its parameters, and the node over DDS.

The node tests run the installed vehicle_sim_node as a subprocess through the pytest plugin's
fixture (vehicle_sim.testing), with controllers in this process."""
from __future__ import annotations

import threading
import time

import pytest

from vehicle_sim import params
from vehicle_sim.ros.lockstep import Lockstep
from vehicle_sim.params import ParameterError

from conftest import CONFIG

P = params.load(str(CONFIG / 'default.yaml'))


def wait_elsewhere(ls: Lockstep) -> list[str]:
    """ls.wait(1e6 s) in a thread; what it returned. A wait that long ends only when woken (an
    answer or wake()), so the result says it was; the join's 60 s only keeps a broken wake-up
    from hanging the suite (it is no speed bound: a woken wait takes microseconds)."""
    got = []
    th = threading.Thread(target=lambda: got.append(ls.wait(1e6)), daemon=True)
    th.start()
    th.join(60.0)
    assert not th.is_alive(), 'the wait was not woken'
    return got[0]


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
    assert wait_elsewhere(ls) == []           # woken by the answer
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
    assert wait_elsewhere(ls) == ['speed_cmd']    # woken, still unanswered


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
    from vehicle_sim.topics import COMMAND_TOPICS
    assert params.LOCKSTEP_TOPICS == tuple(COMMAND_TOPICS)


# --------------------------------------------------------------------------------------------
# The node over DDS (subprocess vehicle_sim_node, controllers in this process)
# --------------------------------------------------------------------------------------------
rclpy = pytest.importorskip('rclpy')
from vehicle_sim.testing import PeriodController, bag_messages, wait_for  # noqa: E402

LOCKSTEP = {'simulation.sync': 'lockstep', 'real_time_factor': 0.0, 'command_timeout': 0.0,
            'simulation.lockstep_timeout': 20.0}
DT = 0.01     # the control period (publish rate 100 Hz)


def weave(msgs):
    """A deterministic closed loop: steer a sine, pulled back towards y = 0 (odom only)."""
    odom = msgs['odom']
    t = odom.header.stamp.sec + odom.header.stamp.nanosec * 1e-9
    y = odom.pose.pose.position.y
    return {'steering_wheel_angle_cmd': 0.2 * math.sin(3.0 * t) - 0.05 * y}


def run_closed_loop(vehicle_sim_node, name, periods, delay_s=0.0, **extra):
    sim = vehicle_sim_node(params_file=CONFIG / 'default.yaml', bag_name=name,
                           overrides={**LOCKSTEP, **extra})
    ctl = PeriodController(sim.ros, f'ctl_{name}', ['odom'], weave,
                           ['steering_wheel_angle_cmd'], delay_s=delay_s, periods=periods)
    wait_for(lambda: ctl.answered >= periods, 120.0, f'{periods} answered periods')
    # the node now waits (20 s timeout) for the answer to period `periods`: stop it there
    wait_for(lambda: sim.diagnostics.value('lockstep_periods') == str(periods), 10.0,
             'the node to count the answers')
    assert sim.stop() == 0
    sim.ros.remove(ctl.node)
    return sim, ctl


import math  # noqa: E402


def test_a_slow_controller_gives_the_bag_of_a_fast_one(vehicle_sim_node):
    n = 150
    fast, _ = run_closed_loop(vehicle_sim_node, 'fast', n)
    slow, ctl = run_closed_loop(vehicle_sim_node, 'slow', n, delay_s=0.020)
    a, b = bag_messages(fast.bag), bag_messages(slow.bag)
    topics = {m[0] for m in a}
    assert {'/steering_wheel_angle_cmd', '/applied_inputs', '/yaw_rate', '/odom'} <= topics
    # period n's outputs were published (t = n*DT), its answer never came
    assert max(m[1] for m in a) == round(n * DT * 1e9)
    assert len(a) == len(b) and a == b
    # every answer applied at the boundary after its period's: step 10 k + 1, t = k*DT + 1 ms
    cmds = [m[1] for m in a if m[0] == '/steering_wheel_angle_cmd']
    assert cmds == [round(k * DT * 1e9) + 1_000_000 for k in range(n)]
    assert ctl.stamps == pytest.approx([k * DT for k in range(n)], abs=1e-12)


def test_sim_time_never_runs_ahead_of_the_slowest_controller(vehicle_sim_node):
    sim = vehicle_sim_node(params_file=CONFIG / 'default.yaml', bag_name='two', overrides={
        **LOCKSTEP, 'simulation.lockstep_topics': ['steering_wheel_angle_cmd', 'speed_cmd']})
    seen = []
    slow = PeriodController(sim.ros, 'slow', ['yaw_rate'], lambda m: {'speed_cmd': 22.0},
                            ['speed_cmd'], delay_s=0.020)

    def fast_law(msgs):
        odom = msgs['odom']
        seen.append((odom.header.stamp.sec + odom.header.stamp.nanosec * 1e-9, slow.answered))
        return {'steering_wheel_angle_cmd': 0.01}
    fast = PeriodController(sim.ros, 'fast', ['odom'], fast_law, ['steering_wheel_angle_cmd'])
    wait_for(lambda: len(seen) >= 100, 120.0, '100 periods')
    # the outputs of period k (t = k*DT) exist only once the slow one answered periods 0..k-1
    assert all(t <= answered * DT + 1e-9 for t, answered in seen), seen[:20]
    assert fast.answered - slow.answered <= 1
    assert sim.diagnostics.value('lockstep_timeouts', '0') == '0'


def test_a_controller_that_stops_answering_times_out_and_the_node_keeps_serving(
        vehicle_sim_node):
    sim = vehicle_sim_node(params_file=CONFIG / 'default.yaml', bag_name='quiet', overrides={
        **LOCKSTEP, 'simulation.lockstep_timeout': 0.3})
    ctl = PeriodController(sim.ros, 'quits', ['odom'], weave, ['steering_wheel_angle_cmd'],
                           periods=20)
    wait_for(lambda: int(sim.diagnostics.value('lockstep_timeouts', '0') or 0) >= 2, 60.0,
             'two lockstep timeouts on /diagnostics')
    texts = [m for level, m in sim.diagnostics.messages if 'lockstep timeout' in m]
    assert texts and '/steering_wheel_angle_cmd' in texts[0] and 't = 0.200000 s' in texts[0]
    assert any(level == 1 for level, m in sim.diagnostics.messages if 'lockstep timeout' in m)
    # still serving: a second controller takes over and the periods are answered again
    periods = int(sim.diagnostics.value('lockstep_periods'))
    PeriodController(sim.ros, 'takes_over', ['odom'], weave, ['steering_wheel_angle_cmd'])
    wait_for(lambda: int(sim.diagnostics.value('lockstep_periods')) > periods + 50, 60.0,
             'answered periods after the take-over')
    assert sim.stop() == 0
    assert 'lockstep timeout: no message on /steering_wheel_angle_cmd' in sim.log()
    del ctl


def test_lockstep_waits_for_controllers_at_start_and_after_one_left(vehicle_sim_node):
    sim = vehicle_sim_node(params_file=CONFIG / 'default.yaml', bag_name='restart',
                           overrides=LOCKSTEP)
    wait_for(lambda: sim.diagnostics.value('lockstep_state') == 'waiting_for_controllers',
             30.0, 'the waiting state')
    assert sim.diagnostics.value('sim_time_s') == '0.000000'
    assert 'a publisher on /steering_wheel_angle_cmd' in sim.diagnostics.value(
        'lockstep_waiting_for')
    first = PeriodController(sim.ros, 'first', ['odom'], weave, ['steering_wheel_angle_cmd'])
    wait_for(lambda: first.answered >= 30, 60.0, '30 periods')
    sim.ros.remove(first.node)     # the controller goes away mid-run
    wait_for(lambda: sim.diagnostics.value('lockstep_state') == 'waiting_for_controllers'
             and int(sim.diagnostics.value('lockstep_periods')) >= 30, 30.0, 'the node to notice')
    t_paused = float(sim.diagnostics.value('sim_time_s'))
    time.sleep(1.5)
    assert float(sim.diagnostics.value('sim_time_s')) == t_paused      # it does not step on
    assert sim.diagnostics.value('lockstep_timeouts') == '0'           # and it is no timeout
    second = PeriodController(sim.ros, 'second', ['odom'], weave, ['steering_wheel_angle_cmd'])
    wait_for(lambda: second.answered >= 30, 60.0, 'the restarted controller to be served')
    # it starts at the period left open (whose outputs were sent again for it), or at the
    # next one when the first controller's last answer was still on its way
    assert min(abs(second.stamps[0] - t_paused), abs(second.stamps[0] - t_paused - DT)) < 1e-9
    assert sim.stop() == 0


def test_default_sync_is_realtime_and_needs_no_controller(vehicle_sim_node):
    sim = vehicle_sim_node(params_file=CONFIG / 'default.yaml', bag_name='rt')
    wait_for(lambda: float(sim.diagnostics.value('sim_time_s') or 0) > 1.0, 30.0, 'sim time')
    assert sim.diagnostics.value('sync') == 'realtime'
    # paced at real time (the target; how closely a loaded machine keeps it is measured by
    # bench/node.py, not asserted) and no controller was needed: no lockstep period counted
    assert sim.diagnostics.value('real_time_factor_target') == '1'
    assert sim.diagnostics.value('lockstep_periods', '0') == '0'
    assert sim.stop() == 0


def test_the_bag_is_the_same_under_cpu_load(vehicle_sim_node):
    import subprocess
    import sys
    n = 150
    quiet, _ = run_closed_loop(vehicle_sim_node, 'quiet', n)
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(3)]
    try:
        loaded, _ = run_closed_loop(vehicle_sim_node, 'loaded', n)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert bag_messages(quiet.bag) == bag_messages(loaded.bag)


def test_sync_switches_at_run_time_like_ros2_param_set(vehicle_sim_inprocess):
    from rclpy.parameter import Parameter
    sim = vehicle_sim_inprocess(overrides={'real_time_factor': 2.0})
    node, s = sim.node, sim.session
    wait_for(lambda: s.k > 500, 30.0, 'real-time stepping')
    result = node.set_parameters([Parameter('simulation.sync', value='lockstep')])[0]
    assert result.successful
    wait_for(lambda: node._lockstep.state == 'waiting_for_controllers', 10.0, 'lockstep')
    k = s.k
    time.sleep(0.5)
    assert s.k == k                       # no controller: it waits (and says so)
    assert 'a publisher on /steering_wheel_angle_cmd' in node._lockstep.waiting_reason
    bad = node.set_parameters([Parameter('simulation.sync', value='turbo')])[0]
    assert not bad.successful and "'simulation.sync'" in bad.reason
    assert node.set_parameters([Parameter('simulation.sync', value='free')])[0].successful
    wait_for(lambda: s.k > k + 2000, 30.0, 'free stepping again')
    assert sim.stop() == 0


def test_a_use_sim_time_controller_sees_the_simulation_time(vehicle_sim_node):
    from rclpy.parameter import Parameter
    sim = vehicle_sim_node(params_file=CONFIG / 'default.yaml', bag_name='simtime',
                           overrides=LOCKSTEP)
    seen = []
    holder = {}

    def law(msgs):
        odom = msgs['odom']
        stamp = odom.header.stamp.sec + odom.header.stamp.nanosec * 1e-9
        seen.append((stamp, holder['node'].get_clock().now().nanoseconds * 1e-9))
        return {'steering_wheel_angle_cmd': 0.0}
    ctl = PeriodController(sim.ros, 'sim_time_ctl', ['odom'], law, ['steering_wheel_angle_cmd'],
                           periods=300)
    holder['node'] = ctl.node
    ctl.node.set_parameters([Parameter('use_sim_time', value=True)])
    wait_for(lambda: len(seen) >= 300, 60.0, '300 periods')
    # the controller's clock is the simulation's: never ahead of the outputs it answers, at
    # most one period behind (DDS keeps no order across topics; /clock is published first, and
    # the fixture's executor may run the clock and odom callbacks in parallel)
    assert all(stamp - DT - 1e-9 <= now <= stamp + 1e-9 for stamp, now in seen[1:]), seen[:20]
    assert any(abs(now - stamp) < 1e-9 for stamp, now in seen[1:])
