"""FMVSS 126 sine with dwell: the regulation's amplitude series, profile and timing
computed by hand (GB/T 30677-2014 7.4-7.10 / FMVSS 126 S7.11), the KPIs on synthetic signals
with known answers, and the simulated series on the default car."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helpers_model as H  # noqa: E402

from vehicle_sim.standard_tests import TESTS, Series, fmvss126 as F  # noqa: E402

DEG = math.pi / 180.0
T = 1.0 / 0.7
W = 2.0 * math.pi * 0.7


@pytest.mark.parametrize('A_deg, expected_deg', [
    (50.0, [75.0 + 25.0 * k for k in range(10)]),                  # 6.5 A = 325 > 300: ends at 300
    (45.0, [67.5 + 22.5 * k for k in range(11)]),                  # 6.5 A = 292.5 deg
    (47.0, [70.5 + 23.5 * k for k in range(10)] + [300.0]),        # 305.5 > 300 -> 300
    (20.0, [30.0 + 10.0 * k for k in range(25)]),                  # 270 deg > 6.5 A = 130
])
def test_amplitude_series(A_deg, expected_deg):
    got = F.amplitude_series(A_deg * DEG)
    np.testing.assert_allclose(np.array(got) / DEG, expected_deg, rtol=1e-12)


def test_profile():
    A = 1.0
    t = np.array([T / 4, 0.75 * T, 0.75 * T + 0.25, 0.75 * T + 0.5 + T / 8, T + 0.5, T + 1.0, -0.1])
    np.testing.assert_allclose(F.sine_with_dwell(t, A),
                               [1.0, -1.0, -1.0, -math.cos(math.pi / 4), 0.0, 0.0, 0.0],
                               atol=1e-12)


def synthetic(A=100 * DEG, lead=2.0, after=3.0, h=1e-3, gain=0.3, q=0.2, tau=0.4, a0=None,
              offset=0.0):
    """dH = the SwD profile from t = lead; yaw rate = gain * dH delayed 0.1 s plus, from the
    delayed COS t_e on, -gain A q (1 - exp(-(t - t_e)/tau)); ay = a0 from BOS on (or 0)."""
    t = np.arange(0.0, lead + T + 0.5 + after, h)
    sw = F.sine_with_dwell(t - lead, A)
    t_e = lead + T + 0.5 + 0.1
    r = gain * F.sine_with_dwell(t - lead - 0.1, A)
    r = r - np.where(t >= t_e, gain * A * q * (1.0 - np.exp(-(t - t_e) / tau)), 0.0)
    bos = lead + math.asin(5 * DEG / A) / W
    ay = np.zeros_like(t) if a0 is None else np.where(t >= lead, a0, 0.0)
    return Series(t=t, steering_wheel_angle=sw + offset, yaw_rate=r + offset,
                  lateral_acceleration=ay + offset), bos, lead + T + 0.5


def test_worked_timing_unfiltered():
    """BOS: A sin(w (t - lead)) = 5 deg; COS: lead + T + dwell (the profile's own end). dH
    reaches zero at COS and stays there, so between samples the crossing is found at the first
    sample on zero: within one sample (1 ms) after COS."""
    s, bos, cos_ = synthetic()
    k = F.evaluate(s, filter=False)
    assert k['bos_time'] == pytest.approx(bos, abs=1e-6)
    assert 0.0 <= k['cos_time'] - cos_ <= 1e-3 + 1e-12
    assert bos == pytest.approx(2.0 + 0.05002 / W, abs=1e-6)       # asin(0.05) = 0.050021
    assert cos_ == pytest.approx(3.928571, abs=1e-6)


def test_worked_timing_filtered():
    """The 10 Hz 12-pole phaseless filter leaves the smooth parts of dH as they are and
    rounds the kinks at the start and end of steer over its impulse response (~1/(2 x 10 Hz)
    = 50 ms): BOS, on the rounded start, and COS, at the end kink, move by a fraction of it."""
    s, bos, cos_ = synthetic()
    k = F.evaluate(s)
    assert abs(k['bos_time'] - bos) < 0.005
    assert abs(k['cos_time'] - cos_) < 0.020
    # zeroing: constant offsets on every signal change nothing (1 s before the steer)
    k2 = F.evaluate(synthetic(offset=0.02)[0])
    for key in ('bos_time', 'cos_time', 'yaw_rate_ratio_1s', 'yaw_rate_ratio_1_75s'):
        assert k2[key] == pytest.approx(k[key], abs=1e-9)


def test_yaw_rate_ratios_and_displacement_by_hand():
    """Peak = the dwell plateau of the delayed yaw rate, -gain A; at COS + 1 s the tail is
    -gain A q (1 - exp(-0.9/tau)) (t_e = COS + 0.1), so YRR_1 = q (1 - exp(-0.9/tau)) and
    YRR_1.75 = q (1 - exp(-1.65/tau)); displacement of an ay constant from before BOS on = a0 1.07^2 / 2.
    COS is found up to one sample (1 ms, see above) late, which moves YRR_1 by at most
    |d YRR/dt| 1 ms = q exp(-0.9/tau)/tau * 1e-3 = 5.3e-5."""
    q, tau, a0 = 0.2, 0.4, 3.0
    s, bos, cos_ = synthetic(q=q, tau=tau, a0=a0)
    k = F.evaluate(s, filter=False)
    assert k['peak_yaw_rate'] == pytest.approx(-0.3 * 100 * DEG, rel=1e-12)
    assert k['yaw_rate_ratio_1s'] == pytest.approx(q * (1 - math.exp(-0.9 / tau)), abs=6e-5)
    assert k['yaw_rate_ratio_1_75s'] == pytest.approx(q * (1 - math.exp(-1.65 / tau)), abs=6e-5)
    assert k['lateral_displacement'] == pytest.approx(a0 * 1.07 ** 2 / 2, rel=1e-6)
    # limits: 0.2 (1 - e^-2.25) = 0.179 <= 0.35, 0.2 (1 - e^-4.125) = 0.197 <= 0.20: passes
    assert k['passed']
    assert not F.evaluate(synthetic(q=0.25, tau=tau)[0], filter=False)['passed']
    # responsiveness applies from 5 A on: with A = 20 deg this 100 deg run must reach 1.83 m
    k = F.evaluate(s, filter=False, sis_amplitude=20 * DEG, displacement_limit=1.83)
    assert k['passed'] is (a0 * 1.07 ** 2 / 2 >= 1.83)
    k = F.evaluate(synthetic(q=q, tau=tau, a0=1.0)[0], filter=False, sis_amplitude=20 * DEG,
                   displacement_limit=1.83)
    assert not k['passed']


def test_right_first_is_the_mirror_image():
    s, _, _ = synthetic(a0=2.0)
    m = Series(t=s.t, steering_wheel_angle=-s.steering_wheel_angle, yaw_rate=-s.yaw_rate,
               lateral_acceleration=-s.lateral_acceleration)
    a, b = F.evaluate(s), F.evaluate(m)
    for key in ('yaw_rate_ratio_1s', 'yaw_rate_ratio_1_75s', 'lateral_displacement',
                'bos_time', 'cos_time'):
        assert b[key] == pytest.approx(a[key], abs=1e-12)
    assert b['peak_yaw_rate'] == pytest.approx(-a['peak_yaw_rate'], abs=1e-12)


def test_simulated_series_on_the_default_car():
    """A from the SIS against the closed form: the steady dH for 0.3 g (5.45, 5.29:
    ay/dH = v psi'/dH) is reached later on a ramp by the car's lag (< 0.2 s), so A lies
    between A_ss and A_ss + 13.5 deg/s * 0.2 s; at 1 deg/s within 0.2 deg (+ 0.05 rounding)."""
    p = H.load('default.yaml')
    car = H.Car.of(p)
    v = 80 / 3.6
    A_ss = 0.3 * 9.80665 / (v * car.yaw_gain(v))
    o = dict(F.DEFAULTS)
    A = F.sis_amplitude(p, o)
    assert A_ss < A < A_ss + 13.5 * DEG * 0.2
    o['sis_rate'] = 1.0 * DEG
    assert F.sis_amplitude(p, o) == pytest.approx(A_ss, abs=0.25 * DEG)
    runs = TESTS['fmvss126-sine-with-dwell'].simulate(p, 'right')
    assert [r.run['amplitude'] for r in runs] == pytest.approx(F.amplitude_series(A))
    for r in runs:
        assert r.direction == 'right' and r.run['speed'] == pytest.approx(v)
        assert r.kpis['passed'], r.run          # a linear car does not spin
        assert r.kpis['peak_yaw_rate'] > 0.0    # right first: the reversal turns left
        assert r.kpis['cos_time'] == pytest.approx(2.0 + T + 0.5, abs=0.02)
        if r.run['amplitude'] >= 5 * A:
            assert r.kpis['lateral_displacement'] >= 1.83
