"""Free control at the complex level stops off-centre; the closed-form bound of
the residual (vehicle_sim/free_control.py, derived there from 5.21/5.22 and the friction limits)
holds for the simulated release, and the README states the simulated resting angle."""
from __future__ import annotations

import math
import re

import pytest

import helpers_model as H
from conftest import ROOT
from test_free_control import V, release
from vehicle_sim import free_control
from vehicle_sim import model as M


@pytest.mark.parametrize('name', ['complex.yaml', 'power_assist.yaml'])
def test_released_wheel_rests_inside_the_friction_bound(name):
    p = H.load(name)
    _, _, Y = release(name)
    rest = abs(Y[-1, M.Y_SW_ANGLE])
    bound = free_control.residual_steering_wheel_angle(p, V)
    assert abs(Y[-1, M.Y_LAT_ACC]) <= free_control.residual_lateral_acceleration(p) * (1 + 1e-6)
    # at rest inside the bound, and not far inside: the wheel creeps back until the aligning
    # torque is near the friction limit (measured: 93 % and 94 % of the bound)
    assert 0.85 * bound < rest <= bound * (1 + 1e-6), (math.degrees(rest), math.degrees(bound))


def test_no_residual_without_friction():
    assert free_control.residual_lateral_acceleration(H.load('default.yaml')) == 0.0


def test_readme_states_the_resting_angles():
    text = ' '.join((ROOT / 'README.md').read_text().split())
    m = re.search(r'`complex\.yaml` rests at δH = ([\d.]+)° with ([\d.]+) m/s² left', text)
    assert m, 'README does not state where the released complex-level wheel rests'
    m2 = re.search(r'`power_assist\.yaml` at ([\d.]+)°', text)
    for (name, quoted) in (('complex.yaml', float(m.group(1))),
                           ('power_assist.yaml', float(m2.group(1)))):
        _, _, Y = release(name)
        assert quoted == pytest.approx(math.degrees(Y[-1, M.Y_SW_ANGLE]), abs=0.006), name
    _, _, Y = release('complex.yaml')
    assert float(m.group(2)) == pytest.approx(Y[-1, M.Y_LAT_ACC], abs=0.006)
