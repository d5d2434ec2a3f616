"""brake-stop (ISO 21994 straight-line braking): its KPIs on a hand-made record (constant
deceleration: the stopping distance v0^2/(2a) and MFDD = a by hand), and the simulated stops
against v^2/(2 mu g) with mu from the Magic Formula curve evaluated by hand, at the force peak
(brake: peak) and locked (brake: locked)."""
import math

import numpy as np
import pytest

from conftest import CONFIG
from vehicle_sim import params
from vehicle_sim.constants import ROAD_GRAVITY
from vehicle_sim.standard_tests import TESTS
from vehicle_sim.standard_tests.catalogue import Series

LIMIT = params.load(str(CONFIG / 'limit_handling.yaml'))
# the MF terms that make mu and the peak slip depend on load off, and no rolling resistance,
# drag or brake lag: then every axle brakes at mu Fz and the car at mu g from the onset
FLAT = {**{'tyres.magic_formula.' + n: 0.0 for n in ('pdx2', 'pex2', 'pex3', 'pex4', 'pkx2',
                                                     'pkx3', 'phx1', 'phx2', 'pvx1', 'pvx2')},
        'vehicle.rolling_resistance': 0.0, 'vehicle.drag_area': 0.0,
        'vehicle.brake_time_constant': 0.0, 'tyres.longitudinal_relaxation_length': 0.1,
        'vehicle.longitudinal_model': 'force', 'vehicle.max_brake_torque': 1e5}


def mf_mu(kappa):
    """|Fx0|/Fz of set A's pure longitudinal curve at dfz = 0 (4.E9-4.E16 by hand)."""
    C, D, E, K = 1.6411, 1.1739, 0.46403, 22.303
    B = K / (C * D)
    return abs(D * math.sin(C * math.atan(B * kappa - E * (B * kappa - math.atan(B * kappa)))))


def test_kpis_of_a_constant_deceleration_record():
    v0, a, t0, dt = 25.0, 7.0, 0.5, 1e-3
    t = np.arange(0.0, t0 + v0 / a + 1.0, dt)
    v = np.where(t < t0, v0, np.maximum(v0 - a * (t - t0), 0.0))
    # the positions of that motion, exactly (uniformly decelerated from t0)
    tb = np.clip(t - t0, 0.0, v0 / a)
    x = v0 * np.minimum(t, t0) + v0 * tb - 0.5 * a * tb ** 2
    series = Series(t=t, speed=v, x=x, y=np.zeros_like(t))
    kp = TESTS['brake-stop'].evaluate(series, start_time=t0)
    # the car counts as standing below 0.01 m/s: (v0^2 - 0.01^2) / (2a) from the onset
    assert kp['stopping_distance'] == pytest.approx((v0 ** 2 - 0.01 ** 2) / (2 * a), rel=1e-6)
    assert kp['mean_fully_developed_deceleration'] == pytest.approx(a, rel=1e-6)
    assert kp['brake_speed'] == v0


@pytest.mark.parametrize('brake, mu', [('peak', 1.1739), ('locked', mf_mu(-1.0))])
def test_stop_on_the_magic_formula_car(brake, mu):
    assert max(mf_mu(-k / 1000.0) for k in range(1, 1000)) == pytest.approx(1.1739, rel=1e-6)
    v0 = 100 / 3.6
    (run,) = TESTS['brake-stop'].simulate(LIMIT.replace(**FLAT), 'left', brake=brake)
    assert run.status == 'ok', run.message
    assert run.kpis['stopping_distance'] == pytest.approx(v0 ** 2 / (2 * mu * ROAD_GRAVITY),
                                                          rel=0.01)
    assert run.kpis['mean_fully_developed_deceleration'] == pytest.approx(mu * ROAD_GRAVITY,
                                                                          rel=0.01)
    # the KPIs of the record equal the run's (evaluable on any record of the run)
    again = TESTS['brake-stop'].evaluate(run.series)
    assert again == run.kpis


def test_the_default_brakes_peak_beat_locked():
    # the shipped car with its load-dependent tyre, resistances and brake lag: the ideal ABS
    # stops shorter than locked wheels, as the peak of the MF curve lies above its sliding value
    car = LIMIT.replace(**{'vehicle.longitudinal_model': 'force'})
    (peak,) = TESTS['brake-stop'].simulate(car, 'left', brake='peak')
    (locked,) = TESTS['brake-stop'].simulate(car, 'left', brake='locked')
    assert peak.status == locked.status == 'ok'
    assert peak.kpis['stopping_distance'] < locked.kpis['stopping_distance']


def test_a_speed_lag_car_has_no_brakes_to_test():
    (run,) = TESTS['brake-stop'].simulate(LIMIT, 'left')
    assert run.status == 'invalid' and 'vehicle.longitudinal_model force' in run.message
    assert run.kpis == dict.fromkeys(('stopping_distance', 'mean_fully_developed_deceleration',
                                      'brake_speed'))
    with pytest.raises(ValueError, match="option 'brake' must be one of peak, locked"):
        TESTS['brake-stop'].simulate(LIMIT, 'left', brake='abs')
