"""ISO 4138 steady-state circular driving: the KPIs of simulated runs against the
chapter's closed forms, derived here from the parameters (helpers_model.Car: 5.28, 5.30, 5.42,
5.21/5.22), not from vehicle_sim.analysis or the code under test.

Tolerance 1 % (the issue's), met with room: the constant-speed ramp is exact for a linear car (a
ramp response is the steady relation shifted in time, so cross-plot slopes are exact); the
speed-ramp methods carry the yaw-acceleration term Iz psi'' (1/CaF + 1/CaR) / l of the force split
(5.13 with psi'' != 0), which at 0.2 m/s^2 moves the constant-steer slope by 0.3 % at most.
"""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helpers_model as H  # noqa: E402

from vehicle_sim import analysis  # noqa: E402
from vehicle_sim.standard_tests import Series, iso4138  # noqa: E402

SETS = H.parameter_sets()
METHODS = {t.name: t for t in iso4138.TESTS}


def closed_forms(p):
    car = H.Car.of(p)
    U = car.K * car.l                                    # road-wheel understeer gradient (5.30)
    return car, U


@pytest.mark.parametrize('direction', ['left', 'right'])
@pytest.mark.parametrize('method', sorted(METHODS))
@pytest.mark.parametrize('car_name', ['table52', 'oversteer', 'table52_assist'])
def test_understeer_gradient_and_characteristic_speed_within_1_percent(car_name, method,
                                                                        direction):
    p = SETS[car_name]
    car, U = closed_forms(p)
    run = METHODS[method].simulate(p, direction)[0]
    k = run.kpis
    assert run.direction == direction and run.test == method
    assert k['understeer_gradient'] == pytest.approx(U, rel=0.01)
    # the package's own closed forms agree (5.34-5.36, 5.31)
    assert k['understeer_gradient'] == pytest.approx(analysis.self_steering_gradient(p), rel=0.01)
    if car.K > 0:
        assert k['characteristic_speed'] == pytest.approx(1.0 / math.sqrt(car.K), rel=0.01)
        assert k['critical_speed'] is None
    else:
        # the oversteering car: below its critical speed throughout (5.42)
        assert max(abs(run.series.speed)) < car.critical_speed
        assert k['characteristic_speed'] is None
        assert k['critical_speed'] == pytest.approx(car.critical_speed, rel=0.01)
    # 5.21, 5.22 with the steady front force m ay lR / l
    assert k['steering_torque_gradient'] == pytest.approx(
        car.r * car.m * car.lR / (car.l * car.iS * car.AS), rel=0.01)
    # points: the run covers the fit range, samples far closer than 0.5 m/s^2 apart
    ay = np.abs(run.series.lateral_acceleration)
    assert ay.max() >= 4.0
    assert np.max(np.diff(np.sort(ay[(ay >= 1.0) & (ay <= 4.0)]))) < 0.5


@pytest.mark.parametrize('car_name', ['table52', 'oversteer'])
def test_method_specific_gradients(car_name):
    """Steering-wheel angle and sideslip gradients: at constant radius dH = iS l/R + iS K l ay
    (5.30) and beta = lR/R - FYR/CaR with FYR = m ay lF/l (5.9, 5.4); at constant speed the
    Ackermann angle is l ay / v^2 too, so the slopes gain iS l/v^2 and lR/v^2."""
    p = SETS[car_name]
    car, U = closed_forms(p)
    k = METHODS['iso4138-constant-radius'].simulate(p, 'left')[0].kpis
    assert k['steering_wheel_angle_gradient'] == pytest.approx(car.iS * U, rel=0.01)
    assert k['sideslip_gradient'] == pytest.approx(-car.m * car.lF / (car.l * car.CR), rel=0.01)
    run = METHODS['iso4138-constant-speed'].simulate(p, 'right')[0]
    v = run.run['speed']
    assert k['steering_wheel_angle_gradient'] != pytest.approx(
        run.kpis['steering_wheel_angle_gradient'], rel=0.01)
    assert run.kpis['steering_wheel_angle_gradient'] == pytest.approx(
        car.iS * (U + car.l / v ** 2), rel=0.01)
    assert run.kpis['sideslip_gradient'] == pytest.approx(
        car.lR / v ** 2 - car.m * car.lF / (car.l * car.CR), rel=0.01)


@pytest.mark.parametrize('car_name', ['table52', 'oversteer'])
def test_constant_radius_in_steps(car_name):
    """The discrete variant: ay = 0.5, 1.0, ... 4.5 m/s^2 (0.5 apart), 8 s each; the points
    (means over the last 2 s) give the same gradients within 1 %. The speed follows its
    command with the 2 s lag of 5.11 (vehicle.speed_time_constant): over 6..8 s within
    e^-3 = 5 % of the step dv, so ay = v^2/R is within 2 x 5 % x dv/v x ay of its level,
    at most 0.03 m/s^2 (the 0.5 -> 1.0 step, dv/v = 0.29)."""
    p = SETS[car_name]
    car, U = closed_forms(p)
    run = METHODS['iso4138-constant-radius'].simulate(p, 'left', lateral_acceleration_step=0.5)[0]
    points = run.extra['points']
    np.testing.assert_allclose(points.lateral_acceleration, 0.5 * np.arange(1, 10), atol=0.03)
    assert np.max(np.diff(points.lateral_acceleration)) <= 0.5 + 0.03
    assert run.kpis['understeer_gradient'] == pytest.approx(U, rel=0.01)
    assert run.kpis['steering_torque_gradient'] == pytest.approx(
        car.r * car.m * car.lR / (car.l * car.iS * car.AS), rel=0.01)


def test_simple_level_constant_radius_torque_gradient():
    """The default car (simple level: wheel and rack inertia) has the same steady states."""
    p = H.load('default.yaml')
    car, U = closed_forms(p)
    k = METHODS['iso4138-constant-radius'].simulate(p, 'left')[0].kpis
    assert k['understeer_gradient'] == pytest.approx(U, rel=0.01)
    assert k['steering_torque_gradient'] == pytest.approx(
        car.r * car.m * car.lR / (car.l * car.iS * car.AS), rel=0.01)


def test_evaluate_hand_made_cross_plot():
    """A synthetic constant-speed record: dH = iS (l ay / v^2 + U ay), yaw rate ay / v,
    beta = 0.002 ay, MH = 1.5 ay; every gradient is known by construction."""
    t = np.linspace(0.0, 60.0, 6001)
    v, iS, l, U = 25.0, 15.0, 2.7, 0.004
    ay = 0.08 * t
    s = Series(t=t, steering_wheel_angle=iS * (l / v ** 2 + U) * ay, yaw_rate=ay / v,
               lateral_acceleration=ay, speed=np.full_like(t, v), sideslip_angle=0.002 * ay,
               steering_wheel_torque=1.5 * ay)
    k = METHODS['iso4138-constant-speed'].evaluate(s, steering_ratio=iS, wheelbase=l)
    assert k['understeer_gradient'] == pytest.approx(U, rel=1e-12)
    assert k['characteristic_speed'] == pytest.approx(math.sqrt(l / U), rel=1e-12)
    assert k['sideslip_gradient'] == pytest.approx(0.002, rel=1e-12)
    assert k['steering_torque_gradient'] == pytest.approx(1.5, rel=1e-12)
    assert k['steering_wheel_angle_gradient'] == pytest.approx(iS * (l / v ** 2 + U), rel=1e-12)


def test_evaluate_errors_are_one_line():
    t = np.linspace(0.0, 10.0, 101)
    s = Series(t=t, steering_wheel_angle=t, yaw_rate=t, lateral_acceleration=t)
    test = METHODS['iso4138-constant-radius']
    with pytest.raises(ValueError, match='steering_ratio and wheelbase'):
        test.evaluate(s)
    with pytest.raises(ValueError, match=r'missing signal\(s\) speed'):
        test.evaluate(s, steering_ratio=16.0, wheelbase=2.8)
    with pytest.raises(ValueError, match="unknown option 'radius_m'"):
        test.simulate(SETS['table52'], 'left', radius_m=40.0)
    with pytest.raises(ValueError, match='fewer than 3 points'):
        test.evaluate(Series(t=t, steering_wheel_angle=t, yaw_rate=t,
                             lateral_acceleration=0.01 * t, speed=t + 1.0),
                      steering_ratio=16.0, wheelbase=2.8)


def test_radius_is_held():
    """The curvature-holding driver: in the run the measured path curvature yaw_rate / v
    stays within 1 % of 1/R once the entry transient is over."""
    run = METHODS['iso4138-constant-radius'].simulate(SETS['table52'], 'left', radius=40.0)[0]
    s = run.series
    late = s.t > 5.0
    assert np.all(np.abs(s.yaw_rate[late] / s.speed[late] * 40.0 - 1.0) < 0.01)
