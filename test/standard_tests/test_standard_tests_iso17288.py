"""ISO 17288 free control: the free-oscillation KPIs on a decaying oscillation with
hand-computed extrema, and the simulated release and pulse against the eigenvalues of the
free-control linearisation, derived here from model.derivatives (helpers_model.jacobian:
central differences, exact for the linear simple level)."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helpers_model as H  # noqa: E402

from vehicle_sim import model as M  # noqa: E402
from vehicle_sim.standard_tests import TESTS, Series, iso17288  # noqa: E402


def test_kpis_of_a_decaying_oscillation():
    """x(t) = x0 exp(-s t') cos(w t'), t' = t - t_r: its extrema lie at w t' = k pi - phi,
    phi = atan(s/w), exactly pi/w apart, each exp(-s pi/w) times the one before: the
    decrement per cycle is 2 pi s/w, zeta = s / sqrt(s^2 + w^2), frequency w/(2 pi); the
    first opposite extremum is -exp(-s (pi - phi)/w) cos(phi) x0; the first zero at pi/(2 w)."""
    zeta, fn, t_r = 0.3, 1.2, 2.0
    wn = 2 * math.pi * fn
    s, w = zeta * wn, wn * math.sqrt(1 - zeta ** 2)
    t = np.arange(0.0, 8.0, 1e-3)
    tp = t - t_r
    x = np.where(tp >= 0, np.exp(-s * tp) * np.cos(w * tp), 1.0)
    k = iso17288.free_oscillation(Series(t=t, yaw_rate=0.2 * x, steering_wheel_angle=0.5 * x),
                                  t_r)
    phi = math.atan(s / w)
    assert k['damping_ratio'] == pytest.approx(zeta, rel=1e-5)
    assert k['yaw_rate_log_decrement'] == pytest.approx(2 * math.pi * s / w, rel=1e-5)
    assert k['yaw_rate_frequency'] == pytest.approx(w / (2 * math.pi), rel=1e-5)
    assert k['yaw_rate_overshoot'] == pytest.approx(
        math.exp(-s * (math.pi - phi) / w) * math.cos(phi), rel=1e-5)
    assert k['steering_wheel_angle_overshoot'] == pytest.approx(k['yaw_rate_overshoot'],
                                                                rel=1e-9)
    assert k['time_to_centre'] == pytest.approx(math.pi / (2 * w), abs=1e-6)   # interpolated
    assert k['residual_yaw_rate'] == pytest.approx(
        0.2 * abs(math.exp(-3 * s) * math.cos(3 * w)), rel=1e-6)
    # a larger yaw rate earlier in the record (a steering correction 1 s before the release):
    # the overshoot is still relative to the yaw rate at the release, not to the record's peak
    bump = np.where((t > 0.5) & (t < 1.0), 1.6, x)
    k2 = iso17288.free_oscillation(Series(t=t, yaw_rate=0.2 * bump,
                                          steering_wheel_angle=0.5 * bump), t_r)
    assert k2['yaw_rate_overshoot'] == pytest.approx(k['yaw_rate_overshoot'], rel=1e-12)
    assert k2['yaw_rate_at_release'] == pytest.approx(0.2, rel=1e-12)
    # a monotonic decay: no overshoot, no damping ratio
    k = iso17288.free_oscillation(Series(t=t, yaw_rate=np.where(tp >= 0, np.exp(-tp), 1.0),
                                         steering_wheel_angle=np.ones_like(t)), t_r)
    assert k['yaw_rate_overshoot'] == 0.0 and k['damping_ratio'] is None
    assert k['time_to_centre'] is None


def least_damped_pair(p, v):
    x0 = M.initial_state(p, v)
    u = M.inputs(mode=M.MODE_TORQUE, steering_wheel_torque=0.0, speed=v)
    lam = np.linalg.eigvals(H.jacobian(M.pack(p), x0, u, H.LATERAL_STATES))
    pairs = lam[lam.imag > 1e-9]
    lam = pairs[np.argmax(pairs.real)]
    others = [abs(l.real) for l in np.linalg.eigvals(
        H.jacobian(M.pack(p), x0, u, H.LATERAL_STATES)) if abs(l - lam) > 1e-9
        and abs(l - np.conj(lam)) > 1e-9]
    return lam, min(others)


@pytest.mark.parametrize('test', ['iso17288-release', 'iso17288-pulse'])
@pytest.mark.parametrize('kmh', [100, 140])
def test_decay_and_frequency_match_the_free_control_eigenvalues(test, kmh):
    """The yaw rate after the release is a sum of the free-control modes; the least damped
    pair (the yaw-steer mode, about 0.9 Hz) outlives the others, which decay at least three
    times faster (asserted), so by the first opposite extremum their share is a few per cent
    and falls further: damping ratio within 2 %, frequency within 1 %."""
    p = H.load('default.yaml')
    v = kmh / 3.6
    lam, slowest_other = least_damped_pair(p, v)
    assert slowest_other > 3 * abs(lam.real)
    for direction in ('left', 'right'):
        run = TESTS[test].simulate(p, direction, speed=v)[0]
        k = run.kpis
        assert k['damping_ratio'] == pytest.approx(-lam.real / abs(lam), rel=0.02)
        assert k['yaw_rate_frequency'] == pytest.approx(lam.imag / (2 * math.pi), rel=0.01)
        assert 0.0 < k['yaw_rate_overshoot'] < 1.0
        assert k['residual_yaw_rate'] < 0.01 * abs(run.series.yaw_rate).max()
    if test == 'iso17288-release':
        # the curvature loop converges at k_I l / (l + K v^2) = 0.7 1/s at 140 km/h: after the
        # 8 s hold within e^-5.8 = 0.3 % of the target
        assert run.kpis['lateral_acceleration_at_release'] == pytest.approx(-4.0, rel=0.005)
        assert run.kpis['time_to_centre'] > 0.0


@pytest.mark.parametrize('test', ['iso17288-release', 'iso17288-pulse'])
def test_evaluate_finds_the_release_in_the_torque(test):
    """A hand-made record: the wheel held (MH = 2 N m) until t_r = 2 s, its last sample, then
    0 N m; from t_r on psi' = r0 x(t - t_r) and dH = d0 x(t - t_r) with the decaying cosine x of
    test_kpis_of_a_decaying_oscillation (closed forms there). Before t_r the release record
    holds r0 and d0 (a steady circle), the pulse record ramps up to them over 0.3 s (so the
    pulse's reference peaks are r0 and d0 at t_r too). evaluate must find t_r from the torque
    alone and give those closed forms."""
    zeta, fn, t_r, r0, d0 = 0.3, 1.2, 2.0, 0.2, 0.5
    wn = 2 * math.pi * fn
    s, w = zeta * wn, wn * math.sqrt(1 - zeta ** 2)
    t = np.arange(8001) * 1e-3
    tp = t - t_r
    before = np.ones_like(t) if test == 'iso17288-release' else np.clip((tp + 0.3) / 0.3, 0, 1)
    x = np.where(tp >= 0, np.exp(-s * tp) * np.cos(w * tp), before)
    torque = np.where(tp <= 0, 2.0, 0.0)
    series = Series(t=t, yaw_rate=r0 * x, steering_wheel_angle=d0 * x,
                    steering_wheel_torque=torque)
    assert iso17288.release_instant(series, 0.05) == t_r
    phi = math.atan(s / w)
    overshoot = math.exp(-s * (math.pi - phi) / w) * math.cos(phi)
    want = {'yaw_rate_overshoot': overshoot, 'steering_wheel_angle_overshoot': overshoot,
            'yaw_rate_log_decrement': 2 * math.pi * s / w, 'damping_ratio': zeta,
            'yaw_rate_frequency': w / (2 * math.pi),
            'residual_yaw_rate': r0 * abs(math.exp(-3 * s) * math.cos(3 * w)),
            'time_to_centre': math.pi / (2 * w) if test == 'iso17288-release' else None,
            'yaw_rate_at_release': r0}
    got = TESTS[test].evaluate(series)
    assert set(got) == set(want)
    for key, value in want.items():
        # extrema and the zero crossing are located on 1 kHz samples (interpolated): measured
        # errors 1.5e-8 (overshoot), 1.4e-7 (frequency), 2.5e-6 (time to centre); 1e-5 above
        assert got[key] == (None if value is None else pytest.approx(value, rel=1e-5)), key
    # the torque says where the release is: let go 0.5 s later, the residual is read 3.5 s
    # into the oscillation
    late = Series(t=t, yaw_rate=r0 * x, steering_wheel_angle=d0 * x,
                  steering_wheel_torque=np.where(tp <= 0.5, 2.0, 0.0))
    assert TESTS[test].evaluate(late)['residual_yaw_rate'] == pytest.approx(
        r0 * abs(math.exp(-3.5 * s) * math.cos(3.5 * w)), rel=1e-9)


def test_evaluate_needs_the_release_instant():
    t = np.linspace(0, 5, 501)
    s = Series(t=t, yaw_rate=np.ones_like(t), steering_wheel_angle=np.ones_like(t))
    with pytest.raises(ValueError, match='no release found'):
        TESTS['iso17288-release'].evaluate(s)
    with pytest.raises(ValueError, match='before residual_time'):
        TESTS['iso17288-release'].evaluate(s, release_time_instant=4.0)
