"""Every run carries a validity status: the offline standard tests, the sweeps' rows and the
pytest kit's `run_status` of a bag agree on runs that cannot answer (no ROS: bags are written
offline through the Session)."""
import pytest

from conftest import critical_speed
from vehicle_sim.params import load
from vehicle_sim.standard_tests import TESTS, validity
from vehicle_sim.ros.offline import record_inputs
from vehicle_sim.standard_tests.simulate import OpenLoop, applied_inputs, run_params
from vehicle_sim.testing.helpers import run_status

DEFAULT = 'config/default.yaml'


def write_bag(params, run, bag):
    """The open-loop run's inputs recorded through a Session into `bag` (as vehicle_sim_test run
    keeps it)."""
    p = run_params(params, run)
    record_inputs(p, applied_inputs(p, run), bag)


@pytest.fixture(scope='module')
def oversteering():
    p = load(DEFAULT).replace(**{'tyres.cornering_stiffness_rear': 50000.0,
                                 'steering.model': 'analytic'})
    # the car is oversteering with a critical speed well below 100 km/h: no steady state there
    assert critical_speed(p) < 0.8 * 100 / 3.6
    return p


def test_a_car_above_its_critical_speed_gets_no_kpi(oversteering):
    for name in ('iso7401-step', 'iso7401-sine', 'iso7401-pulse'):
        runs = TESTS[name].simulate(oversteering, 'left', speed=100 / 3.6)
        assert runs, name
        for r in runs:
            assert r.status in validity.NO_ANSWER, (name, r.status, r.kpis)
            assert r.status in (validity.UNSTABLE, validity.DIVERGED,
                                validity.TARGET_NOT_REACHED), (name, r.status)
            assert r.message
            assert all(v is None for v in r.kpis.values()), (name, r.kpis)


def test_the_same_car_below_its_critical_speed_answers(oversteering):
    v = 0.5 * critical_speed(oversteering)
    r = TESTS['iso7401-step'].simulate(oversteering, 'left', speed=v, lateral_acceleration=1.0)[0]
    assert r.status == validity.OK, r.message
    assert r.kpis['lateral_acceleration_steady'] == pytest.approx(1.0, rel=5e-3)


def test_run_status_of_a_bag(tmp_path, oversteering):
    """The kit reads the bag's status bits: a diverging run is not 'ok', a plain one is."""
    def step(t):
        return 0.02 * (t >= 0.5)
    bad, good = str(tmp_path / 'bad'), str(tmp_path / 'good')
    write_bag(oversteering, OpenLoop(100 / 3.6, 6.0, step), bad)
    write_bag(load(DEFAULT), OpenLoop(80 / 3.6, 3.0, step), good)
    status, message = run_status(bad)
    assert status in (validity.UNSTABLE, validity.DIVERGED) and message
    assert run_status(good) == (validity.OK, '')


def test_an_input_past_the_lock_is_input_limited():
    """An amplitude beyond steering.max_wheel_angle cannot be driven: no KPI of a clipped run."""
    p = load(DEFAULT)
    lock = p.steering.max_wheel_angle
    r = TESTS['iso7401-step'].simulate(p, 'left', amplitude=1.5 * lock)[0]
    assert r.status == validity.INPUT_LIMITED
    assert f'{lock:g} rad' in r.message and 'steering.max_wheel_angle' in r.message
    assert all(v is None for v in r.kpis.values())
