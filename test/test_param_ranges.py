"""Plausibility ranges, the RK4 rejection naming the parameter
that was set, readable numbers, and the README's CS figures equal to what 5.27 gives."""
from __future__ import annotations

import re

import pytest

from conftest import CONFIG, ROOT
from vehicle_sim import params
from vehicle_sim.session import Session

P = params.load(str(CONFIG / 'default.yaml'))


@pytest.mark.parametrize('name, value', [('vehicle.mass', 1e30), ('vehicle.cg_to_front_axle', 50.0),
                                         ('vehicle.cg_to_rear_axle', 1400.0),   # mm, not m
                                         ('steering.ratio', 1600.0),
                                         ('tyres.cornering_stiffness_rear', 2.2e9)])
def test_implausible_values_rejected_readably(name, value):
    with pytest.raises(params.ParameterError) as info:
        P.replace(**{name: value})
    text = str(info.value)
    assert name in text and 'allowed range' in text
    assert f'{value:g}' in text                  # 1e+30, not 1000000000000000019884624838656


def test_rk4_rejection_names_the_parameter_that_was_set():
    # the vehicle mode's |lambda| at v_kin/2 = 1 m/s: (CF+CR)/m + (CF lF^2 + CR lR^2)/Iz;
    # CF = 1.9e6 N/rad gives 1247 + 1550 = 2797 1/s, h |lambda| = 2.8 > 2.5 at 1 kHz
    s = Session(P)
    reason = s.set_params({'tyres.cornering_stiffness_front': 1.9e6})
    assert reason is not None and "'tyres.cornering_stiffness_front' = 1.9e+06 N/rad" in reason
    assert 'vehicle.mass' not in reason
    assert re.search(r'h\*\|lambda\| = 2\.8\d? > 2\.5', reason), reason


def test_readme_steering_stiffness_figures_are_what_5_27_gives():
    s = P.steering
    text = (ROOT / 'README.md').read_text()
    quoted = [int(x) for x in re.findall(r'CS = (\d+) N m/rad', text)]
    expected = []
    for AS in (1.0, 2.0):           # 5.27: 1/CS = 1/CR + 1/(CT iS^2 AS)
        expected.append(round(1.0 / (1.0 / s.axle_stiffness
                                     + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2 * AS))))
    assert quoted[:2] == expected == [11755, 16891]
