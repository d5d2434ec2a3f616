"""Level consistency (the chapter's Table 5.2 and Fig. 5.10).

* Without friction the simple and complex levels have the analytic level's steady states (the
  closed forms, to 1e-6) and slow quasi-steady ramps of them converge to it, first order in the
  ramp rate.
* With friction (config/complex.yaml) steady circling on R = 100 m, ay ramped 0.25 -> 4 -> 0.25
  m/s^2 by the speed, shows hysteresis in dH(ay) and MH(ay) around the analytic line (Fig. 5.10).
* With the two-fold assist (config/power_assist.yaml) about half the steering-wheel torque at
  4 m/s^2.
"""
import math
import os
import sys
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helpers_model as H  # noqa: E402

from vehicle_sim import model as M  # noqa: E402

NO_FRICTION = {'steering.column_friction': 0.0, 'steering.rack_friction': 0.0}
# (config, overrides): the simple level, and the complex level (with and without the assist)
# with its friction switched off
FRICTIONLESS = {
    'simple': ('default.yaml', {}),
    'complex_no_friction': ('complex.yaml', NO_FRICTION),
    'power_assist_no_friction': ('power_assist.yaml', NO_FRICTION),
}
# the same and the analytic level with first-order tyre lag: lag changes no steady state
LAG = {'tyres.relaxation_length': 0.3}
WITH_LAG = dict(FRICTIONLESS, **{
    'analytic_lag': ('analytic.yaml', LAG),
    'simple_lag': ('default.yaml', LAG),
    'complex_no_friction_lag': ('complex.yaml', dict(NO_FRICTION, **LAG)),
})
REL = 1e-6


def _params(key):
    name, over = WITH_LAG[key]
    return H.load(name, **over)


# --------------------------------------------------------------------------------------------
# Steady states without friction = closed forms of the analytic level
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize('kmh', [20, 80, 140, 200])
@pytest.mark.parametrize('key', sorted(WITH_LAG))
@pytest.mark.parametrize('mode', ['angle', 'torque'])
def test_frictionless_levels_have_the_analytic_steady_state(key, kmh, mode):
    p = _params(key)
    car, v = H.Car.of(p), kmh * H.KMH
    if mode == 'angle':
        inputs = dict(mode=M.MODE_ANGLE, steering_wheel_angle=0.02)
        expected = car.steady_angle(v, 0.02)
    else:
        inputs = dict(mode=M.MODE_TORQUE, steering_wheel_torque=1.0)
        expected = car.steady_torque(v, 1.0)
    sim = H.simulator(p, v, **inputs)
    # run time from the slowest eigenvalue of the model's own linearisation (6 lateral states;
    # only the run length is taken from the model, never an expected value)
    states = H.dynamic_states(sim.u[M.U_MODE], p.steering.model,
                              p.tyres.relaxation_length > 0)
    J = H.jacobian(sim.P, M.initial_state(p, v), sim.u, states)
    sim.advance(H.settle_steps(H.slowest_rate(np.linalg.eigvals(J)), sim.h))
    y = H.outputs_dict(sim.outputs())
    dx = np.zeros(M.NX)
    M.derivatives(sim.x, sim.u, sim.P, dx)
    # at rest: an equilibrium
    assert np.all(np.abs(dx[list(states)]) < 1e-9 * np.maximum(1.0, np.abs(sim.x[list(states)])))
    scale = {'sideslip_angle': car.lR * abs(expected['yaw_rate']) / v}
    for k in ('yaw_rate', 'sideslip_angle', 'lateral_acceleration', 'steering_wheel_angle',
              'steering_wheel_torque', 'road_wheel_angle', 'aligning_torque'):
        assert H.rel_close(y[k], expected[k], REL, scale.get(k, 0.0)), (k, y[k], expected[k])
    # 5.22 inside the steering: torsion-bar torque MT = MS / (iS AS), assist (AS - 1) MT
    assert H.rel_close(y['torsion_bar_torque'], expected['aligning_torque'] / (car.iS * car.AS),
                       REL)
    assert y['assist_torque'] == pytest.approx((car.AS - 1.0) * y['torsion_bar_torque'],
                                               rel=REL, abs=1e-12)


# --------------------------------------------------------------------------------------------
# Slow ramps converge to the analytic level (first order in the ramp rate)
# --------------------------------------------------------------------------------------------
V_RAMP = 80 * H.KMH


def _ramp(p, T, mode, amplitude):
    """Inputs ramped linearly from 0 to `amplitude` over T s, then held 2 s; outputs each step."""
    h = 1.0 / p.simulation.physics_rate_hz
    n = int(round((T + 2.0) / h))
    value = amplitude * np.clip((np.arange(n) + 1) * h / T, 0.0, 1.0)
    U = np.zeros((n, M.NU))
    U[:, M.U_MODE] = mode
    U[:, M.U_SPEED] = V_RAMP
    U[:, M.U_SW_ANGLE if mode == M.MODE_ANGLE else M.U_SW_TORQUE] = value
    return value, H.run_outputs(p, M.initial_state(p, V_RAMP), U)


@pytest.mark.parametrize('key', sorted(FRICTIONLESS))
@pytest.mark.parametrize('mode', [M.MODE_ANGLE, M.MODE_TORQUE], ids=['angle', 'torque'])
def test_slow_ramps_converge_to_the_analytic_level(key, mode):
    p = _params(key)
    p_analytic = p.replace(**{'steering.model': 'analytic'})
    car = H.Car.of(p)
    amplitude = 0.05 if mode == M.MODE_ANGLE else 2.0      # rad / N m: ay up to ~1.5 m/s^2
    names = ['yaw_rate', 'lateral_acceleration', 'road_wheel_angle',
             'steering_wheel_torque' if mode == M.MODE_ANGLE else 'steering_wheel_angle']
    errors = {}
    for T in (4.0, 40.0):
        value, Y = _ramp(p, T, mode, amplitude)
        _, Ya = _ramp(p_analytic, T, mode, amplitude)
        steady = car.steady_angle if mode == M.MODE_ANGLE else car.steady_torque
        for name in names:
            i = M.OUTPUT_NAMES.index(name)
            # closed forms at the instantaneous input (they are linear in it: value x unit gain)
            quasi_static = value * steady(V_RAMP, 1.0)[name]
            ref = abs(quasi_static[-1])
            errors[name, T, 'closed form'] = np.max(np.abs(Y[:, i] - quasi_static)) / ref
            errors[name, T, 'analytic'] = np.max(np.abs(Y[:, i] - Ya[:, i])) / ref
            # after the hold the ramp's lag has gone: the closed form to 1e-6 again? (2 s hold
            # is ~10 time constants of the slowest mode, 5/s at 80 km/h: e^-10 ~ 5e-5 at most)
            assert abs(Y[-1, i] - quasi_static[-1]) <= 1e-3 * ref
    for name in names:
        for against in ('closed form', 'analytic'):
            slow, fast = errors[name, 40.0, against], errors[name, 4.0, against]
            # a linear system lags a ramp by (rate x a fixed time): 10x slower, 10x smaller
            assert 0.09 < slow / fast < 0.11, (name, against, slow, fast)
            assert slow < 1e-2, (name, against, slow)


# --------------------------------------------------------------------------------------------
# Steady circling on R = 100 m with friction: hysteresis (Fig. 5.10)
# --------------------------------------------------------------------------------------------
R = 100.0
AY_LOW, AY_HIGH = 0.25, 4.0     # m/s^2; the low end keeps v = 5 m/s above the kinematic blend
RAMP_TIME = 40.0                # s per branch: ay changes 0.09 m/s^3, quasi-steady
HOLD_TIME = 5.0                 # s at 4 m/s^2 between the branches
SETTLE_TIME = 3.0
CONTROL_DT = 0.01               # s, driver model update


@lru_cache(maxsize=None)
def circle_run(name: str):
    """Drive R = 100 m while the speed ramps ay = v^2/R from 0.25 up to 4 m/s^2, holds 5 s, and
    ramps back down.

    The driver holds the path with a steering-wheel angle = feedforward + integral action:
    feedforward is the analytic steady-state angle dH(v) on R (5.30); the integral term removes
    the yaw-rate error e = v/R - psi' (the path curvature is 1/R exactly when psi' = v/R, 5.29),
    scaled by the inverse yaw gain (5.45) so that the error decays with a 0.3 s time constant.
    A closed-form angle alone would not hold the radius once friction shifts dH; the integral
    term takes up exactly that shift, which is the hysteresis to be seen. The speed command
    leads the wanted speed by tau_v dv/dt so the first-order speed loop (5.11) tracks it.

    Returns rows (phase, t, v, ay, dH, MH, radius); phase 0 settle, 1 up, 2 hold, 3 down.
    """
    p = H.load(name)
    car = H.Car.of(p)
    sim = M.Simulator(p)
    sub = int(round(CONTROL_DT / sim.h))

    def ay_wanted(t):
        if t < SETTLE_TIME:
            return AY_LOW, 0
        t -= SETTLE_TIME
        if t < RAMP_TIME:
            return AY_LOW + (AY_HIGH - AY_LOW) * t / RAMP_TIME, 1
        t -= RAMP_TIME
        if t < HOLD_TIME:
            return AY_HIGH, 2
        t -= HOLD_TIME
        return AY_HIGH - (AY_HIGH - AY_LOW) * min(t / RAMP_TIME, 1.0), 3

    v0 = math.sqrt(R * AY_LOW)
    sim.reset(speed=v0)
    integral = 0.0
    rows = []
    n = int(round((SETTLE_TIME + 2 * RAMP_TIME + HOLD_TIME) / CONTROL_DT))
    tau_c = 0.3
    for k in range(n):
        t = k * CONTROL_DT
        ay_c, phase = ay_wanted(t)
        v_c = math.sqrt(R * ay_c)
        dv = (math.sqrt(R * ay_wanted(t + CONTROL_DT)[0]) - v_c) / CONTROL_DT
        y = sim.outputs()
        v = y[M.Y_SPEED]
        feedforward = car.steady_radius(R, v * v / R)['steering_wheel_angle']
        integral += (v / R - y[M.Y_YAW_RATE]) / car.yaw_gain(v) * CONTROL_DT / tau_c
        sim.set_inputs(mode=M.MODE_ANGLE, steering_wheel_angle=feedforward + integral,
                       speed=v_c + p.vehicle.speed_time_constant * dv)
        rows.append((phase, t, v, y[M.Y_LAT_ACC], y[M.Y_SW_ANGLE], y[M.Y_SW_TORQUE],
                     v / y[M.Y_YAW_RATE] if y[M.Y_YAW_RATE] else math.inf))
        sim.advance(sub)
    return car, np.array(rows)


def _branch(rows, phase, column, ay):
    """Value of `column` on the branch `phase` at lateral acceleration ay (linear interp)."""
    b = rows[rows[:, 0] == phase]
    order = np.argsort(b[:, 3])
    return float(np.interp(ay, b[order, 3], b[order, column]))


@pytest.mark.parametrize('name', ['complex.yaml', 'power_assist.yaml', 'default.yaml'])
def test_circle_driver_holds_the_radius(name):
    _, rows = circle_run(name)
    driving = rows[rows[:, 0] > 0]
    assert np.all(np.abs(driving[:, 6] / R - 1.0) < 0.01)      # radius within 1 %
    assert driving[:, 3].max() == pytest.approx(AY_HIGH, rel=0.01)


def _friction_half_widths(p, car):
    """Expected half-width of the hysteresis loops once friction slides (slow motion, so inertia
    and damping drop out). Rack friction Fr about the steering axes, column friction Fc at the
    wheel, angle mode:
      rack:   iS (MT + MA) = iS AS MT = MS +- Fr       -> MT = (MS +- Fr) / (iS AS)   (5.22)
      driver: MH = MT +- Fc                             (column friction is wheel-to-housing)
      wheel:  dH = iS d* + MT / CT, d* = d + MS / CR    (5.23, 5.24)
    so, against the analytic line (5.26, 5.22):
      dH = dH_analytic +- Fr / (iS AS CT),   MH = MH_analytic +- (Fr / (iS AS) + Fc),
    + while |ay| rises (wheel and rack turned further), - while it falls."""
    s = p.steering
    return (s.rack_friction / (car.iS * car.AS * car.CT),
            s.rack_friction / (car.iS * car.AS) + s.column_friction)


# Where to look at the loops. Friction needs a few pre-sliding deflections of travel after each
# reversal (or the start) to slide fully: exp(-travel/z_pre) (model: Dahl/LuGre element). On
# this circle the rack moves only by the axle compliance, MS/CR = r m lR / (l CR) = 1.3e-3 rad per
# m/s^2 (the road-wheel angle itself stays ~ l/R for the Table 5.2 car), against z_R = 5e-4 rad,
# so each branch slides fully ~1.5 m/s^2 after it starts: the up branch from ~1.75 m/s^2 on,
# the down branch (reversal at 4) below ~2.5 m/s^2. The ordering up > line > down holds wherever
# friction has built up at all.
AY_ORDER = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5)
AY_SLIDING = (1.75, 2.0, 2.25, 2.5)


@pytest.mark.parametrize('name', ['complex.yaml', 'power_assist.yaml'])
def test_friction_gives_hysteresis_around_the_analytic_line(name):
    car, rows = circle_run(name)
    p = H.load(name)
    half_dH, half_MH = _friction_half_widths(p, car)
    for ay in AY_ORDER:
        line = car.steady_radius(R, ay)                          # analytic: 5.30, 5.21, 5.22
        for column, key in ((4, 'steering_wheel_angle'), (5, 'steering_wheel_torque')):
            up, down = _branch(rows, 1, column, ay), _branch(rows, 3, column, ay)
            # the branches differ and the analytic line lies between them
            assert up > line[key] > down, (ay, key, up, line[key], down)
    for ay in AY_SLIDING:
        line = car.steady_radius(R, ay)
        for column, key, half in ((4, 'steering_wheel_angle', half_dH),
                                  (5, 'steering_wheel_torque', half_MH)):
            up, down = _branch(rows, 1, column, ay), _branch(rows, 3, column, ay)
            # quantitatively: the loop's half-width is the sliding friction. Measured at 1.75 to
            # 2.5 m/s^2: dH +0.8..+1.8 % (complex), +3.0..+4.3 % (power assist) wider: the ramp's
            # dynamic lag (the frictionless level's own dH gap is 3-7 % of these half-widths),
            # relatively twice as much with AS = 2, which halves the friction's dH half-width;
            # MH -0.5..-1.2 %: the pre-sliding element not quite fully slid. Asserted within
            # 5 %, and the centre within 2.5 % of the half-width (measured at most 1.9 %)
            assert (up - down) / 2 == pytest.approx(half, rel=0.05), (ay, key)
            assert abs((up + down) / 2 - line[key]) < 0.025 * half, (ay, key)
    # holding 4 m/s^2 between the branches, the torque stays inside the loop
    hold = rows[rows[:, 0] == 2]
    line = car.steady_radius(R, AY_HIGH)['steering_wheel_torque']
    assert np.all(np.abs(hold[:, 5] - line) <= half_MH * 1.02)


def test_no_hysteresis_without_friction():
    """The simple level on the same circle: both branches on the analytic line, the gap between
    them under a tenth of the complex level's friction loop."""
    car, rows = circle_run('default.yaml')
    half_dH, half_MH = _friction_half_widths(H.load('complex.yaml'), car)
    for ay in AY_ORDER:
        line = car.steady_radius(R, ay)
        for column, key, half in ((4, 'steering_wheel_angle', half_dH),
                                  (5, 'steering_wheel_torque', half_MH)):
            up, down = _branch(rows, 1, column, ay), _branch(rows, 3, column, ay)
            assert abs(up - down) / 2 < 0.1 * half, (ay, key, up, down)
            assert abs((up + down) / 2 - line[key]) < 0.02 * half, (ay, key)


AY_TOP = 3.9    # m/s^2: the top of the up branch, still sliding (the turn-around is at 4)


def test_power_assist_halves_the_steering_wheel_torque_at_4_m_s2():
    """Near 4 m/s^2 on the up branch, MH with AS = 2 is about half of MH with AS = 1.

    Why about half and not exactly: the same ay needs the same front force FYF = m ay lR / l and
    aligning torque MS = r FYF (5.21) whatever the steering; AS = 2 halves the torsion-bar torque
    per rack torque (5.22), and the rack friction Fr, which acts on the rack, is assisted too;
    the column friction Fc above the torsion bar is not. On the up branch friction slides, so
    (5.22 with friction, see _friction_half_widths)
        MH = (MS + Fr) / (iS AS) + Fc,   ratio = MH(AS=2) / MH(AS=1) = 0.513 for Table 5.2.
    The up branch at 3.9 m/s^2 is used rather than a hold at 4: after the ramp stops, the
    driver's small correction (the ramp's dynamic lag goes away) turns the wheel back by ~1e-3
    rad, which partly unloads the column friction (z_H = 4e-3 rad): a legitimate state inside
    the loop, but not the sliding branch of Fig. 5.10.
    """
    car_c, rows_c = circle_run('complex.yaml')
    car_a, rows_a = circle_run('power_assist.yaml')
    MH_c, MH_a = _branch(rows_c, 1, 5, AY_TOP), _branch(rows_a, 1, 5, AY_TOP)
    ratio = MH_a / MH_c
    assert 0.45 < ratio < 0.55, ratio
    s = H.load('complex.yaml').steering
    MS = car_c.r * car_c.m * AY_TOP * car_c.lR / car_c.l
    expected_c = (MS + s.rack_friction) / car_c.iS + s.column_friction
    expected_a = (MS + s.rack_friction) / (car_a.iS * car_a.AS) + s.column_friction
    assert car_a.AS == 2.0
    # within 2 %: the ramp's dynamic lag adds ~1 % to the torques
    assert ratio == pytest.approx(expected_a / expected_c, rel=0.02), \
        (ratio, expected_a / expected_c)
    assert MH_c == pytest.approx(expected_c, rel=0.02)
    assert MH_a == pytest.approx(expected_a, rel=0.02)


# --------------------------------------------------------------------------------------------
# The steering equations themselves (Fig. 5.3 chain), at random states
# --------------------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(level=st.sampled_from(['simple', 'complex']), assist=st.sampled_from([1.0, 2.0]),
       torque_mode=st.booleans(), v=st.floats(3.0, 80.0), beta=st.floats(-0.05, 0.05),
       yaw_rate=st.floats(-0.3, 0.3), dH=st.floats(-1.0, 1.0), dH_rate=st.floats(-5.0, 5.0),
       rack=st.floats(-0.06, 0.06), rack_rate=st.floats(-0.5, 0.5), zc=st.floats(-1.0, 1.0),
       zr=st.floats(-1.0, 1.0), MH=st.floats(-20.0, 20.0), rear=st.floats(-0.01, 0.01))
def test_steering_equations(level, assist, torque_mode, v, beta, yaw_rate, dH, dH_rate, rack,
                            rack_rate, zc, zr, MH, rear):
    """model.derivatives and the torque output of the simple/complex level against the chain
    steering wheel -[CT]- pinion iS d* -(rack, assist)- d* -[CR]- d (massless road wheel):
      FYF = CaF (d - beta - lF psi'/v)                         5.4, 5.8
      CR (d* - d) = MS = r FYF   => d = (CR d* + r CaF ak) / (CR + r CaF), ak = beta + lF psi'/v
      MT = CT (dH - iS d*)                                     5.23
      rack   JR d*'' = iS (MT + MA) - MS - dR d*' - F_R,   MA = (AS - 1) MT     5.22
      wheel  JH dH'' = MH - MT - dH_damp dH' - F_H          (torque mode)
      driver torque in angle mode  MH = MT + dH_damp dH' + F_H
      friction F = s0 z + s1 z',  z' = w - |w| z / z_pre,  s0 = Fc / z_pre, s1 = 2 zeta sqrt(s0 J)
    """
    p = H.load('complex.yaml', **{'steering.model': level, 'steering.assist_ratio': assist})
    car, s = H.Car.of(p), p.steering
    x = M.initial_state(p, v)
    zH, zR = zc * s.column_presliding_angle, zr * s.rack_presliding_angle
    for i, val in ((M.X_SIDESLIP, beta), (M.X_YAW_RATE, yaw_rate), (M.X_SW_ANGLE, dH),
                   (M.X_SW_RATE, dH_rate), (M.X_RACK_ANGLE, rack), (M.X_RACK_RATE, rack_rate),
                   (M.X_Z_COLUMN, zH), (M.X_Z_RACK, zR)):
        x[i] = val
    u = M.inputs(M.MODE_TORQUE if torque_mode else M.MODE_ANGLE, steering_wheel_angle=dH,
                 steering_wheel_torque=MH, speed=v, rear_steer_angle=rear)
    P = M.pack(p)
    dx, y = np.zeros(M.NX), np.zeros(M.NY)
    M.derivatives(x, u, P, dx)
    M.outputs(x, u, P, y)
    ak = beta + car.lF * yaw_rate / v
    d = (car.CRaxle * rack + car.r * car.CF * ak) / (car.CRaxle + car.r * car.CF)
    FYF = car.CF * (d - ak)
    FYR = car.CR * (rear - beta + car.lR * yaw_rate / v)
    MS = car.r * FYF
    MT = car.CT * (dH - car.iS * rack)
    MA = (assist - 1.0) * MT

    def friction(z, w, Fc, z_pre, J):
        if level != 'complex':
            return 0.0, 0.0
        s0 = Fc / z_pre
        z_dot = w - abs(w) * z / z_pre
        return s0 * z + 2 * s.presliding_damping_ratio * math.sqrt(s0 * J) * z_dot, z_dot

    F_H, zH_dot = friction(zH, dH_rate, s.column_friction, s.column_presliding_angle,
                           s.wheel_inertia)
    F_R, zR_dot = friction(zR, rack_rate, s.rack_friction, s.rack_presliding_angle,
                           s.rack_inertia)
    rack_acc = (car.iS * (MT + MA) - MS - s.rack_damping * rack_rate - F_R) / s.rack_inertia
    if torque_mode:
        wheel_acc = (MH - MT - s.wheel_damping * dH_rate - F_H) / s.wheel_inertia
        MH_out = MH
    else:
        wheel_acc = 0.0              # angle mode: the rate is prescribed within the step
        MH_out = MT + s.wheel_damping * dH_rate + F_H

    def close(a, b, scale):
        return abs(a - b) <= 1e-9 * scale

    assert close(y[M.Y_RW_ANGLE], d, abs(rack) + abs(ak))
    assert close(y[M.Y_FY_FRONT], FYF, car.CF * (abs(d) + abs(ak)))
    assert close(y[M.Y_ALIGNING_TORQUE], MS, car.r * car.CF * (abs(d) + abs(ak)))
    assert close(y[M.Y_TORSION_BAR_TORQUE], MT, car.CT * (abs(dH) + car.iS * abs(rack)))
    assert close(y[M.Y_SW_TORQUE], MH_out, abs(MH_out) + abs(MT) + 100.0)
    assert dx[M.X_SW_ANGLE] == dH_rate
    assert dx[M.X_RACK_ANGLE] == rack_rate
    rack_scale = (car.iS * assist * abs(MT) + abs(MS) + s.rack_damping * abs(rack_rate)
                  + abs(F_R)) / s.rack_inertia + 1.0
    assert close(dx[M.X_RACK_RATE], rack_acc, rack_scale), (dx[M.X_RACK_RATE], rack_acc)
    wheel_scale = (abs(MH) + abs(MT) + s.wheel_damping * abs(dH_rate) + abs(F_H)) \
        / s.wheel_inertia + 1.0
    assert close(dx[M.X_SW_RATE], wheel_acc, wheel_scale), (dx[M.X_SW_RATE], wheel_acc)
    if level == 'complex':
        assert close(dx[M.X_Z_COLUMN], zH_dot, 2 * abs(dH_rate) + 1e-12)
        assert close(dx[M.X_Z_RACK], zR_dot, 2 * abs(rack_rate) + 1e-12)
    # and the vehicle sees this front force (5.12, 5.13)
    beta_dot = (FYF + FYR) / (car.m * v) - yaw_rate
    assert close(dx[M.X_SIDESLIP], beta_dot, (abs(FYF) + abs(FYR)) / (car.m * v) + 1.0)
    assert close(dx[M.X_YAW_RATE], (FYF * car.lF - FYR * car.lR) / car.Iz,
                 (abs(FYF) * car.lF + abs(FYR) * car.lR) / car.Iz + 1.0)


@pytest.mark.parametrize('start', [-1.0, 0.0, 0.6, 1.0])
@pytest.mark.parametrize('move', [-0.01, -1e-4, 1e-4, 0.003])
def test_presliding_deflection_follows_the_displacement_exactly(start, move):
    """The friction element is rate-independent (Dahl/LuGre without Stribeck): for a monotonic
    displacement dtheta, dz/dtheta = 1 - sign(dtheta) z / z_pre, so after one angle-mode step
        z1 = z_s + (z0 - z_s) exp(-|dtheta| / z_pre),  z_s = sign(dtheta) z_pre."""
    p = H.load('complex.yaml')
    s = p.steering
    sim = H.simulator(p, 20.0, mode=M.MODE_ANGLE, steering_wheel_angle=0.1)
    sim.x[M.X_SW_ANGLE] = 0.1
    sim.x[M.X_Z_COLUMN] = start * s.column_presliding_angle
    rack0, zr0 = sim.x[M.X_RACK_ANGLE], sim.x[M.X_Z_RACK]
    sim.set_inputs(steering_wheel_angle=0.1 + move)
    sim.advance(1)
    zp = s.column_presliding_angle
    z_s = math.copysign(zp, move)
    expected = z_s + (start * zp - z_s) * math.exp(-abs(move) / zp)
    assert sim.x[M.X_Z_COLUMN] == pytest.approx(expected, rel=1e-12, abs=1e-18)
    # the rack's deflection follows the rack's own displacement in that step the same way
    drack = sim.x[M.X_RACK_ANGLE] - rack0
    zpr = s.rack_presliding_angle
    if drack != 0.0:
        z_sr = math.copysign(zpr, drack)
        assert sim.x[M.X_Z_RACK] == pytest.approx(
            z_sr + (zr0 - z_sr) * math.exp(-abs(drack) / zpr), rel=1e-12, abs=1e-18)


@pytest.mark.parametrize('MH', [0.1, 0.2, -0.25])
def test_friction_sticks_below_breakaway_without_creep_or_chatter(MH):
    """A driver torque below the column friction (0.3 N m) at straight running: the wheel moves
    only by its pre-sliding deflection and torsion-bar twist, then stands still: no creep (a
    pure viscous or regularised model would drift) and no chatter (a sign() element would
    flip)."""
    p = H.load('complex.yaml')
    sim = H.simulator(p, V_RAMP, mode=M.MODE_TORQUE, steering_wheel_torque=MH)
    sim.advance(2000)                 # 2 s: the yaw and steering transients have decayed
    a1 = sim.x[M.X_SW_ANGLE]
    rates = []
    for _ in range(80):               # then 8 s more
        sim.advance(100)
        rates.append(sim.x[M.X_SW_RATE])
    a2 = sim.x[M.X_SW_ANGLE]
    s = p.steering
    # pre-sliding: z = z_pre ln(Fc / (Fc - |F|)) at most, plus the twist |MH| / CT
    bound = s.column_presliding_angle * math.log(s.column_friction
                                                 / (s.column_friction - abs(MH))) \
        + abs(MH) / s.torsion_bar_stiffness + 1e-6
    assert abs(a2) <= bound, (a2, bound)
    assert math.copysign(1.0, a2) == math.copysign(1.0, MH)
    assert abs(a2 - a1) < 1e-9 * abs(a2)
    assert np.max(np.abs(rates)) < 1e-9


# --------------------------------------------------------------------------------------------
# Power-assist boost curve over torsion-bar torque and speed (complex level)
# --------------------------------------------------------------------------------------------
BOOST = {'steering.boost_torque': [0.0, 1.0, 3.0, 6.0],
         'steering.boost_assist': [0.0, 0.5, 4.0, 15.0],
         'steering.boost_speed': [0.0, 20.0, 40.0],
         'steering.boost_speed_factor': [2.0, 1.0, 0.6]}


def _boost(MT, v):
    """Assist torque at the pinion: piecewise linear in |MT|, odd, continued with the last slope
    beyond the table, times the factor interpolated over speed (constant beyond the ends)."""
    xs, ys = BOOST['steering.boost_torque'], BOOST['steering.boost_assist']
    a = abs(MT)
    if a > xs[-1]:
        ma = ys[-1] + (ys[-1] - ys[-2]) / (xs[-1] - xs[-2]) * (a - xs[-1])
    else:
        ma = float(np.interp(a, xs, ys))
    f = float(np.interp(v, BOOST['steering.boost_speed'], BOOST['steering.boost_speed_factor']))
    return math.copysign(ma * f, MT)


@pytest.mark.parametrize('MH', [0.5, 2.0, -2.0, 8.0])
@pytest.mark.parametrize('v', [10.0, 30.0, 50.0])
def test_boost_curve_steady_state(MH, v):
    """Torque mode, complex level without friction, steady: the wheel is at rest so MT = MH;
    the rack carries iS (MT + MA(MT, v)) = MS (5.22 with the boost curve as the assist), and the
    vehicle follows from FYF = MS / r as in the closed forms; dH from 5.23/5.24 and 5.8."""
    p = H.load('complex.yaml', **NO_FRICTION, **BOOST)
    car = H.Car.of(p)
    sim = H.simulator(p, v, mode=M.MODE_TORQUE, steering_wheel_torque=MH)
    sim.advance(60000)
    y = H.outputs_dict(sim.outputs())
    MA = _boost(MH, v)
    MS = car.iS * (MH + MA)
    FYF = MS / car.r
    ay = FYF * car.l / (car.m * car.lR)
    yaw_rate = ay / v
    beta = car.lR * yaw_rate / v - car.m * ay * car.lF / car.l / car.CR
    d = beta + car.lF * yaw_rate / v + FYF / car.CF
    dH = car.iS * (d + MS / car.CRaxle) + MH / car.CT
    assert y['assist_torque'] == pytest.approx(MA, rel=1e-6)
    assert y['torsion_bar_torque'] == pytest.approx(MH, rel=1e-6)
    assert y['aligning_torque'] == pytest.approx(MS, rel=1e-6)
    assert y['yaw_rate'] == pytest.approx(yaw_rate, rel=1e-6)
    assert y['steering_wheel_angle'] == pytest.approx(dH, rel=1e-6)


# --------------------------------------------------------------------------------------------
# Known limitation: the angle-mode torque leaves out the steering wheel's inertia
# --------------------------------------------------------------------------------------------
@pytest.mark.xfail(strict=True, reason='angle mode: the output torque MH = MT + dH w + F_H '
                   'omits JH dH\'\' (the wheel moves at constant rate within a step), so the '
                   'torque that holds an angle trajectory does not reproduce it in torque mode; '
                   'reported to the lead (design choice, not fixed here)')
def test_angle_mode_torque_reproduces_the_angle_in_torque_mode():
    """A 2 Hz, 0.1 rad sine steer in angle mode at 80 km/h; the recorded steering-wheel torque,
    replayed in torque mode (one step later: the output of step k is the input of step k+1),
    must give back the angle within 2 % of its amplitude. With JH dH'' added to the recorded
    torque the replay error is ~0.7 %; without it ~17 % (JH w^2 A = 0.71 N m of 4.7 N m)."""
    p = H.load('default.yaml')
    P = M.pack(p)
    n, A, f = 3000, 0.1, 2.0
    t = (np.arange(n) + 1) * 1e-3
    U = np.tile(M.inputs(M.MODE_ANGLE, 0.0, 0.0, V_RAMP), (n, 1))
    U[:, M.U_SW_ANGLE] = A * np.sin(2 * np.pi * f * t)
    Y = H.run_outputs(P, M.initial_state(p, V_RAMP), U)
    Ut = U.copy()
    Ut[:, M.U_MODE] = M.MODE_TORQUE
    Ut[:, M.U_SW_TORQUE] = np.r_[Y[0, M.Y_SW_TORQUE], Y[:-1, M.Y_SW_TORQUE]]
    Yt = H.run_outputs(P, M.initial_state(p, V_RAMP), Ut)
    err = np.max(np.abs(Yt[1000:, M.Y_SW_ANGLE] - U[1000:, M.U_SW_ANGLE]))
    assert err < 0.02 * A, err
