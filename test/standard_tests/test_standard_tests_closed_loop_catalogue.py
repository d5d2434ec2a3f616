"""The closed-loop part of the catalogue as the CLI sees it (its fixed interface): every
test registered under its fixed name, both directions, JSON-ready runs with `speed` in `run`
and the issue's KPI keys, deterministic re-simulation, one-line option errors."""
import json
import os

import numpy as np
import pytest

from vehicle_sim import params
from vehicle_sim.standard_tests import TESTS

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT = params.load(os.path.join(ROOT, 'config', 'default.yaml'))

KEYS = {
    'iso4138-constant-radius': ('understeer_gradient', 'characteristic_speed',
                                'sideslip_gradient', 'steering_torque_gradient',
                                'steering_wheel_angle_gradient'),
    'iso4138-constant-steer': ('understeer_gradient', 'characteristic_speed'),
    'iso4138-constant-speed': ('understeer_gradient', 'characteristic_speed',
                               'steering_torque_gradient'),
    'iso17288-release': ('yaw_rate_overshoot', 'damping_ratio', 'residual_yaw_rate',
                         'time_to_centre'),
    'iso17288-pulse': ('yaw_rate_overshoot', 'damping_ratio', 'residual_yaw_rate'),
    'fmvss126-sine-with-dwell': ('yaw_rate_ratio_1s', 'yaw_rate_ratio_1_75s',
                                 'lateral_displacement', 'passed'),
    'iso3888-1': ('passed', 'max_entry_speed', 'steering_wheel_angle_peak',
                  'steering_wheel_rate_peak', 'steering_wheel_torque_peak',
                  'lateral_acceleration_peak'),
    'iso3888-2': ('passed', 'max_entry_speed'),
}


@pytest.mark.slow
@pytest.mark.parametrize('name', sorted(KEYS))
def test_runs_are_json_ready_with_the_issue_keys(name):
    test = TESTS[name]
    assert test.name == name and test.standard and set(test.signals) <= {
        'steering_wheel_angle', 'steering_wheel_torque', 'yaw_rate', 'lateral_acceleration',
        'sideslip_angle', 'speed', 'x', 'y'}
    for direction in ('left', 'right'):
        runs = test.simulate(DEFAULT, direction)
        assert runs
        for run in runs:
            doc = json.loads(json.dumps(run.as_json()))
            assert doc['test'] == name and doc['direction'] == direction
            assert doc['run']['speed'] > 0.0
            for key in KEYS[name]:
                assert key in doc['kpis'], key
                value = doc['kpis'][key]
                assert value is None or isinstance(value, (bool, float, int))
            assert run.extra['status'] & 2 == 0        # never diverged


@pytest.mark.slow
def test_deterministic():
    for name in ('iso3888-2', 'iso17288-release', 'iso4138-constant-radius'):
        a = TESTS[name].simulate(DEFAULT, 'left')[0]
        b = TESTS[name].simulate(DEFAULT, 'left')[0]
        assert a.kpis == b.kpis
        np.testing.assert_array_equal(a.series.steering_wheel_angle, b.series.steering_wheel_angle)


@pytest.mark.parametrize('name', sorted(KEYS))
def test_unknown_option_and_direction_are_one_line_errors(name):
    with pytest.raises(ValueError, match=r"unknown option 'no_such_option'") as e:
        TESTS[name].simulate(DEFAULT, 'left', no_such_option=1.0)
    assert '\n' not in str(e.value)
    with pytest.raises(ValueError, match="direction must be 'left' or 'right'"):
        TESTS[name].simulate(DEFAULT, 'up')
