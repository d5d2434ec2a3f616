"""Closed forms of vehicle_sim.analysis against hand arithmetic and independent second methods.

Expected values are computed here from the chapter's formulas and the config files' numbers, or
from the 2x2 linear system assembled here from 5.12/5.13 (numpy eigenvalues, linear solves,
scipy.signal step responses), never from the code under test.
"""
import math
import os

import numpy as np
import pytest
from scipy import signal

from vehicle_sim import analysis, model, params

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT = os.path.join(ROOT, 'config', 'default.yaml')
POWER_ASSIST = os.path.join(ROOT, 'config', 'power_assist.yaml')
KMH = 1.0 / 3.6
SPEEDS = [kmh * KMH for kmh in range(20, 201, 10)]


def car(path=DEFAULT):
    return params.load(path)


def rel(a, b):
    return abs(a - b) / abs(b)


# --- hand arithmetic for the Table 5.2 car (config/default.yaml numbers) -----------------------
# iS = 16, CT = 75.5 N m/rad, CR = 30000 N m/rad, AS = 1 (power_assist.yaml: 2),
# r = rtau + rP = 0.020 + 0.025 = 0.045 m, CaF = CaR = 220000 N/rad, m = 1700 kg, Iz = 2600 kg m^2,
# lF = lR = 1.4 m, l = 2.8 m.
CS_1 = 1.0 / (1.0 / 30000.0 + 1.0 / (75.5 * 16.0 ** 2 * 1.0))     # 1/(3.3333e-5 + 1/19328)
CS_2 = 1.0 / (1.0 / 30000.0 + 1.0 / (75.5 * 16.0 ** 2 * 2.0))     # 1/(3.3333e-5 + 1/38656)
CFE_1 = 1.0 / (1.0 / 220000.0 + 0.045 / CS_1)
CFE_2 = 1.0 / (1.0 / 220000.0 + 0.045 / CS_2)


def test_hand_arithmetic_is_what_we_think():
    assert CS_1 == pytest.approx(11754.784, rel=1e-7)
    assert CFE_1 == pytest.approx(119421.764, rel=1e-7)
    assert CS_2 == pytest.approx(16891.168, rel=1e-7)
    assert CFE_2 == pytest.approx(138704.551, rel=1e-7)


def test_effective_cornering_stiffness_table_5_2():
    p, q = car(DEFAULT), car(POWER_ASSIST)
    assert analysis.steering_stiffness(p) == pytest.approx(CS_1, rel=1e-12)
    assert analysis.cornering_stiffness_front_eff(p) == pytest.approx(CFE_1, rel=1e-12)
    assert analysis.cornering_stiffness_front_eff(q) == pytest.approx(CFE_2, rel=1e-12)
    assert analysis.cornering_stiffness_rear_eff(p) == 220000.0
    # Table 5.2: 119438 and 138715 N/rad, within 0.1 %
    assert rel(analysis.cornering_stiffness_front_eff(p), 119438.0) < 1e-3
    assert rel(analysis.cornering_stiffness_front_eff(q), 138715.0) < 1e-3


def test_stability_factor_and_speeds_by_hand():
    p = car()
    # K = m (CR lR - CF lF) / (CF CR l^2) = 1700 * 1.4 * (220000 - 119421.76) / (119421.76*220000*7.84)
    K = 1700.0 * 1.4 * (220000.0 - CFE_1) / (CFE_1 * 220000.0 * 2.8 ** 2)
    assert K == pytest.approx(1.16214e-3, rel=1e-5)
    assert analysis.stability_factor(p) == pytest.approx(K, rel=1e-12)
    assert analysis.self_steering_gradient(p) == pytest.approx(K * 2.8, rel=1e-12)
    assert analysis.steering_wheel_angle_gradient(p) == pytest.approx(16.0 * K * 2.8, rel=1e-12)
    vch = math.sqrt(CFE_1 * 220000.0 * 2.8 ** 2 / (1700.0 * (220000.0 * 1.4 - CFE_1 * 1.4)))
    assert vch == pytest.approx(29.334, rel=1e-4)          # 105.6 km/h
    assert analysis.characteristic_speed(p) == pytest.approx(vch, rel=1e-12)
    assert analysis.critical_speed(p) is None


def test_yaw_gain_at_80_kmh_by_hand():
    p = car()
    v = 80.0 * KMH                                          # 22.222 m/s
    K = 1700.0 * 1.4 * (220000.0 - CFE_1) / (CFE_1 * 220000.0 * 2.8 ** 2)
    gain = v / (16.0 * 2.8 * (1.0 + K * v * v))             # 22.222 / (44.8 * 1.57389)
    assert gain == pytest.approx(0.31516, rel=1e-4)          # "about 0.3 1/s at 80 km/h"
    assert analysis.yaw_gain(p, v) == pytest.approx(gain, rel=1e-12)
    assert analysis.lateral_acceleration_gain(p, v) == pytest.approx(v * gain, rel=1e-12)


def test_steering_torque_gradient_by_hand():
    # dMH/day = r m lR / (l iS AS) = 0.045 * 1700 * 1.4 / (2.8 * 16 * AS)
    assert analysis.steering_torque_gradient(car(DEFAULT)) == pytest.approx(2.390625, rel=1e-13)
    assert analysis.steering_torque_gradient(car(POWER_ASSIST)) == \
        pytest.approx(1.1953125, rel=1e-13)
    # static MH/dH = dMH/day * ay/dH
    p, v = car(), 100.0 * KMH
    K = 1700.0 * 1.4 * (220000.0 - CFE_1) / (CFE_1 * 220000.0 * 2.8 ** 2)
    expect = 1700.0 * 1.4 * 0.045 * v * v / (16.0 ** 2 * 1.0 * 2.8 ** 2 * (1.0 + K * v * v))
    assert analysis.steering_torque_gain(p, v) == pytest.approx(expect, rel=1e-12)


def test_sideslip_gradient_by_hand():
    # dbeta/day at constant radius = -m lF / (l CaR) = -1700 * 1.4 / (2.8 * 220000)
    assert analysis.sideslip_gradient(car()) == pytest.approx(-0.00386363636, rel=1e-9)


# --- independent second method: the 2x2 system assembled here -----------------------------------

def variants():
    """Understeer (Table 5.2, with and without assist), neutral and oversteer sets."""
    p = car(DEFAULT)
    cfe = CFE_1
    neutral = p.replace(**{'tyres.cornering_stiffness_rear': cfe})          # CR lR = CF lF
    # CR lR = 154000 < CF lF = 167190: oversteer, vcrit = 67.8 m/s (244 km/h)
    over = p.replace(**{'tyres.cornering_stiffness_rear': 110000.0})
    front_heavy = p.replace(**{'vehicle.cg_to_front_axle': 1.1, 'vehicle.cg_to_rear_axle': 1.7,
                               'vehicle.yaw_inertia': 3100.0})
    return {'table5.2': (p, cfe, 220000.0), 'power_assist': (car(POWER_ASSIST), CFE_2, 220000.0),
            'neutral': (neutral, cfe, cfe), 'oversteer': (over, cfe, 110000.0),
            'front_heavy': (front_heavy, cfe, 220000.0)}


def state_space(p, CF, CR, v):
    """5.12/5.13 with 5.4, 5.8, 5.9, 5.16, at = 0: x = [beta, yaw rate], input dH = iS * delta."""
    m, Iz = p.vehicle.mass, p.vehicle.yaw_inertia
    lF, lR, iS = p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle, p.steering.ratio
    # m v (beta' + r) = CF (dH/iS - beta - lF r/v) + CR (-beta + lR r/v)
    # Iz r'           = lF CF (dH/iS - beta - lF r/v) - lR CR (-beta + lR r/v)
    A = np.array([[-(CF + CR) / (m * v), -1.0 + (-CF * lF + CR * lR) / (m * v * v)],
                  [(-lF * CF + lR * CR) / Iz, (-lF * lF * CF - lR * lR * CR) / (Iz * v)]])
    B = np.array([[CF / (m * v * iS)], [lF * CF / (Iz * iS)]])
    return A, B


def stable_speeds(p, CF, CR):
    m, lF, lR = p.vehicle.mass, p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
    K = m * (CR * lR - CF * lF) / (CF * CR * (lF + lR) ** 2)
    return [v for v in SPEEDS if 1.0 + K * v * v > 0.0]


@pytest.mark.parametrize('name', list(variants()))
def test_natural_frequency_and_damping_from_eigenvalues(name):
    p, CF, CR = variants()[name]
    for v in stable_speeds(p, CF, CR):
        lam = np.linalg.eigvals(state_space(p, CF, CR, v)[0])
        wn = math.sqrt((lam[0] * lam[1]).real)       # product of the roots = wn^2
        D = -(lam[0] + lam[1]).real / (2.0 * wn)     # sum of the roots = -2 D wn
        assert analysis.yaw_natural_frequency(p, v) == pytest.approx(wn, rel=1e-9)
        assert analysis.yaw_damping(p, v) == pytest.approx(D, rel=1e-9)


@pytest.mark.parametrize('name', list(variants()))
def test_steady_state_gains_from_linear_solve(name):
    p, CF, CR = variants()[name]
    for v in stable_speeds(p, CF, CR):
        A, B = state_space(p, CF, CR, v)
        beta, r = np.linalg.solve(A, -B[:, 0])       # steady state per rad of dH
        assert analysis.yaw_gain(p, v) == pytest.approx(r, rel=1e-9)
        assert analysis.lateral_acceleration_gain(p, v) == pytest.approx(v * r, rel=1e-9)
        assert analysis.sideslip_gain(p, v) == pytest.approx(beta, rel=1e-9, abs=1e-12)
        # steady front force per rad of dH -> MH = r_trail FYF / (iS AS) (5.21, 5.22)
        FYF = CF * (1.0 / p.steering.ratio - beta - p.vehicle.cg_to_front_axle * r / v)
        trail = p.steering.caster_trail + p.steering.pneumatic_trail
        MH = trail * FYF / (p.steering.ratio * p.steering.assist_ratio)
        assert analysis.steering_torque_gain(p, v) == pytest.approx(MH, rel=1e-9)


def test_oversteer_critical_speed_from_eigenvalues():
    p, CF, CR = variants()['oversteer']
    vcrit = analysis.critical_speed(p)
    assert vcrit is not None and analysis.characteristic_speed(p) is None
    m, lF, lR = 1700.0, 1.4, 1.4
    assert vcrit == pytest.approx(math.sqrt(CF * CR * 2.8 ** 2 / (m * (CF * lF - CR * lR))),
                                  rel=1e-12)
    assert vcrit * 3.6 > 200.0
    for v, stable in ((0.99 * vcrit, True), (1.01 * vcrit, False)):
        lam = np.linalg.eigvals(state_space(p, CF, CR, v)[0])
        assert bool(max(lam.real) < 0.0) is stable
        assert analysis.is_stable(p, v) is stable
    assert analysis.yaw_gain(p, 1.01 * vcrit) is None
    assert analysis.yaw_natural_frequency(p, 1.01 * vcrit) is None
    assert analysis.yaw_damping(p, 1.01 * vcrit) is None
    assert analysis.step_response(p, 1.01 * vcrit) is None
    assert analysis.self_steering_gradient(p) < 0.0


def test_neutral_car():
    p, CF, CR = variants()['neutral']
    assert abs(analysis.stability_factor(p)) < 1e-15
    assert analysis.characteristic_speed(p) is None and analysis.critical_speed(p) is None
    v = 30.0
    assert analysis.yaw_gain(p, v) == pytest.approx(v / (16.0 * 2.8), rel=1e-12)


def test_sideslip_gradient_from_two_circles():
    """dbeta/day at constant R from two steady states on R = 100 m (linear solves here)."""
    for name, (p, CF, CR) in variants().items():
        R = 100.0
        betas, ays = [], []
        for ay in (1.0, 3.0):
            v = math.sqrt(ay * R)
            A, B = state_space(p, CF, CR, v)
            beta, r = np.linalg.solve(A, -B[:, 0])
            scale = (v / R) / r                     # dH that gives yaw rate v/R
            betas.append(beta * scale)
            ays.append(ay)
        grad = (betas[1] - betas[0]) / (ays[1] - ays[0])
        assert analysis.sideslip_gradient(p) == pytest.approx(grad, rel=1e-9), name


def test_steering_wheel_angle_at_constant_radius_5_30():
    for name, (p, CF, CR) in variants().items():
        R = 100.0
        for ay in (0.5, 2.0, 4.0):
            v = math.sqrt(ay * R)
            if v not in stable_speeds(p, CF, CR) and not analysis.is_stable(p, v):
                continue
            A, B = state_space(p, CF, CR, v)
            beta, r = np.linalg.solve(A, -B[:, 0])
            dH = (v / R) / r
            assert analysis.steering_wheel_angle_steady(p, ay, R) == \
                pytest.approx(dH, rel=1e-9), name
        assert analysis.ackermann_steering_wheel_angle(p, R) == pytest.approx(16.0 * 2.8 / R)


@pytest.mark.parametrize('name', ['table5.2', 'power_assist', 'oversteer', 'front_heavy'])
def test_frequency_responses_5_48(name):
    p, CF, CR = variants()[name]
    f = np.array([0.0, 0.3, 1.0, 2.0, 5.0])
    for v in stable_speeds(p, CF, CR)[::4]:
        A, B = state_space(p, CF, CR, v)
        X = np.array([np.linalg.solve(2j * math.pi * fi * np.eye(2) - A, B[:, 0]) for fi in f])
        beta, r = X[:, 0], X[:, 1]
        lF, iS = p.vehicle.cg_to_front_axle, p.steering.ratio
        FYF = CF * (1.0 / iS - beta - lF * r / v)
        MH = (p.steering.caster_trail + p.steering.pneumatic_trail) * FYF / \
            (iS * p.steering.assist_ratio)
        np.testing.assert_allclose(analysis.yaw_rate_frequency_response(p, v, f), r, rtol=1e-9)
        np.testing.assert_allclose(analysis.steering_torque_frequency_response(p, v, f), MH,
                                   rtol=1e-9)


def test_system_matrices_match_the_hand_assembled_ones():
    for name, (p, CF, CR) in variants().items():
        A, B = state_space(p, CF, CR, 25.0)
        A2, B2 = analysis.system_matrices(p, 25.0)
        np.testing.assert_allclose(A2, A, rtol=1e-12)
        np.testing.assert_allclose(B2, B[:, 0], rtol=1e-12)


# --- step-response measures ----------------------------------------------------------------------

def test_measures_of_a_first_order_response():
    tau, h = 0.1, 1e-3
    t = np.arange(0, 3.0 + h / 2, h)
    sw = np.where(t > 0.0, 2.0, 0.0)          # ideal step at t = 0 (sampled: full at t = h)
    sw[0] = 0.0
    yaw = 0.5 * (1.0 - np.exp(-t / tau))
    m = analysis.step_response_measures(t, sw, yaw, yaw_rate_steady=0.5)
    # the sampled step crosses 63.2 % at 0.632 h by linear interpolation
    assert m.response_time_63 == pytest.approx(tau - analysis.FRACTION_63 * h, abs=2e-6)
    assert m.response_time_90 == pytest.approx(tau * math.log(10.0) - 0.9 * h, abs=2e-6)
    assert m.peak_time is None and m.overshoot == 0.0


def test_measures_of_an_underdamped_second_order_response_and_sign():
    wn, D, h = 10.0, 0.4, 1e-3
    wd = wn * math.sqrt(1 - D * D)
    t = np.arange(0, 4.0, h)
    y = 1 - np.exp(-D * wn * t) * (np.cos(wd * t) + D / math.sqrt(1 - D * D) * np.sin(wd * t))
    sw = np.ones_like(t)
    sw[0] = 0.0
    for sign in (1.0, -1.0):
        m = analysis.step_response_measures(t, sign * 0.1 * sw, sign * 0.3 * y,
                                            steering_wheel_angle_steady=sign * 0.1,
                                            yaw_rate_steady=sign * 0.3)
        # from 50 % of the one-sample ramp (t = h/2); the parabola through 1 ms samples is
        # good to ~1 us here
        assert m.peak_time == pytest.approx(math.pi / wd - h / 2, abs=1e-5)
        assert m.overshoot == pytest.approx(math.exp(-D * math.pi / math.sqrt(1 - D * D)),
                                            abs=1e-6)


def test_batch_measures_equal_the_single_measures_bit_for_bit():
    """step_response_measures_batch over many series (the sweep's step steer) gives each row
    exactly step_response_measures of that row (None as NaN): a ramp input at either sign,
    under- and overdamped responses, a response that peaks at the last interior sample, one
    whose steady value is 0 (no measures), one that reaches its levels at the first sample,
    and noisy ones with many local maxima."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 301) * 0.01
    ramp = np.clip((t - 0.5) / 0.03, 0.0, 1.0)
    series = []
    for D in (0.2, 0.5, 0.9, 1.5):
        wn = float(rng.uniform(4, 14))
        _, y, _ = signal.lsim(([wn * wn], [1.0, 2.0 * D * wn, wn * wn]), ramp, t)
        for sign in (1.0, -1.0):
            series.append((sign * 0.05 * ramp, sign * 0.2 * y))
    series.append((0.05 * ramp, 0.2 * np.minimum(t, t[-2]) / t[-2] * (1 + (t == t[-2]))))
    series.append((0.05 * ramp, 0.0 * t))                     # no yaw response
    series.append((0.05 * np.ones_like(t), 0.1 * np.ones_like(t)))   # levels at t[0]
    for _ in range(6):
        series.append((0.05 * ramp, 0.2 * ramp + rng.normal(0, 0.01, t.size)))
    sw = np.array([s for s, _ in series])
    yaw = np.array([y for _, y in series])
    batch = analysis.step_response_measures_batch(t, sw, yaw)
    for j in range(len(series)):
        m = analysis.step_response_measures(t, sw[j], yaw[j])
        single = (m.response_time_63, m.response_time_90, m.peak_time, m.overshoot,
                  m.yaw_rate_steady)
        for k, value in enumerate(single):
            expected = np.nan if value is None else value
            np.testing.assert_array_equal(batch[k][j], expected, err_msg=f'series {j}, {k}')
    # not trivial: overshoot found in some rows, not in others, and one row without measures
    assert np.sum(np.isfinite(batch[2])) >= 4 and np.sum(np.isnan(batch[2])) >= 2
    assert np.isnan(batch[0][9]) and batch[3][9] == 0.0


def scipy_step(p, CF, CR, v):
    """Ideal step (t = 0) of the 2x2 system with scipy.signal, on a 20 us grid: yaw rate.

    1.2 s covers the first peak at every tested speed (the steady value comes from a solve)."""
    A, B = state_space(p, CF, CR, v)
    sys = signal.StateSpace(A, B, np.array([[0.0, 1.0]]), np.zeros((1, 1)))
    t = np.arange(0.0, 1.2, 2e-5)
    _, y = signal.step(sys, T=t)
    return t, y


def reference_measures(t, y, y_ss):
    yn = y / y_ss
    t63 = np.interp(analysis.FRACTION_63, yn[: np.argmax(yn >= 0.7)], t[: np.argmax(yn >= 0.7)])
    t90 = np.interp(0.9, yn[: np.argmax(yn >= 0.95)], t[: np.argmax(yn >= 0.95)])
    i = int(np.argmax(yn))
    peak = (t[i], yn[i] - 1.0) if 0 < i < len(t) - 1 and yn[i] > 1.0 + 1e-9 else (None, 0.0)
    return t63, t90, peak[0], peak[1]


@pytest.mark.parametrize('name', ['table5.2', 'power_assist', 'front_heavy'])
@pytest.mark.parametrize('kmh', [40, 80, 120, 200])
def test_step_response_against_scipy(name, kmh):
    """TA, 90 % time, peak time and overshoot of the simulated 1 kHz model against an ideal step.

    Tolerance: the model applies the step at a step boundary and the wheel reaches the angle at
    the end of that 1 ms step (a 1 ms ramp). To first order in h that is an ideal step delayed by
    h/2, which step_response() takes as the step instant (ideal=True): what remains is O(h^2)
    plus the 20 us grid of the reference, so we allow 0.05 h = 50 us (seen: <= 13 us).
    By the plain definition (ideal=False) the steering-wheel reference instants sit at
    0.632 h (TA), 0.9 h (T90) and 0.5 h (peak) of the ramp: the times then differ from the ideal
    by (0.5 - f) h, i.e. -0.132 h and -0.4 h, checked to the same 0.05 h.
    The overshoot changes by O((wn h)^2) ~ 1e-4 relative.
    """
    p, CF, CR = variants()[name]
    v = kmh * KMH
    h = 1.0 / p.simulation.physics_rate_hz
    assert h == 1e-3
    t, y = scipy_step(p, CF, CR, v)
    A, B = state_space(p, CF, CR, v)
    y_ss = np.linalg.solve(A, -B[:, 0])[1]
    t63, t90, tpk, ovs = reference_measures(t, y, y_ss)
    tol = 0.05 * h
    m = analysis.step_response(p, v)
    assert m.yaw_rate_steady == pytest.approx(0.01 * y_ss, rel=1e-9)
    assert m.response_time_63 == pytest.approx(t63, abs=tol)
    assert m.response_time_90 == pytest.approx(t90, abs=tol)
    if tpk is None:
        assert m.peak_time is None and m.overshoot == 0.0
    else:
        assert m.peak_time == pytest.approx(tpk, abs=tol)
        assert m.overshoot == pytest.approx(ovs, rel=1e-3, abs=1e-6)
    d = analysis.step_response(p, v, ideal=False)
    assert d.response_time_63 == pytest.approx(t63 + (0.5 - analysis.FRACTION_63) * h, abs=tol)
    assert d.response_time_90 == pytest.approx(t90 + (0.5 - 0.9) * h, abs=tol)
    assert d.overshoot == m.overshoot
    if tpk is not None:
        assert d.peak_time == pytest.approx(tpk, abs=tol)


def test_simulated_step_is_the_analytic_level_and_settles():
    p = car(os.path.join(ROOT, 'config', 'complex.yaml'))
    t, sw, yaw, status = analysis.simulate_step_response(p, 80 * KMH, amplitude=-0.02)
    assert t[0] == 0.0 and sw[0] == 0.0 and yaw[0] == 0.0
    assert sw[1] == -0.02 and np.all(sw[1:] == -0.02)
    assert t[1] - t[0] == pytest.approx(1e-3)
    # steady state of the simulation equals the closed form (analytic level)
    assert yaw[-1] == pytest.approx(-0.02 * analysis.yaw_gain(p, 80 * KMH), rel=1e-9)
    assert not status & model.STATUS_DIVERGED
    m = analysis.step_response(p, 80 * KMH, amplitude=-0.02)
    m2 = analysis.step_response(p, 80 * KMH, amplitude=0.02)
    assert m.response_time_63 == pytest.approx(m2.response_time_63, abs=1e-12)
    assert m.overshoot == pytest.approx(m2.overshoot, abs=1e-12)
    assert 0.05 < m.response_time_63 < 0.15       # "below 0.1-0.15 s at 80 km/h"


def test_characteristics_dict():
    p = car()
    c = analysis.characteristics(p, 80 * KMH)
    for key in ('speed', 'cornering_stiffness_front_eff', 'self_steering_gradient',
                'characteristic_speed', 'critical_speed', 'yaw_gain', 'natural_frequency',
                'damping_ratio', 'response_time_63', 'response_time_90', 'peak_time',
                'overshoot', 'steering_torque_gradient'):
        assert key in c
    assert c['natural_frequency'] == pytest.approx(analysis.yaw_natural_frequency(p, 80 * KMH)
                                                   / (2 * math.pi))
    with pytest.raises(ValueError):
        analysis.characteristics(p, 0.0)


# --------------------------------------------------------------------------------------------
# Table 5.1: steering-wheel / sideslip angle gradient at constant radius
# --------------------------------------------------------------------------------------------
def _hand_steering_wheel_sideslip_gradient(p):
    """dδH/dβ at constant radius R, front steer only, derived from PHYSICS.md:

    steady state (5.12 with β' = ψ'' = 0, 5.13): FYF + FYR = m ay and FYF lF = FYR lR, so
        FYF = m ay lR / l,  FYR = m ay lF / l;
    rear axle (5.4, 5.9 with ψ'/v = 1/R): FYR = CR (-β + lR / R), so
        β = lR / R - m lF ay / (l CR)               ->  dβ/day|R = -m lF / (l CR);
    front axle (5.4, 5.8; compliance through CF,eff 5.28, δ = δH / iS 5.17):
        δH / iS = β + lF / R + FYF / CF = l / R + m ay (lR / CF - lF / CR) / l
                                                    ->  dδH/day|R = iS m (CR lR - CF lF) / (CF CR l);
    the ratio, the mass and the wheelbase cancel:
        dδH/dβ = -iS (CR lR - CF lF) / (CF lF)
    negative for an understeering car (the wheel turns in while β falls), positive oversteering."""
    v, s = p.vehicle, p.steering
    r = s.caster_trail + s.pneumatic_trail
    CS = 1.0 / (1.0 / s.axle_stiffness + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2
                                                * s.assist_ratio))          # 5.27
    CF = 1.0 / (1.0 / p.tyres.cornering_stiffness_front + r / CS)            # 5.28
    CR = p.tyres.cornering_stiffness_rear
    lF, lR = v.cg_to_front_axle, v.cg_to_rear_axle
    return -s.ratio * (CR * lR - CF * lF) / (CF * lF)


@pytest.mark.parametrize('path, changes, sign', [
    (DEFAULT, {}, -1.0), (POWER_ASSIST, {}, -1.0),
    # a weak rear axle: CR lR < CF,eff lF, oversteering (K = -4.9e-4 s²/m², critical speed
    # 162 km/h)
    (DEFAULT, {'tyres.cornering_stiffness_rear': 100000.0}, 1.0)])
def test_steering_wheel_sideslip_gradient_is_the_closed_form(path, changes, sign):
    p = car(path).replace(**changes)
    want = _hand_steering_wheel_sideslip_gradient(p)
    assert math.copysign(1.0, want) == sign
    assert analysis.steering_wheel_sideslip_gradient(p) == pytest.approx(want, rel=1e-12)
    if path == DEFAULT and not changes:
        # Table 5.2 car: -16 (220000 - 119422) / 119422 = -13.475 (CF,eff of README to 5 digits)
        assert want == pytest.approx(-16.0 * (220000.0 - 119422.0) / 119422.0, rel=1e-4)


def test_steering_wheel_sideslip_gradient_from_simulated_steady_states():
    """Second method: steady states of the analytic level (angle mode, 12 s each) at three
    speed/angle pairs; in the linear model δH = a/R + Gδ ay and β = b/R + Gβ ay exactly, so a
    least-squares fit over (1/R, ay) gives Gδ / Gβ, the gradient at constant radius."""
    p = car(os.path.join(ROOT, 'config', 'analytic.yaml'))
    rows, dH, beta = [], [], []
    for kmh, deg in ((40, 20.0), (80, 30.0), (110, 15.0)):
        v = kmh * KMH
        sim = model.Simulator(p)
        sim.reset(v)
        sim.set_inputs(steering_wheel_angle=math.radians(deg), speed=v)
        sim.advance(12000)
        r, b = sim.output('yaw_rate'), sim.output('sideslip_angle')
        rows.append([r / v, v * r])                     # 1/R = ψ'/v, ay = v ψ' (5.29)
        dH.append(math.radians(deg))
        beta.append(b)
    A = np.array(rows)
    (_, g_dH), *_ = np.linalg.lstsq(A, np.array(dH), rcond=None)
    (_, g_beta), *_ = np.linalg.lstsq(A, np.array(beta), rcond=None)
    # the slowest yaw mode (110 km/h) decays at 7.45 1/s: after 12 s e^-89, nothing is left but
    # rounding (measured: 2e-15 relative); 1e-12 allows for the platform's last bits
    assert g_dH / g_beta == pytest.approx(_hand_steering_wheel_sideslip_gradient(p), rel=1e-12)
    assert analysis.steering_wheel_sideslip_gradient(p) == pytest.approx(g_dH / g_beta,
                                                                         rel=1e-12)
