"""An external assist law in a lockstep controller node.

vehicle_sim_node runs as a subprocess (pytest plugin fixture, docs/testing.md) with
steering.assist_source external; a PeriodController in this process reads
steering/torsion_bar_torque every 1 ms control period and answers eps_motor_torque_cmd =
(AS - 1) MT / i_M (the column motor then adds (AS - 1) MT at the pinion: the internal assist of
5.22) and the held steering-wheel angle. The steady state must be that of the internal assist,
CaF,eff = 138715 N/rad (Table 5.2), within 0.5 %."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import CONFIG

rclpy = pytest.importorskip('rclpy')
from vehicle_sim.testing import PeriodController, read_bag, wait_for  # noqa: E402

AS, I_M, IS, LF, V = 2.0, 18.0, 16.0, 1.4, 80.0 / 3.6
ANGLE = 0.03          # rad, steering-wheel angle held
PERIODS = 3000        # 3 s at 1 kHz: the steering and yaw modes have settled (to < 1e-6)


def test_external_assist_law_over_dds_in_lockstep_gives_table_5_2(vehicle_sim_node):
    sim = vehicle_sim_node(params_file=CONFIG / 'power_assist.yaml', bag_name='eps', overrides={
        'simulation.sync': 'lockstep', 'real_time_factor': 0.0, 'command_timeout': 0.0,
        'simulation.lockstep_timeout': 20.0, 'publish_rate_hz': 1000.0,
        'steering.model': 'simple', 'steering.assist_source': 'external',
        'steering.eps_ratio': I_M,
        'simulation.lockstep_topics': ['steering_wheel_angle_cmd', 'eps_motor_torque_cmd']})

    def law(msgs):
        MT = msgs['steering/torsion_bar_torque'].data
        return {'steering_wheel_angle_cmd': ANGLE, 'eps_motor_torque_cmd': (AS - 1.0) * MT / I_M}

    ctl = PeriodController(sim.ros, 'eps_assist', ['steering/torsion_bar_torque'], law,
                           ['steering_wheel_angle_cmd', 'eps_motor_torque_cmd'],
                           periods=PERIODS)
    wait_for(lambda: ctl.answered >= PERIODS, 300.0, f'{PERIODS} answered periods')
    wait_for(lambda: sim.diagnostics.value('lockstep_periods') == str(PERIODS), 20.0,
             'the node to count the answers')
    assert sim.stop() == 0
    sim.ros.remove(ctl.node)
    topics = ['/tyres/lateral_force_front', '/steering_wheel_angle', '/sideslip_angle',
              '/yaw_rate', '/motor_torque', '/torsion_bar_torque']
    tabs = read_bag(sim.bag, topics)
    last = {t: tabs[t][1] for t in topics}
    FYF = last['/tyres/lateral_force_front']['data'][-1]
    dH = last['/steering_wheel_angle']['data'][-1]
    beta = last['/sideslip_angle']['data'][-1]
    r = last['/yaw_rate']['data'][-1]
    # 5.28 through 5.4/5.8: FYF = CaF,eff (dH/iS - beta - lF r / v)
    c_eff = FYF / (dH / IS - beta - LF * r / V)
    assert abs(c_eff / 138715.0 - 1.0) < 5e-3
    # the motor carried the assist: i_M T_M = (AS - 1) MT, from the stamped JointStates
    T_M = last['/motor_torque']['effort[0]'][-1]
    MT = last['/torsion_bar_torque']['effort[0]'][-1]
    assert I_M * T_M == pytest.approx((AS - 1.0) * MT, rel=1e-4)
    # settled: the last 0.5 s of yaw rate vary by less than 1e-6 relative
    yaw_tail = np.asarray(last['/yaw_rate']['data'][-500:])
    assert np.ptp(yaw_tail) < 1e-6 * abs(yaw_tail[-1])
