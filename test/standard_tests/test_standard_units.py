"""Every KPI of every standard test has a unit (report.units), and so has every numeric run
value the report's tables show: the names are collected by running each test of the catalogue
once (left, the default car), not listed by hand, so a KPI added later without a unit fails
here.

The engineers' units themselves are checked on hand-computed cases: 1 rad/(m/s^2) is
57.2958 deg per 0.10197 g = 561.9 deg/g; a lateral-acceleration gain of 1 (m/s^2)/rad is
1/9.80665 g per 57.2958 deg, i.e. 0.17797 g/100deg; 80 km/h is 22.222 m/s.
"""
from __future__ import annotations

import math

import pytest

from conftest import CONFIG
from vehicle_sim import params
from vehicle_sim.standard_tests import TESTS, report

# options that only shorten a run (fewer amplitudes, a shorter record, a narrower search):
# the KPI names do not depend on them; applied only where the test has the option
CHEAP = {
    'fmvss126-sine-with-dwell': {'amplitude': math.radians(20.0), 'end_factor': 1.5,
                                 'end_angle': math.radians(30.0)},
    'iso3888-1': {'search_speeds': (60 / 3.6, 62 / 3.6)},
    'iso3888-2': {'search_speeds': (60 / 3.6, 62 / 3.6)},
    'iso7401-random': {'length': 60.0},
    'iso7401-continuous-sine': {'frequencies': (0.2, 0.3, 0.4, 1.0)},
    'iso7975-braking-in-turn': {'decelerations': (3.0,)},
}

# the car a test needs where the default car cannot run it (brake-stop: the force model)
CARS = {name: ('limit_handling.yaml', {'vehicle.longitudinal_model': 'force'})
        for name in ('brake-stop', 'iso7975-braking-in-turn', 'iso9816-power-off')}


def _car(name: str):
    path, flat = CARS.get(name, ('default.yaml', {}))
    return params.load(str(CONFIG / path)).replace(**flat)


@pytest.fixture(scope='module')
def produced():
    """{name: test} of every KPI and numeric run value the catalogue's tests produce."""
    kpis, values = {}, {}
    for name, test in TESTS.items():
        opts = {k: v for k, v in CHEAP.get(name, {}).items() if k in test.defaults}
        runs = test.simulate(_car(name), 'left', **opts)
        assert runs, name
        for r in runs:
            # a run without any KPI name would hide its names from this check
            assert r.kpis, f'{name}: {r.status} {r.message}'
            kpis.update(dict.fromkeys(r.kpis, name))
            values.update({k: name for k, v in r.run.items()
                           if isinstance(v, (int, float)) and not isinstance(v, bool)})
    return kpis, values


@pytest.mark.slow
def test_kpi_names_table_lists_what_every_test_produces():
    """kpi_names.KPI_NAMES (the keys a run without an answer carries, all null) is what each
    test's answered runs give, name for name and in order."""
    from vehicle_sim.standard_tests.kpi_names import KPI_NAMES
    assert set(KPI_NAMES) == set(TESTS)
    for name, test in TESTS.items():
        opts = {k: v for k, v in CHEAP.get(name, {}).items() if k in test.defaults}
        for r in test.simulate(_car(name), 'right', **opts):
            assert r.status in ('ok', 'failed gate'), (name, r.status, r.message)
            assert tuple(r.kpis) == KPI_NAMES[name], name


def test_a_run_without_an_answer_lists_every_kpi_as_null():
    """An amplitude past the lock (input_limited) and a car above its critical speed
    (diverged): every KPI name of the test present, each None."""
    from vehicle_sim.standard_tests.kpi_names import KPI_NAMES
    car = params.load(str(CONFIG / 'default.yaml'))
    lock = car.steering.max_wheel_angle
    (run,) = TESTS['iso7401-step'].simulate(car, 'left', amplitude=1.5 * lock)
    assert run.status == 'input_limited'
    assert run.kpis == dict.fromkeys(KPI_NAMES['iso7401-step'])
    soft = car.replace(**{'tyres.cornering_stiffness_rear': 50000.0})
    for name in ('iso7401-sine', 'iso13674-weave'):
        (run,) = TESTS[name].simulate(soft, 'left', speed=100 / 3.6)
        assert run.status == 'diverged', run.message
        assert run.kpis == dict.fromkeys(KPI_NAMES[name]), name


@pytest.mark.slow
def test_every_kpi_of_every_test_has_a_unit(produced):
    kpis, values = produced
    missing = sorted(f'{test}: {k}' for k, test in kpis.items() if not report.units(k)[0])
    assert not missing, missing
    missing = sorted(f'{test}: {k}' for k, test in values.items()
                     if k != 'seed' and not report.units(k)[0])
    assert not missing, missing
    # the names the review found without a unit are among them, now with one
    for k, unit in (('minimum_clearance', 'm'), ('peak_yaw_rate', 'deg/s'),
                    ('lateral_acceleration_at_0nm', 'g'), ('steering_wheel_angle_peak', 'deg'),
                    ('steering_wheel_rate_peak', 'deg/s'), ('yaw_rate_peak', 'deg/s'),
                    ('lane_1_passed', 'pass/fail')):
        assert k in kpis and report.units(k)[2] == unit, k


@pytest.mark.parametrize('key, si, factor, shown', [
    ('understeer_gradient', 'rad/(m/s^2)', 180 / math.pi * 9.80665, 'deg/g'),
    ('lateral_acceleration_gain', '(m/s^2)/rad', 100 / (9.80665 * 180 / math.pi), 'g/100deg'),
    ('max_entry_speed', 'm/s', 3.6, 'km/h'),
    ('steering_wheel_angle_peak', 'rad', 180 / math.pi, 'deg'),
    ('lateral_acceleration_peak', 'm/s^2', 1 / 9.80665, 'g'),
    ('torque_gradient_0g', 'N m/(m/s^2)', 9.80665, 'N m/g'),
    ('yaw_rate_ratio_1s', '-', 1.0, '-'),
    ('amplitude', 'rad', 180 / math.pi, 'deg'),          # a run value: FMVSS 126's A_k
])
def test_engineers_units_by_hand(key, si, factor, shown):
    got = report.units(key)
    assert (got[0], got[2]) == (si, shown)
    assert got[1] == pytest.approx(factor, rel=1e-12)

