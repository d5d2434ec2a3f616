"""The signals engineers need (torsion-bar and assist torque, axle forces and slip
angles, road-wheel angle and rate, status bits) are published on their own topics and recorded.

Expected values at steady cornering (30 deg held at 80 km/h, default.yaml) from the closed forms,
not from the model: yaw rate and driver torque (conftest.steady_state, 5.45/5.51); ay = v yaw
rate; FYF = m ay lR / l and FYR = m ay lF / l (5.12, 5.13 with yaw acceleration 0); slip angles
FY/C (5.4, tyre stiffness per axle); torsion-bar torque = driver torque (the wheel at rest, 5.22)
and assist torque (AS - 1) MT = 0 with AS = 1; road-wheel angle = the front slip angle plus
beta + lF yaw_rate / v (5.8); status 0 (in the linear range, above v_kin).
"""
from __future__ import annotations

import math

import pytest

from conftest import CONFIG, close, steady_state
from vehicle_sim import params
from vehicle_sim.bags.reader import BagReader
from vehicle_sim.ros.maneuver import main
from vehicle_sim.topics import OUTPUT_TOPICS, SIGNAL_TOPICS

DEFAULT = str(CONFIG / 'default.yaml')


def test_signal_topics_recorded_and_right(tmp_path, capsys):
    bag = tmp_path / 'hold'
    assert main(['vehicle_sim_maneuver', 'hold', '--speed-kmh', '80', '--amplitude-deg', '30',
                 '--duration', '12', '--offline', '--params', DEFAULT, '-o', str(bag)]) == 0
    capsys.readouterr()
    p = params.load(DEFAULT)
    v = 80 / 3.6
    yaw_rate, beta, _, torque = steady_state(p, v, sw_angle=math.radians(30))
    m, lF, lR = p.vehicle.mass, p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
    ay = v * yaw_rate
    FYF, FYR = m * ay * lR / (lF + lR), m * ay * lF / (lF + lR)
    alpha_f = FYF / p.tyres.cornering_stiffness_front
    expected = {
        'torsion_bar_torque': torque, 'lateral_force_front': FYF, 'lateral_force_rear': FYR,
        'slip_angle_front': alpha_f, 'slip_angle_rear': FYR / p.tyres.cornering_stiffness_rear,
        'road_wheel_angle': alpha_f + beta + lF * yaw_rate / v}
    names = ['/' + SIGNAL_TOPICS[n] for n in SIGNAL_TOPICS] + ['/status']
    with BagReader(str(bag)) as b:
        tables = b.tables(names)
        assert b.topics['/status'].type == 'std_msgs/msg/UInt32'
    for name, value in expected.items():
        got = float(tables['/' + SIGNAL_TOPICS[name]].columns['data'][-1])
        assert close(got, value, 1e-4), (name, got, value)
    assert abs(tables['/steering/assist_torque'].columns['data'][-1]) < 1e-12
    assert abs(tables['/steering/road_wheel_rate'].columns['data'][-1]) < 1e-9
    assert set(tables['/status'].columns['data'].tolist()) == {0}
    n = len(tables['/status'].times)
    assert all(len(t.times) == n for t in tables.values())     # every one at publish_rate_hz


def test_topics_are_in_the_node_docs():
    from conftest import ROOT
    text = (ROOT / 'docs' / 'node.md').read_text()
    for name, (topic, type_name) in OUTPUT_TOPICS.items():
        if name in SIGNAL_TOPICS or name == 'status':
            assert f'`{topic}`' in text, topic
