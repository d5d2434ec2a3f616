"""ISO 7401 tests of the catalogue against independent linear theory.

Expected values: the chapter's yaw-rate transfer function (analysis.yaw_rate_frequency_response,
5.45) and a 2-state single-track model built here from 5.12/5.13 with the effective front
stiffness 5.28 (lateral acceleration ay = v (β̇ + ψ̇), 5.16), simulated with scipy.signal.lsim.
Cars: the Table 5.2 car (config/analytic.yaml) and an oversteering variant (rear cornering
stiffness 100 kN/rad: critical speed ~45 m/s) at 80 km/h, below its critical speed.
Tolerances: the issue's 1 % and 1 deg for the frequency response; 2 ms for the step times.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from vehicle_sim import analysis, maneuvers, params
from vehicle_sim.standard_tests import TESTS, kpis

from conftest import CONFIG

SPEED = 80.0 / 3.6


def _cars():
    table52 = params.load(str(CONFIG / 'analytic.yaml'))
    over = table52.replace(**{'tyres.cornering_stiffness_rear': 100000.0})
    assert analysis.critical_speed(over) > 1.5 * SPEED
    return {'table52': table52, 'oversteer': over}


CARS = _cars()


def _state_space(p, v):
    """d/dt [β, ψ̇] = A x + B δH and ay = C x + D δH, from 5.12, 5.13, 5.16, 5.17, 5.28."""
    m, Iz = p.vehicle.mass, p.vehicle.yaw_inertia
    lF, lR = p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
    s = p.steering
    r = s.caster_trail + s.pneumatic_trail
    CS = 1.0 / (1.0 / s.axle_stiffness + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2
                                                * s.assist_ratio))
    CF = 1.0 / (1.0 / p.tyres.cornering_stiffness_front + r / CS)
    CR = p.tyres.cornering_stiffness_rear
    iS = s.ratio
    # m v (β̇ + ψ̇) = CF (δH/iS - β - lF ψ̇/v) + CR (-β + lR ψ̇/v)
    # Iz ψ̈ = CF lF (δH/iS - β - lF ψ̇/v) - CR lR (-β + lR ψ̇/v)
    A = np.array([[-(CF + CR) / (m * v), (CR * lR - CF * lF) / (m * v * v) - 1.0],
                  [(CR * lR - CF * lF) / Iz, -(CF * lF ** 2 + CR * lR ** 2) / (Iz * v)]])
    B = np.array([[CF / (m * v * iS)], [CF * lF / (Iz * iS)]])
    C = np.array([[v * A[0, 0], v * (A[0, 1] + 1.0)], [0.0, 1.0]])     # ay, ψ̇
    D = np.array([[v * B[0, 0]], [0.0]])
    return A, B, C, D


def _lateral_acceleration_response(p, v, f):
    A, B, C, D = _state_space(p, v)
    out = []
    for fi in f:
        s = 2j * math.pi * fi
        out.append((C[0] @ np.linalg.solve(s * np.eye(2) - A, B[:, 0]) + D[0, 0]))
    return np.array(out)


def _bode_errors(run, p, lo=0.2, hi=2.0):
    b = run.extra['bode']
    f = np.asarray(b['f'])
    sel = (f >= lo) & (f <= hi)
    assert sel.sum() >= 3
    errors = {}
    for name, exact in (('yaw_rate', analysis.yaw_rate_frequency_response(p, SPEED, f[sel])),
                        ('lateral_acceleration', _lateral_acceleration_response(p, SPEED, f[sel]))):
        H = np.asarray(b[name])[sel]
        errors[name] = (np.max(np.abs(np.abs(H) / np.abs(exact) - 1.0)),
                        math.degrees(np.max(np.abs(np.angle(H / exact)))))
    return errors


@pytest.mark.parametrize('car', sorted(CARS))
@pytest.mark.parametrize('test', ['iso7401-continuous-sine', 'iso7401-random', 'iso7401-pulse',
                                  'iso7401-swept-sine'])
def test_frequency_response_against_the_transfer_functions(test, car):
    p = CARS[car]
    for direction in ('left', 'right'):
        (run,) = TESTS[test].simulate(p, direction)
        for name, (gain_error, phase_error) in _bode_errors(run, p).items():
            assert gain_error < 0.01, (direction, name, gain_error)
            assert phase_error < 1.0, (direction, name, phase_error)
        # the characteristic values are read off those curves: phase at 1 Hz within 1 deg
        exact1 = analysis.yaw_rate_frequency_response(p, SPEED, 1.0)
        assert math.degrees(abs(run.kpis['yaw_rate_phase_1hz'] - np.angle(exact1))) < 1.0
        assert run.kpis['yaw_rate_gain_1hz'] == pytest.approx(abs(exact1), rel=0.01)
        assert run.kpis['yaw_rate_gain_0hz'] == pytest.approx(analysis.yaw_gain(p, SPEED),
                                                              rel=0.01)
        ay1 = _lateral_acceleration_response(p, SPEED, [1.0])[0]
        assert run.kpis['lateral_acceleration_time_delay_1hz'] == pytest.approx(
            -np.angle(ay1) / (2 * math.pi), abs=math.radians(1.0) / (2 * math.pi))


def _crossing(t, y, level):
    i = int(np.argmax((y - level) * np.sign(level) >= 0))
    return t[i - 1] + (t[i] - t[i - 1]) * (level - y[i - 1]) / (y[i] - y[i - 1])


@pytest.mark.parametrize('car', sorted(CARS))
def test_step_kpis_against_lsim_of_the_same_ramp(car):
    p = CARS[car]
    (run,) = TESTS['iso7401-step'].simulate(p, 'left')
    a = run.run['amplitude']
    # the steady state of 4 m/s², found on the car: ay/δH from 5.46
    assert a * analysis.lateral_acceleration_gain(p, SPEED) == pytest.approx(4.0, rel=1e-9)
    t = np.arange(0.0, 8.0, 1e-4)
    u = a * np.clip((t - 1.0) / (0.1 / 0.8), 0.0, 1.0)     # 10 -> 90 % in 0.1 s, from t = 1 s
    A, B, C, D = _state_space(p, SPEED)
    _, y, _ = signal.lsim((A, B, C, D), u, t)
    ay, yaw = y[:, 0], y[:, 1]
    t50 = 1.0 + 0.5 * 0.125
    for name, resp in (('yaw_rate', yaw), ('lateral_acceleration', ay)):
        steady = resp[-1]
        t90 = _crossing(t, resp, 0.9 * steady)
        assert run.kpis[f'{name}_response_time'] == pytest.approx(t90 - t50, abs=2e-3)
        i = int(np.argmax(resp * np.sign(steady)))
        if i < len(t) - 1:
            assert run.kpis[f'{name}_peak_response_time'] == pytest.approx(t[i] - t50, abs=2e-3)
            assert run.kpis[f'{name}_overshoot'] == pytest.approx(resp[i] / steady - 1, abs=1e-3)
        assert run.kpis[f'{name}_gain'] == pytest.approx(steady / a, rel=1e-6)
    assert run.kpis['steering_wheel_rise_time'] == pytest.approx(0.1, abs=1e-9)


def test_left_and_right_mirror_each_other():
    p = CARS['table52']
    for name in ('iso7401-step', 'iso7401-sine', 'iso7401-pulse'):
        (left,), (right,) = (TESTS[name].simulate(p, d) for d in ('left', 'right'))
        assert right.series.steering_wheel_angle[-2000] == -left.series.steering_wheel_angle[-2000]
        for k, v in left.kpis.items():
            # signed values (ISO 8855) change sign, everything else is the same
            if v is None:
                assert right.kpis[k] is None, (name, k)
                continue
            expected = -v if k.endswith('_steady') else v
            assert right.kpis[k] == pytest.approx(expected, rel=1e-9, abs=1e-12), (name, k)


def test_sine_time_lags_follow_the_phase_at_the_test_frequency():
    """One-period sine at 0.5 Hz: the yaw-rate peak lags the δH peak by about -phase/(2 pi f)
    of the steady transfer function (a one-period input is not steady: within 10 ms)."""
    p = CARS['table52']
    (run,) = TESTS['iso7401-sine'].simulate(p, 'left')
    H = analysis.yaw_rate_frequency_response(p, SPEED, 0.5)
    assert run.kpis['yaw_rate_time_lag'] == pytest.approx(-np.angle(H) / (2 * math.pi * 0.5),
                                                          abs=0.01)


def test_random_input_is_seeded_and_band_limited():
    a = maneuvers.RandomSteer(0.01, 3.0, 60.0, 1.0, seed=5)
    t = np.arange(0.0, 62.0, 1e-3)
    x = a(t)
    assert np.array_equal(x, maneuvers.RandomSteer(0.01, 3.0, 60.0, 1.0, seed=5)(t))
    assert not np.array_equal(x, maneuvers.RandomSteer(0.01, 3.0, 60.0, 1.0, seed=6)(t))
    X = np.abs(np.fft.rfft(x))
    f = np.fft.rfftfreq(len(x), 1e-3)
    assert X[f > 4.0].max() < 0.02 * X[f < 3.0].max()      # only the fades leak
    assert x[0] == 0.0 and x[-1] == 0.0
    assert np.std(x[(t > 3) & (t < 59)]) == pytest.approx(0.01, rel=0.05)


def test_the_iso7401_profiles_are_live_manoeuvres_too():
    """vehicle_sim_maneuver sends the same random and pulse commands (scalar calls) that the
    offline test integrates (array calls)."""
    t = np.arange(0.0, 12.0, 0.01)
    m = maneuvers.build('random_steer', {'speed': SPEED, 'rms': 0.05, 'length': 10.0,
                                         'seed': 7401})
    assert m.duration == pytest.approx(1.0 + 10.0 + maneuvers.SETTLE_TIME)
    live = np.array([m.command(ti).value for ti in t])
    assert np.array_equal(live, m.profile(t))
    p = maneuvers.build('pulse_steer', {'speed': SPEED, 'amplitude': 0.2, 'width': 0.4})
    assert p.command(1.2).value == pytest.approx(0.2) and p.command(1.5).value == 0.0
    assert p.command(1.1).value == pytest.approx(0.1)


def test_unknown_option_is_one_line():
    with pytest.raises(ValueError, match="unknown option 'sped'"):
        TESTS['iso7401-step'].simulate(CARS['table52'], 'left', sped=20.0)
    with pytest.raises(ValueError, match="'speed' must be a number"):
        TESTS['iso7401-step'].simulate(CARS['table52'], 'left', speed='fast')
    with pytest.raises(ValueError, match="'rise_time' = 0 must be > 0"):
        TESTS['iso7401-step'].simulate(CARS['table52'], 'left', rise_time=0.0)
    with pytest.raises(ValueError, match="'start_time' = -1 must be >= 0"):
        TESTS['iso7401-step'].simulate(CARS['table52'], 'left', start_time=-1.0)
    with pytest.raises(kpis.KpiError):
        kpis.step_kpis(np.arange(3.0), np.zeros(3), np.ones(3))
