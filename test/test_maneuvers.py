"""Manoeuvre profiles against hand-computed values (vehicle_sim/maneuvers.py, no ROS).

The profiles are closed-form arithmetic, so the expected values below are worked out by hand
and compared to 1e-12 (a few ulps of the numbers involved).
"""
import math
import pathlib

import numpy as np
import pytest

from vehicle_sim import maneuvers
from vehicle_sim.maneuvers import ANGLE, TORQUE, ManeuverError, Runner, build

TOL = 1e-12
DEG = math.pi / 180.0
V80 = 80 / 3.6


def value(m, t):
    return m.command(t).value


def test_step_steer_angle_ramps_at_500_deg_per_s_by_default():
    m = build('step_steer', {'speed': V80, 'amplitude': 30 * DEG})
    assert m.mode == ANGLE and m.speed == V80
    assert value(m, 0.5) == 0.0                       # before start_time = 1 s
    assert value(m, 1.03) == pytest.approx(15 * DEG, abs=TOL)   # 0.03 s * 500 deg/s
    assert value(m, 1.06) == pytest.approx(30 * DEG, abs=TOL)   # ramp ends: 30/500 = 0.06 s
    assert value(m, 3.0) == pytest.approx(30 * DEG, abs=TOL)
    # default duration: the ramp end (1.06 s) plus SETTLE_TIME (3 s)
    assert m.duration == pytest.approx(4.06, abs=TOL)


def test_step_steer_negative_amplitude_mirrors():
    m = build('step_steer', {'speed': V80, 'amplitude': -0.2, 'rate': 1.0, 'start_time': 0.0})
    assert value(m, 0.1) == pytest.approx(-0.1, abs=TOL)
    assert value(m, 0.5) == pytest.approx(-0.2, abs=TOL)


def test_step_steer_torque_mode_default_rate_100_nm_per_s():
    m = build('step_steer', {'speed': 20.0, 'amplitude': 2.0, 'mode': TORQUE})
    assert m.command(1.01) == maneuvers.Command(20.0, TORQUE, pytest.approx(1.0, abs=TOL))
    assert value(m, 1.5) == 2.0


def test_ramp_steer_with_and_without_limit():
    m = build('ramp_steer', {'speed': 10.0, 'rate': 0.01})
    assert value(m, 1.0) == 0.0
    assert value(m, 11.0) == pytest.approx(0.1, abs=TOL)         # 10 s * 0.01 rad/s
    assert m.duration == maneuvers.OPEN_ENDED_DURATION           # never constant
    limited = build('ramp_steer', {'speed': 10.0, 'rate': -0.01, 'limit': 0.05})
    assert value(limited, 4.0) == pytest.approx(-0.03, abs=TOL)
    assert value(limited, 11.0) == pytest.approx(-0.05, abs=TOL)
    assert limited.duration == pytest.approx(1 + 5 + 3, abs=TOL)  # start + 0.05/0.01 + settle


def test_sine_steer_one_period_then_zero():
    m = build('sine_steer', {'speed': V80, 'amplitude': 0.1, 'frequency': 0.5})
    assert value(m, 1.5) == pytest.approx(0.1, abs=TOL)     # quarter period of 2 s
    assert value(m, 2.0) == pytest.approx(0.0, abs=TOL)
    assert value(m, 2.5) == pytest.approx(-0.1, abs=TOL)
    assert value(m, 3.0) == 0.0                              # one period ends at 1 + 2 s
    assert m.duration == pytest.approx(6.0, abs=TOL)


def test_sine_steer_half_periods_and_continuous():
    m = build('sine_steer', {'speed': V80, 'amplitude': 0.1, 'frequency': 0.5, 'cycles': 1.5})
    assert value(m, 3.5) == pytest.approx(0.1, abs=TOL)     # sin(2 pi 0.5 2.5) = sin(2.5 pi)
    assert value(m, 4.0) == 0.0
    endless = build('sine_steer', {'speed': V80, 'amplitude': 0.1, 'cycles': math.inf})
    assert value(endless, 101.5) == pytest.approx(0.1, abs=1e-10)   # 100 s = 50 periods later
    assert endless.duration == maneuvers.OPEN_ENDED_DURATION


def test_sweep_phase_by_hand():
    # f0 = 1 Hz, f1 = 3 Hz, T = 1 s: phase/(2 pi) = tau + tau^2, 2 cycles at T (a zero crossing)
    m = build('sweep_steer', {'speed': V80, 'amplitude': 0.2, 'start_frequency': 1.0,
                              'end_frequency': 3.0, 'sweep_time': 1.0, 'start_time': 0.0})
    assert value(m, 0.5) == pytest.approx(0.2 * math.sin(2 * math.pi * 0.75), abs=TOL)
    assert value(m, 0.25) == pytest.approx(0.2 * math.sin(2 * math.pi * 0.3125), abs=TOL)
    assert m.profile.constant_after == pytest.approx(1.0, abs=TOL)
    assert value(m, 1.0) == 0.0


def test_sweep_runs_on_to_its_next_zero_crossing():
    # f0 = 1, f1 = 1.5, T = 1: phase/(2 pi) = tau + tau^2/4 is 1.25 at T; next half cycle is
    # 1.5 at tau = 2 (sqrt(2.5) - 1) = 1.16228 s
    m = build('sweep_steer', {'speed': V80, 'amplitude': 0.2, 'start_frequency': 1.0,
                              'end_frequency': 1.5, 'sweep_time': 1.0, 'start_time': 0.0})
    end = 2 * (math.sqrt(2.5) - 1)
    assert m.profile.constant_after == pytest.approx(end, abs=TOL)
    assert value(m, 1.1) == pytest.approx(0.2 * math.sin(2 * math.pi * (1.1 + 1.21 / 4)),
                                          abs=TOL)
    assert abs(value(m, end - 1e-6)) < 0.2 * 2 * math.pi * 1.6 * 1e-6   # |dv/dt| <= 2 pi f A
    # constant frequency (f0 = f1 = 2 Hz, T = 1.1 s): 4.4 half cycles -> ends after 5, 1.25 s
    flat = build('sweep_steer', {'speed': V80, 'amplitude': 0.2, 'start_frequency': 2.0,
                                 'end_frequency': 2.0, 'sweep_time': 1.1, 'start_time': 0.0})
    assert flat.profile.constant_after == pytest.approx(1.25, abs=TOL)


def test_hold_is_constant_from_zero():
    m = build('hold', {'speed': 5.0, 'amplitude': 3.0, 'mode': TORQUE})
    assert [value(m, t) for t in (0.0, 1.0, 100.0)] == [3.0, 3.0, 3.0]
    assert m.duration == maneuvers.SETTLE_TIME


def test_release_lets_go_at_release_time():
    m = build('release', {'speed': V80, 'amplitude': 40 * DEG})
    assert m.command(2.0) == maneuvers.Command(V80, ANGLE, pytest.approx(40 * DEG, abs=TOL))
    assert m.command(4.0) == maneuvers.Command(V80, TORQUE, 0.0)
    assert m.duration == pytest.approx(4.0 + 3.0, abs=TOL)


def test_release_time_works_on_any_manoeuvre():
    m = build('sine_steer', {'speed': V80, 'amplitude': 0.1, 'release_time': 1.5})
    assert m.command(1.25).mode == ANGLE
    assert m.command(1.5) == maneuvers.Command(V80, TORQUE, 0.0)
    assert m.duration == pytest.approx(4.5, abs=TOL)


def test_explicit_duration_wins():
    assert build('hold', {'speed': 5.0, 'amplitude': 0.1, 'duration': 12.5}).duration == 12.5


@pytest.mark.parametrize('name, options, words', [
    ('step_steer', {'speed': V80}, "'amplitude' [rad] is required"),
    ('step_steer', {'speed': V80, 'mode': TORQUE}, "'amplitude' [N m] is required"),
    ('step_steer', {'amplitude': 0.1}, "'speed' [m/s] is required"),
    ('step_steer', {'speed': -1.0, 'amplitude': 0.1}, "'speed' = -1 m/s must be >= 0"),
    ('step_steer', {'speed': V80, 'amplitude': math.nan}, "'amplitude' must be finite"),
    ('step_steer', {'speed': V80, 'amplitude': 0.1, 'rate': 0.0}, "'rate' = 0 rad/s must be > 0"),
    ('step_steer', {'speed': V80, 'amplitude': 0.1, 'frequency': 1.0},
     "unknown option 'frequency'"),
    ('step_steer', {'speed': V80, 'amplitude': 0.1, 'mode': 'force'}, "'mode' = 'force'"),
    ('step_steer', {'speed': V80, 'amplitude': '3'}, "'amplitude' must be a number"),
    ('release', {'speed': V80, 'amplitude': 0.1, 'mode': TORQUE}, "'mode' = 'torque'"),
    ('sine_steer', {'speed': V80, 'amplitude': 0.1, 'cycles': 0.3}, "'cycles' = 0.3"),
    ('ramp_steer', {'speed': V80, 'rate': 0.0}, "'rate' must not be 0"),
    ('slalom', {}, "unknown manoeuvre 'slalom'"),
])
def test_bad_options_name_the_option(name, options, words):
    with pytest.raises(ManeuverError, match='^[^\n]*$') as err:
        build(name, options)
    assert words in str(err.value)


def test_runner_waits_for_the_speed_then_plays_in_sim_time():
    m = build('step_steer', {'speed': 25.0, 'amplitude': 0.1, 'rate': 1.0, 'start_time': 0.0,
                             'duration': 1.0})
    runner = Runner(m)
    wheel = (0.0, 0.0)
    # speed not reached: the profile is held at t = 0 (here 0 rad), speed_cmd already 25 m/s
    assert runner.command(10.0, 22.0, wheel) == maneuvers.Command(25.0, ANGLE, 0.0)
    assert runner.command(10.5, 24.98, wheel) == maneuvers.Command(25.0, ANGLE, 0.0)
    # within SPEED_TOLERANCE (0.01 m/s): the profile starts at this time, 11 s
    assert runner.command(11.0, 24.995, wheel).value == 0.0
    assert runner.command(11.05, 25.0, wheel).value == pytest.approx(0.05, abs=TOL)
    # the ramp ends at t = 0.1 s; the simulator shows the final 0.1 rad only at t = 0.3 s
    assert runner.command(11.2, 25.0, (0.09, 1.0)).value == pytest.approx(0.1, abs=TOL)
    assert runner.command(11.3, 25.0, (0.1, 1.0)).value == pytest.approx(0.1, abs=TOL)
    # the 0.9 s steady tail counts from 11.3 s: still holding at t = duration + 0.1 s
    assert runner.command(12.1, 25.0, (0.1, 1.0)) == maneuvers.Command(25.0, ANGLE, 0.1)
    assert runner.command(12.2, 25.0, (0.1, 1.0)) is None


def test_runner_watches_the_torque_in_torque_mode():
    m = build('release', {'speed': 25.0, 'amplitude': 0.1, 'start_time': 0.0, 'release_time': 0.5,
                          'duration': 1.0})
    runner = Runner(m)
    runner.command(0.0, 25.0, (0.0, 0.0))
    # before the release a zero torque does not count as the final command (torque mode, 0 N m)
    assert runner.command(0.4, 25.0, (0.1, 0.0)).mode == ANGLE
    assert runner.command(0.6, 25.0, (0.1, 2.0)) == maneuvers.Command(25.0, TORQUE, 0.0)
    assert runner.command(0.7, 25.0, (0.1, 0.0)).mode == TORQUE      # applied at 0.7 s
    assert runner.command(1.1, 25.0, (0.05, 0.0)) is not None          # tail 0.5 s from 0.7
    assert runner.command(1.2, 25.0, (0.04, 0.0)) is None


def test_runner_ends_at_duration_when_the_command_never_settles():
    m = build('sine_steer', {'speed': 25.0, 'amplitude': 0.1, 'cycles': math.inf,
                             'duration': 2.0})
    runner = Runner(m)
    runner.command(0.0, 25.0, (None, None))
    assert runner.command(2.0, 25.0, (None, None)) is not None
    assert runner.command(2.01, 25.0, (None, None)) is None


def test_docs_cover_every_manoeuvre_and_option():
    text = (pathlib.Path(__file__).resolve().parents[1] / 'docs' / 'maneuvers.md').read_text()
    for mtype in maneuvers.MANEUVERS.values():
        assert f'| `{mtype.name}` |' in text
        for option in mtype.all_options:
            assert '`--' + option.name.replace('_', '-') + '`' in text, option.name


# ----- the profiles on arrays of times (the standard tests' open-loop inputs) -----
# The formulas standard_tests/iso7401.py evaluated with its own copies of these profiles until
# it used maneuvers' (written out again here as they stood): the ISO 7401 runs, and so their
# KPIs, must not change in a single bit.

def _old_iso7401_step(a, rise_time, start, t):
    return a * np.clip((np.asarray(t) - start) / (rise_time / 0.8), 0.0, 1.0)


def _old_iso7401_sine(a, f, start, cycles, t):
    tau = np.asarray(t) - start
    on = (tau >= 0.0) & (tau < cycles / f)
    return np.where(on, a * np.sin(2.0 * math.pi * f * tau), 0.0)


def _old_iso7401_swept_sine(a, f0, f1, sweep_time, start, t):
    tau = np.asarray(t) - start
    length = maneuvers.Sweep(a, f0, f1, sweep_time, 0.0).constant_after
    on = (tau >= 0.0) & (tau < length)
    return np.where(on, a * np.sin(2.0 * math.pi * (f0 * tau + (f1 - f0) * tau * tau
                                                    / (2.0 * sweep_time))), 0.0)


# the grids `simulate` samples at (t_k = k h): 1 kHz and 500 Hz, 60 s
GRIDS = [np.arange(60001) * 1e-3, np.arange(30001) * 2e-3]


def test_step_on_arrays_by_hand_and_as_iso7401_had_it():
    # 0.8 rad with a 0.2 s rise time: the whole ramp lasts 0.25 s from 1 s
    p = maneuvers.Step(0.8, 0.2, 1.0)
    assert list(p(np.array([0.5, 1.0, 1.125, 1.25, 3.0]))) == [0.0, 0.0, 0.4, 0.8, 0.8]
    assert p(1.0625) == pytest.approx(0.2, abs=TOL) and p.constant_after == 1.25
    for t in GRIDS:
        for a, rise, start in ((0.8, 0.2, 1.0), (-0.137, 0.15, 1.0), (0.05, 0.3, 0.7)):
            np.testing.assert_array_equal(maneuvers.Step(a, rise, start)(t),
                                          _old_iso7401_step(a, rise, start, t))


def test_ramp_on_arrays_equals_its_scalar_values():
    p = maneuvers.Ramp(1.0, 0.5, 0.25)          # 0.5 rad/s from 1 s, held at 0.25 rad from 1.5 s
    assert list(p(np.array([0.0, 1.0, 1.5, 2.0]))) == [0.0, 0.0, 0.25, 0.25]
    assert p(np.array([1.2]))[0] == pytest.approx(0.1, abs=TOL)
    t = GRIDS[0][:4000]
    for q in (p, maneuvers.Ramp(1.0, -2.0), maneuvers.Ramp(0.3, 8.7, 0.52)):
        np.testing.assert_array_equal(q(t), [q(float(x)) for x in t])


def test_sine_on_arrays_by_hand_and_as_iso7401_had_it():
    # 2 sin(2 pi 0.25 (t - 1)) for one 4 s period: a quarter period (1 s) in, the peak
    p = maneuvers.Sine(2.0, 0.25, 1.0, 1.0)
    v = p(np.array([0.5, 1.0, 1.5, 2.0, 4.0, 5.0, 6.0]))
    np.testing.assert_allclose(v, [0.0, 0.0, math.sqrt(2.0), 2.0, -2.0, 0.0, 0.0],
                               rtol=0, atol=TOL)
    for t in GRIDS:
        for a, f, start, cycles in ((2.0, 0.25, 1.0, 1.0), (-0.0931, 0.5, 1.0, 1.0),
                                    (0.07, 1.7, 0.5, 3.0)):
            new = maneuvers.Sine(a, f, start, cycles)
            np.testing.assert_array_equal(new(t), _old_iso7401_sine(a, f, start, cycles, t))
            # the live (scalar, math.sin) path agrees to a rounding of sin
            np.testing.assert_allclose(new(t[::97]), [new(float(x)) for x in t[::97]],
                                       rtol=0, atol=4e-16 * abs(a))


def test_sweep_on_arrays_by_hand_and_as_iso7401_had_it():
    # phase/2pi = 0.5 tau + 0.25 tau^2: 2 cycles at T = 2 s, so it ends right there
    p = maneuvers.Sweep(1.0, 0.5, 1.5, 2.0, 0.0)
    assert p.length == pytest.approx(2.0, abs=TOL)
    v = p(np.array([-0.1, 1.0, 2.5]))            # tau = 1: 0.75 cycles, sin(3 pi / 2)
    np.testing.assert_allclose(v, [0.0, -1.0, 0.0], rtol=0, atol=TOL)
    for t in GRIDS:
        for args in ((1.0, 0.5, 1.5, 2.0, 0.0), (0.0412, 0.1, 3.0, 40.0, 1.0),
                     (-0.03, 0.2, 2.0, 17.3, 1.0)):
            new = maneuvers.Sweep(*args)
            np.testing.assert_array_equal(new(t), _old_iso7401_swept_sine(*args, t))
            np.testing.assert_allclose(new(t[::97]), [new(float(x)) for x in t[::97]],
                                       rtol=0, atol=4e-16 * abs(args[0]))
