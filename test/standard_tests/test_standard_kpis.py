"""standard_tests/kpis.py on synthetic signals whose KPIs are known by hand.

Every expected value is a closed form written here (or a root of one, found by bisection), never
a number the code under test produced.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_sim.standard_tests import kpis

DT = 1e-3


def _ramp_input(t, t50=1.0, rise=0.1):
    """A steering ramp from 0 to 1, 50 % at t50, rising over `rise` seconds."""
    return np.clip((t - (t50 - rise / 2)) / rise, 0.0, 1.0)


def test_first_order_step_response_time_is_tau_ln10():
    tau = 0.1
    t = np.arange(0.0, 6.0, DT)
    x = _ramp_input(t)
    y = np.where(t > 1.0, 1.0 - np.exp(-(t - 1.0) / tau), 0.0)
    k = kpis.step_kpis(t, 2.0 * x, 0.5 * y)
    assert k.time_origin == pytest.approx(1.0, abs=1e-9)
    # 1 - exp(-T/tau) = 0.9  <=>  T = tau ln 10
    assert k.response_time == pytest.approx(tau * math.log(10.0), abs=1e-5)
    assert k.overshoot == pytest.approx(0.0, abs=1e-12)
    assert k.gain == pytest.approx(0.25, rel=1e-6)


def _second_order(t, zeta, wn):
    wd = wn * math.sqrt(1 - zeta ** 2)
    return 1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2)
                                           * np.sin(wd * t))


def _bisect(f, a, b):
    for _ in range(200):
        m = 0.5 * (a + b)
        if (f(a) < 0) == (f(m) < 0):
            a = m
        else:
            b = m
    return 0.5 * (a + b)


@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_second_order_step_peak_overshoot_and_90_percent_time(sign):
    zeta, wn = 0.4, 2 * math.pi * 1.2
    t = np.arange(0.0, 8.0, DT)
    x = sign * _ramp_input(t, t50=1.0, rise=0.05)
    y = sign * np.where(t > 1.0, _second_order(np.maximum(t - 1.0, 0.0), zeta, wn), 0.0)
    k = kpis.step_kpis(t, x, y, steady_window=0.5)
    wd = wn * math.sqrt(1 - zeta ** 2)
    assert k.peak_response_time == pytest.approx(math.pi / wd, abs=1e-5)
    assert k.overshoot == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)),
                                        abs=1e-4)
    t90 = _bisect(lambda s: float(_second_order(np.array([s]), zeta, wn)[0]) - 0.9, 0.0,
                  math.pi / wd)
    assert k.response_time == pytest.approx(t90, abs=1e-5)


def test_sine_pair_gain_and_phase():
    f, gain, phase = 0.7, 3.2, -0.6
    t = np.arange(0.0, 10.0 / f, DT)
    x = 0.05 * np.sin(2 * math.pi * f * t) + 0.01
    y = 0.05 * gain * np.sin(2 * math.pi * f * t + phase) - 0.3
    H = kpis.sine_response(t, x, y, f)
    assert abs(H) == pytest.approx(gain, rel=1e-9)
    assert np.angle(H) == pytest.approx(phase, abs=1e-9)


def _first_order_filter(x, a, delay=0):
    """y[n] = a y[n-1] + (1-a) x[n-delay]: H(e^jw) = (1-a) e^{-jw delay} / (1 - a e^{-jw})."""
    y = np.zeros_like(x)
    for n in range(1, len(x)):
        y[n] = a * y[n - 1] + (1 - a) * (x[n - delay] if n >= delay else 0.0)
    return y


def test_cross_spectrum_of_random_input_through_a_known_filter():
    rng = np.random.default_rng(3)
    dt = 0.01
    x = rng.standard_normal(60000)
    a = math.exp(-dt / 0.2)
    y = _first_order_filter(x, a, delay=3)
    t = np.arange(len(x)) * dt
    f, H, coh = kpis.cross_spectrum_response(t, x, y, segment_time=40.96)
    sel = (f > 0.2) & (f < 2.0)
    w = 2 * math.pi * f[sel] * dt
    exact = (1 - a) * np.exp(-3j * w) / (1 - a * np.exp(-1j * w))
    assert np.abs(H[sel]) == pytest.approx(np.abs(exact), rel=0.01)
    assert np.max(np.abs(np.angle(H[sel] / exact))) < math.radians(1.0)
    assert np.min(coh[sel]) > 0.99


def test_transient_response_of_a_pulse():
    dt = 0.005
    t = np.arange(0.0, 60.0, dt)
    x = np.where((t > 1.0) & (t < 1.4), np.sin(math.pi * (t - 1.0) / 0.4), 0.0)
    a = math.exp(-dt / 0.15)
    y = _first_order_filter(x, a)
    f, H = kpis.transient_response(t, x, y)
    sel = (f > 0.2) & (f < 2.0)
    w = 2 * math.pi * f[sel] * dt
    exact = (1 - a) / (1 - a * np.exp(-1j * w))
    assert np.abs(H[sel] / exact - 1).max() < 1e-6


def test_frequency_kpis_of_a_second_order_system():
    zeta, wn, g0 = 0.3, 2 * math.pi * 1.1, 0.25
    f = np.linspace(0.05, 4.0, 800)
    s = 2j * math.pi * f
    H = g0 / (1 + 2 * zeta * s / wn + (s / wn) ** 2)
    k = kpis.frequency_kpis(f, H, 'yaw_rate')
    fr = wn * math.sqrt(1 - 2 * zeta ** 2) / (2 * math.pi)                   # |H| maximum
    assert k['yaw_rate_gain_0hz'] == pytest.approx(g0, rel=1e-3)   # f^6 term of |H| ignored
    assert k['yaw_rate_resonance_frequency'] == pytest.approx(fr, abs=1e-4)
    assert k['yaw_rate_resonance_peak_ratio'] == pytest.approx(
        1 / (2 * zeta * math.sqrt(1 - zeta ** 2)), rel=1e-3)    # through gain_0hz
    w1 = 2 * math.pi
    phase1 = -math.atan2(2 * zeta * w1 / wn, 1 - (w1 / wn) ** 2)
    assert k['yaw_rate_phase_1hz'] == pytest.approx(phase1, abs=1e-4)
    assert k['yaw_rate_time_delay_1hz'] == pytest.approx(-phase1 / w1, abs=1e-4)
    # a first-order low-pass has no resonance
    k1 = kpis.frequency_kpis(f, 1 / (1 + 0.1 * s), 'ay')
    assert k1['ay_resonance_frequency'] is None and k1['ay_resonance_peak_ratio'] is None


def test_gradient_of_a_line_in_a_range():
    x = np.linspace(-5, 5, 101)
    y = np.where(np.abs(x) < 2, 0.7 * x + 0.1, 9.0)
    slope, icpt = kpis.gradient(x, y, (-1.9, 1.9))
    assert slope == pytest.approx(0.7, rel=1e-12) and icpt == pytest.approx(0.1, abs=1e-12)


def test_ellipse_loop_widths_and_gradient():
    A, B, phi = 2.0, 3.0, 0.3
    wt = np.linspace(0, 4 * math.pi, 40001)
    x, y = A * np.sin(wt), B * np.sin(wt + phi)
    # x = 0 rising at wt = 0 (y = B sin phi), falling at wt = pi (y = -B sin phi)
    assert kpis.loop_width(x, y, 0.0) == pytest.approx(2 * B * math.sin(phi), rel=1e-6)
    # y = 0 at wt = -phi (x = -A sin phi) and pi - phi (x = A sin phi)
    assert kpis.loop_width(y, x, 0.0) == pytest.approx(2 * A * math.sin(phi), rel=1e-6)
    assert kpis.loop_value(x, y, 0.0) == pytest.approx(0.0, abs=1e-6)
    # slope at x = 0 on both branches: B cos(phi) / A
    assert kpis.branch_gradient(x, y, 0.0, 0.01 * A) == pytest.approx(B * math.cos(phi) / A,
                                                                     rel=1e-4)


def test_parallelogram_loop():
    """y = k x + c on the rising branch, k x - c on the falling one: width 2c, gradient k."""
    k, c = 1.5, 0.2
    wt = np.linspace(0, 4 * math.pi, 8001)
    x = np.sin(wt)
    y = k * x + c * np.sign(np.cos(wt))
    assert kpis.loop_width(x, y) == pytest.approx(2 * c, rel=1e-9)
    assert kpis.branch_gradient(x, y, 0.0, 0.2) == pytest.approx(k, rel=1e-9)


def test_log_decrement_and_damping_ratio():
    zeta, wn = 0.15, 5.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    t = np.arange(0.0, 10.0, DT)
    y = np.exp(-zeta * wn * t) * np.cos(wd * t)
    peaks = []
    after = 0.1
    for _ in range(4):
        tp, yp = kpis.peak(t, y, after=after)
        peaks.append(yp)
        after = tp + 0.5 * 2 * math.pi / wd
    lam = kpis.log_decrement(peaks)
    # successive maxima of e^{-zeta wn t} cos(wd t - ...) are one period 2pi/wd apart
    assert lam == pytest.approx(2 * math.pi * zeta / math.sqrt(1 - zeta ** 2), rel=1e-4)
    assert kpis.damping_ratio(lam) == pytest.approx(zeta, rel=1e-4)


def test_errors_are_one_line():
    t = np.arange(0, 1, DT)
    with pytest.raises(kpis.KpiError, match='both ways'):
        kpis.loop_width(t, t)
    with pytest.raises(kpis.KpiError, match='zero'):
        kpis.step_kpis(t, 0 * t, t)


# --------------------------------------------------------------------------------------------
# ISO 19364-style tolerance band (report overlays of a measured run)
# --------------------------------------------------------------------------------------------
def test_tolerance_band_boundaries_of_a_level_and_a_diagonal_line():
    """Level line y = -2 (gains act on |y|): eps_y = 0.1 + 0.1 * 2 = 0.3 straight up and down.
    Diagonal y = x, eps_x = eps_y = e = 0.2 (no gains): d = e sqrt(dx² + dy²) = e sqrt(2) dx,
    so each boundary lies e/sqrt(2) along the normal (-1, 1)/sqrt(2) and its opposite."""
    x = np.linspace(0.0, 10.0, 101)
    xu, yu, xl, yl = kpis.tolerance_band(x, np.full_like(x, -2.0), 0.1, 0.0, 0.1, 0.1)
    np.testing.assert_allclose(xu, x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(xl, x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(yu, -1.7, rtol=0, atol=1e-15)
    np.testing.assert_allclose(yl, -2.3, rtol=0, atol=1e-15)
    x = np.linspace(1.0, 3.0, 21)
    xu, yu, xl, yl = kpis.tolerance_band(x, x, 0.2, 0.0, 0.2, 0.0)
    h = 0.2 / math.sqrt(2.0)
    np.testing.assert_allclose(np.c_[xu, yu, xl, yl], np.c_[x - h, x + h, x + h, x - h],
                               rtol=0, atol=1e-14)


def test_points_inside_and_outside_the_band_are_counted_exactly():
    """Simulated y = 2 on 0..10 m/s² (dense), eps_x = 0.1, eps_y = 0.1 + 0.1 |y| = 0.3: the band
    is 1.7..2.3 and, past the ends, the tolerance ellipses ((x - xs)/0.1)² + ((y - 2)/0.3)² <= 1.
    Hand-placed points, 0.01 either side of each boundary:"""
    xs = np.linspace(0.0, 10.0, 1001)
    ys = np.full_like(xs, 2.0)
    pts = [((5.0, 2.29), False), ((5.0, 2.31), True),        # above: inside, outside
           ((5.0, 1.71), False), ((5.0, 1.69), True),        # below
           ((10.09, 2.0), False), ((10.11, 2.0), True),      # beyond the last point
           # before the first: (0.05/0.1)² + (0.25/0.3)² = 0.944 in; (0.08/0.1)² + ... = 1.33 out
           ((-0.05, 2.25), False), ((-0.08, 2.25), True),
           ((3.0, 2.0), False)]                              # on the curve
    xm, ym = np.array([p for p, _ in pts]).T
    out = kpis.outside_band(xs, ys, xm, ym, 0.1, 0.0, 0.1, 0.1)
    assert out.tolist() == [o for _, o in pts]
    assert int(out.sum()) == 4
    # twice the width (eps_y 0.6) takes in the points 0.31 away: only the x-limited ones remain
    wide = kpis.outside_band(xs, ys, xm, ym, 0.1, 0.0, 0.2, 0.2)
    assert wide.tolist() == [False, False, False, False, False, True, False, False, False]
