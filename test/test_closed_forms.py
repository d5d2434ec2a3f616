"""Closed forms against the simulation of the analytic level.

Several parameter sets (helpers_model.parameter_sets: the Table 5.2 understeering car, the same
with power assist, a neutral car and an oversteering car below its critical speed) at 20..200
km/h. The expected values are the chapter's equations (5.21, 5.22, 5.26-5.30, 5.38, 5.42, 5.45)
evaluated in helpers_model.Car from the parameter values only.

Tolerance 1e-6 relative (the issue's): the analytic level is linear and its RK4 fixed point is the
exact equilibrium (x + h P(hA)(A x + b) = x  <=>  A x + b = 0), so once the transient has decayed
by 18 decades the only error left is rounding (~1e-13 relative); 1e-6 leaves a wide margin without
hiding any modelling error, which would show as an O(1) relative difference.
"""
import math
import os
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helpers_model as H  # noqa: E402

from vehicle_sim import model as M  # noqa: E402

SETS = H.parameter_sets()
CASES = [(name, kmh) for name in SETS for kmh in H.SPEEDS_KMH]
REL = 1e-6
DH = 0.01      # rad steering-wheel angle: small enough to stay inside every divergence limit
MH = 1.0       # N m driver torque


def _ids(case):
    return f'{case[0]}-{case[1]}kmh'


# --------------------------------------------------------------------------------------------
# The parameter sets are what they claim, and the closed forms are self-consistent
# --------------------------------------------------------------------------------------------
def test_parameter_sets_have_the_intended_character():
    cars = {k: H.Car.of(p) for k, p in SETS.items()}
    assert cars['table52'].K > 0 and cars['table52_assist'].K > 0          # understeer (5.34)
    assert abs(cars['neutral'].K) < 1e-15                                   # neutral (5.35)
    assert cars['oversteer'].K < 0                                          # oversteer (5.36)
    # below its critical speed everywhere in 20..200 km/h, with a margin
    assert cars['oversteer'].critical_speed > 1.1 * 200 * H.KMH
    for p in SETS.values():
        assert p.steering.model == 'analytic'


@pytest.mark.parametrize('case', CASES, ids=_ids)
def test_closed_forms_self_consistent(case):
    """Checks of the derivations in helpers_model, independent of the model."""
    car, v = H.Car.of(SETS[case[0]]), case[1] * H.KMH
    A = car.matrix(v)
    # det(A) of the 2x2 system is wn^2 of 5.38, -tr(A) is 2 D wn
    assert np.linalg.det(A) == pytest.approx(car.natural_frequency(v) ** 2, rel=1e-12)
    assert -np.trace(A) == pytest.approx(2 * car.damping_ratio(v) * car.natural_frequency(v),
                                         rel=1e-12)
    # the steady state from 5.45 returns the held angle through 5.26 (and 5.30, R = v/yaw rate)
    s = car.steady_angle(v, DH)
    assert s['steering_wheel_angle'] == pytest.approx(DH, rel=1e-12)
    R = v / s['yaw_rate']
    assert car.steady_radius(R, s['lateral_acceleration'])['steering_wheel_angle'] == \
        pytest.approx(DH, rel=1e-12)
    # and is an equilibrium of the 2x2 system driven by dH/iS at the front axle
    b = np.array([car.CFe / (car.m * v), car.CFe * car.lF / car.Iz]) * DH / car.iS
    xdot = A @ np.array([s['sideslip_angle'], s['yaw_rate']]) + b
    assert np.all(np.abs(xdot) < 1e-12 * abs(s['yaw_rate']) * 100)
    # torque-mode steady state holds the torque
    t = car.steady_torque(v, MH)
    assert t['steering_wheel_torque'] == pytest.approx(MH, rel=1e-12)


# --------------------------------------------------------------------------------------------
# Equations of motion: model.derivatives is 5.11-5.13 with 5.8, 5.9, 5.16 and 5.28
# --------------------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from(sorted(SETS)), v=st.floats(3.0, 90.0), beta=st.floats(-0.1, 0.1),
       yaw_rate=st.floats(-0.5, 0.5), dH=st.floats(-1.0, 1.0), rear=st.floats(-0.02, 0.02),
       fy=st.floats(-3000, 3000), mz=st.floats(-3000, 3000), v_cmd=st.floats(0.0, 100.0))
def test_derivatives_are_the_single_track_equations(name, v, beta, yaw_rate, dH, rear, fy, mz,
                                                    v_cmd):
    p = SETS[name]
    car = H.Car.of(p)
    x = M.initial_state(p, v)
    x[M.X_SIDESLIP], x[M.X_YAW_RATE], x[M.X_SW_ANGLE] = beta, yaw_rate, dH
    u = M.inputs(mode=M.MODE_ANGLE, steering_wheel_angle=dH, speed=v_cmd, rear_steer_angle=rear,
                 side_force=fy, yaw_moment=mz)
    dx = np.zeros(M.NX)
    M.derivatives(x, u, M.pack(p), dx)
    # 5.11: the net longitudinal force per mass follows the command, limited to +-a_max
    tau, a_max = p.vehicle.speed_time_constant, p.vehicle.max_longitudinal_acceleration
    a_t = min(max((v_cmd - v) / tau, -a_max), a_max)
    # 5.8, 5.9 slip angles; 5.4 forces with the effective front stiffness (5.28)
    FYF = car.CFe * (dH / car.iS - beta - car.lF * yaw_rate / v)
    FYR = car.CRe * (rear - beta + car.lR * yaw_rate / v)
    # 5.12 with ar = v (beta' + psi') (5.16):  m at beta + m v (beta' + psi') = FYF + FYR + FYa
    beta_dot = (FYF + FYR + fy - car.m * a_t * beta) / (car.m * v) - yaw_rate
    # 5.13: Iz psi'' = FYF lF - FYR lR + MZa
    yaw_acc = (FYF * car.lF - FYR * car.lR + mz) / car.Iz
    # tolerance: rounding of sums of terms up to |F|/(m v) ~ 1e3 times the result; 1e-9 of the
    # largest term is far above rounding and far below any wrong coefficient
    scale_b = (abs(FYF) + abs(FYR) + abs(fy) + car.m * abs(a_t * beta)) / (car.m * v) \
        + abs(yaw_rate) + 1e-12
    scale_r = (abs(FYF) * car.lF + abs(FYR) * car.lR + abs(mz)) / car.Iz + 1e-12
    assert dx[M.X_SPEED] == pytest.approx(a_t, rel=1e-12, abs=1e-15)
    assert abs(dx[M.X_SIDESLIP] - beta_dot) <= 1e-9 * scale_b
    assert abs(dx[M.X_YAW_RATE] - yaw_acc) <= 1e-9 * scale_r
    assert dx[M.X_YAW] == yaw_rate
    # plane motion along the course angle psi + beta (Fig. 5.1)
    course = x[M.X_YAW] + beta
    assert dx[M.X_POS_X] == pytest.approx(v * math.cos(course), rel=1e-12)
    assert dx[M.X_POS_Y] == pytest.approx(v * math.sin(course), rel=1e-12, abs=1e-12 * v)
    # lateral acceleration output: ay = at beta + v (beta' + psi') (5.12 left-hand side / m)
    y = np.zeros(M.NY)
    M.outputs(x, u, M.pack(p), y)
    ay = a_t * beta + v * (beta_dot + yaw_rate)
    assert abs(y[M.Y_LAT_ACC] - ay) <= 1e-9 * (v * scale_b + abs(a_t * beta))
    assert y[M.Y_LAT_ACC] == pytest.approx((FYF + FYR + fy) / car.m, rel=1e-7, abs=1e-9)
    # aligning torque 5.21 and steering-wheel torque 5.22
    assert y[M.Y_ALIGNING_TORQUE] == pytest.approx(car.r * FYF, rel=1e-9, abs=1e-9)
    assert y[M.Y_SW_TORQUE] == pytest.approx(car.r * FYF / (car.iS * car.AS), rel=1e-9,
                                             abs=1e-9)


# --------------------------------------------------------------------------------------------
# Steady states of the simulation (model.Simulator) against the closed forms
# --------------------------------------------------------------------------------------------
def _settle(p, v, matrix, **inputs):
    sim = H.simulator(p, v, **inputs)
    rate = H.slowest_rate(np.linalg.eigvals(matrix))
    sim.advance(H.settle_steps(rate, sim.h))
    y = H.outputs_dict(sim.outputs())
    # the end state is an equilibrium: derivative ~ 0 (relative to the rates the transient had)
    dx = np.zeros(M.NX)
    M.derivatives(sim.x, sim.u, sim.P, dx)
    scale = abs(y['yaw_rate'])
    assert abs(dx[M.X_SIDESLIP]) < 1e-10 * scale and abs(dx[M.X_YAW_RATE]) < 1e-10 * scale * 10
    assert y['status'] == 0 or int(y['status']) == M.STATUS_BEYOND_LINEAR_RANGE
    return y


def _scales(car, v, s):
    """Magnitude of the largest term of each quantity, for quantities that can pass through
    zero at some speed (sideslip: lR psi'/v - FYR/CaR; road-wheel angle: l psi'/v + ...)."""
    return {'sideslip_angle': car.lR * abs(s['yaw_rate']) / v,
            'road_wheel_angle': car.l * abs(s['yaw_rate']) / v}


@pytest.mark.parametrize('case', CASES, ids=_ids)
def test_steady_state_angle_mode(case):
    name, kmh = case
    p, v = SETS[name], kmh * H.KMH
    car = H.Car.of(p)
    y = _settle(p, v, car.matrix(v), mode=M.MODE_ANGLE, steering_wheel_angle=DH)
    expected = car.steady_angle(v, DH)
    scales = _scales(car, v, expected)
    for key in ('yaw_rate', 'sideslip_angle', 'lateral_acceleration', 'steering_wheel_torque',
                'road_wheel_angle', 'aligning_torque', 'lateral_force_front',
                'lateral_force_rear', 'steering_wheel_angle'):
        assert H.rel_close(y[key], expected[key], REL, scales.get(key, 0.0)), \
            f'{key}: simulated {y[key]!r}, closed form {expected[key]!r}'
    # the yaw gain 5.45 and the steering response 5.46 directly
    assert H.rel_close(y['yaw_rate'] / DH, car.yaw_gain(v), REL)
    assert H.rel_close(y['lateral_acceleration'] / DH, v * car.yaw_gain(v), REL)


@pytest.mark.parametrize('case', CASES, ids=_ids)
def test_steady_state_torque_mode(case):
    """A held driver torque: the steering-wheel angle follows 5.26 with the steady front force."""
    name, kmh = case
    p, v = SETS[name], kmh * H.KMH
    car = H.Car.of(p)
    y = _settle(p, v, car.torque_mode_matrix(v), mode=M.MODE_TORQUE, steering_wheel_torque=MH)
    expected = car.steady_torque(v, MH)
    scales = _scales(car, v, expected)
    for key in ('steering_wheel_angle', 'yaw_rate', 'sideslip_angle', 'lateral_acceleration',
                'road_wheel_angle', 'aligning_torque', 'steering_wheel_torque'):
        assert H.rel_close(y[key], expected[key], REL, scales.get(key, 0.0)), \
            f'{key}: simulated {y[key]!r}, closed form {expected[key]!r}'


# --------------------------------------------------------------------------------------------
# Eigenvalues of the linearised model: wn (5.38) and D
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize('case', CASES, ids=_ids)
def test_natural_frequency_and_damping_from_the_linearised_model(case):
    name, kmh = case
    p, v = SETS[name], kmh * H.KMH
    car = H.Car.of(p)
    x0 = M.initial_state(p, v)
    u = M.inputs(mode=M.MODE_ANGLE, steering_wheel_angle=0.0, speed=v)
    J = H.jacobian(M.pack(p), x0, u, H.VEHICLE_STATES)
    # the matrix itself, element by element (locates a wrong term if there is one)
    np.testing.assert_allclose(J, car.matrix(v), rtol=1e-8, atol=1e-12)
    lam = np.linalg.eigvals(J)
    wn = math.sqrt(float(np.real(lam[0] * lam[1])))
    D = -float(np.real(lam[0] + lam[1])) / (2.0 * wn)
    assert H.rel_close(wn, car.natural_frequency(v), REL), (wn, car.natural_frequency(v))
    assert H.rel_close(D, car.damping_ratio(v), REL), (D, car.damping_ratio(v))


def test_linearisation_is_exact_for_the_linear_level():
    """Central differences of a linear function do not depend on the step: two steps agree to
    rounding, so the eigenvalue comparison above is not limited by the differencing."""
    p, v = SETS['table52'], 80 * H.KMH
    x0 = M.initial_state(p, v)
    u = M.inputs(mode=M.MODE_ANGLE, speed=v)
    J1 = H.jacobian(M.pack(p), x0, u, H.VEHICLE_STATES, eps=1e-7)
    J2 = H.jacobian(M.pack(p), x0, u, H.VEHICLE_STATES, eps=1e-3)
    np.testing.assert_allclose(J1, J2, rtol=1e-8)


# --------------------------------------------------------------------------------------------
# The integrator: transient against the exact solution, and its order
# --------------------------------------------------------------------------------------------
def _transient_error(rate_hz):
    """Yaw rate at t = 0.4 s from a disturbed start with the wheel held, against the exact
    solution x(t) = x_ss + expm(A t) (x0 - x_ss) of the 2x2 system (eigen-decomposition)."""
    p = SETS['table52'].replace(**{'simulation.physics_rate_hz': rate_hz})
    car, v = H.Car.of(p), 80 * H.KMH
    ss = car.steady_angle(v, DH)
    sim = H.simulator(p, v, mode=M.MODE_ANGLE, steering_wheel_angle=DH)
    sim.x[M.X_SW_ANGLE] = DH                   # held from the start: no input ramp
    sim.x[M.X_SIDESLIP], sim.x[M.X_YAW_RATE] = 0.01, -0.05
    t = 0.4
    sim.advance(int(round(t * rate_hz)))
    A = car.matrix(v)
    w, V = np.linalg.eig(A)
    x0 = np.array([0.01 - ss['sideslip_angle'], -0.05 - ss['yaw_rate']])
    exact = ss['yaw_rate'] + np.real(V @ (np.exp(w * t) * np.linalg.solve(V, x0)))[1]
    return abs(sim.x[M.X_YAW_RATE] - exact) / 0.05


def test_rk4_transient_is_exact_to_fourth_order():
    e1, e2, e4 = (_transient_error(r) for r in (250.0, 500.0, 1000.0))
    assert e4 < 1e-7                       # at the default 1 kHz
    # global error O(h^4): halving h divides it by 2^4 = 16 (12..20 allows the O(h^5) remainder)
    assert 12 < e1 / e2 < 20 and 12 < e2 / e4 < 20, (e1, e2, e4)


# --------------------------------------------------------------------------------------------
# Longitudinal motion (5.11) and the low-speed kinematic model
# --------------------------------------------------------------------------------------------
def test_speed_follows_the_command_through_the_limited_drive_force():
    """5.11 with the net force per mass a_t = clip((v_cmd - v)/tau, -a_max, a_max): from 10 to
    30 m/s with tau = 2 s, a_max = 4 m/s^2 the car accelerates at a_max until v_cmd - v =
    tau a_max (22 m/s, at t1 = 3 s), then v = v_cmd - tau a_max exp(-(t - t1)/tau). RK4 across
    the kink of the clip is first order there, so 1e-6 m/s (not rounding) is the tolerance."""
    p = SETS['table52']
    tau, a_max = p.vehicle.speed_time_constant, p.vehicle.max_longitudinal_acceleration
    assert (tau, a_max) == (2.0, 4.0)
    sim = H.simulator(p, 10.0, mode=M.MODE_ANGLE)
    sim.set_inputs(speed=30.0)
    t1 = (30.0 - tau * a_max - 10.0) / a_max
    for t in (1.0, 2.5, 4.0, 8.0):
        sim.advance(int(round(t * 1000)) - sim.step_index)
        v_exact = 10.0 + a_max * t if t <= t1 else 30.0 - tau * a_max * math.exp(-(t - t1) / tau)
        assert abs(sim.output('speed') - v_exact) < 1e-6, (t, sim.output('speed'), v_exact)
    # braking below zero stops at standstill and stays there, lateral outputs finite
    sim.set_inputs(speed=-10.0, steering_wheel_angle=0.3)
    sim.advance(20000)
    y = sim.outputs()
    assert sim.output('speed') == 0.0 and np.all(np.isfinite(y))


@pytest.mark.parametrize('v', [0.0, 0.3, 0.5, 0.9])
@pytest.mark.parametrize('level', ['analytic', 'simple', 'complex'])
def test_kinematic_model_below_the_blend(v, level):
    """Below v_kin/2 the lateral motion is the kinematic single-track model: zero slip at both
    axles in 5.8/5.9 gives psi' = v (d - dR) / l and beta = (lR d + lF dR) / l, with d the
    model's own road-wheel angle (whatever the compliance makes of it)."""
    p = SETS['table52'].replace(**{'steering.model': level})
    assert v < 0.5 * p.vehicle.kinematic_speed
    car = H.Car.of(p)
    sim = H.simulator(p, v, mode=M.MODE_ANGLE, steering_wheel_angle=0.3, rear_steer_angle=0.004)
    sim.advance(5000)                        # kinematic time constant 0.05 s: e^-100
    y = H.outputs_dict(sim.outputs())
    d, dR = y['road_wheel_angle'], 0.004
    assert y['yaw_rate'] == pytest.approx(v * (d - dR) / car.l, rel=1e-9, abs=1e-15)
    assert y['sideslip_angle'] == pytest.approx((car.lR * d + car.lF * dR) / car.l, rel=1e-9)
    assert int(y['status']) & M.STATUS_LOW_SPEED


def test_steady_state_is_continuous_across_the_low_speed_blend():
    """From standstill through v_kin/2 and v_kin to 4 m/s the steady curvature psi'/v and the
    road-wheel angle of a held steering-wheel angle change smoothly: no jump between neighbours
    0.02 m/s apart larger than 2 % (the largest slope is at standstill, ~0.6 %/0.02 m/s)."""
    p = SETS['table52']
    speeds = np.arange(0.02, 4.0, 0.02)
    curv, d = [], []
    for v in speeds:
        sim = H.simulator(p, float(v), mode=M.MODE_ANGLE, steering_wheel_angle=0.3)
        sim.advance(4000)
        curv.append(sim.output('yaw_rate') / v)
        d.append(sim.output('road_wheel_angle'))
    for series in (np.array(curv), np.array(d)):
        jumps = np.abs(np.diff(series)) / np.abs(series[1:])
        assert jumps.max() < 0.02, (speeds[int(np.argmax(jumps))], jumps.max())
    # and at 4 m/s it is the dynamic closed form (5.45) to 1e-3 (still settling slightly)
    assert curv[-1] == pytest.approx(H.Car.of(p).yaw_gain(speeds[-1]) * 0.3 / speeds[-1],
                                     rel=1e-3)


# --------------------------------------------------------------------------------------------
# Tyre lag
# --------------------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(level=st.sampled_from(['analytic', 'simple']), sigma=st.floats(0.05, 2.0),
       v=st.floats(3.0, 90.0), beta=st.floats(-0.05, 0.05), yaw_rate=st.floats(-0.3, 0.3),
       dH=st.floats(-0.5, 0.5), rack=st.floats(-0.03, 0.03), FYF=st.floats(-5000, 5000),
       FYR=st.floats(-5000, 5000))
def test_tyre_lag_equations(level, sigma, v, beta, yaw_rate, dH, rack, FYF, FYR):
    """First-order tyre lag (relaxation length sigma) on both axles: dF/dt = v/sigma (Ca a - F)
    with the slip angles of 5.8/5.9; with the lag the front force is a state, so the road-wheel
    angle follows from the compliance: 5.26 (analytic level, dH/iS - r FYF/CS) or 5.24 (rack
    level, d* - r FYF/CR)."""
    p = SETS['table52'].replace(**{'steering.model': level, 'tyres.relaxation_length': sigma})
    car = H.Car.of(p)
    x = M.initial_state(p, v)
    x[M.X_SIDESLIP], x[M.X_YAW_RATE], x[M.X_SW_ANGLE] = beta, yaw_rate, dH
    x[M.X_RACK_ANGLE], x[M.X_FY_FRONT], x[M.X_FY_REAR] = rack, FYF, FYR
    u = M.inputs(M.MODE_ANGLE, steering_wheel_angle=dH, speed=v)
    dx, y = np.zeros(M.NX), np.zeros(M.NY)
    M.derivatives(x, u, M.pack(p), dx)
    M.outputs(x, u, M.pack(p), y)
    if level == 'analytic':
        d = dH / car.iS - car.r * FYF / car.CS
    else:
        d = rack - car.r * FYF / car.CRaxle
    aF = d - beta - car.lF * yaw_rate / v
    aR = -beta + car.lR * yaw_rate / v
    k = v / sigma
    assert y[M.Y_RW_ANGLE] == pytest.approx(d, rel=1e-9, abs=1e-12)
    assert y[M.Y_FY_FRONT] == FYF and y[M.Y_FY_REAR] == FYR
    scale = k * (car.CF * (abs(d) + abs(beta) + car.lF * abs(yaw_rate) / v) + abs(FYF))
    assert abs(dx[M.X_FY_FRONT] - k * (car.CF * aF - FYF)) <= 1e-9 * scale
    scale = k * (car.CR * (abs(beta) + car.lR * abs(yaw_rate) / v) + abs(FYR))
    assert abs(dx[M.X_FY_REAR] - k * (car.CR * aR - FYR)) <= 1e-9 * scale
    # the lagged forces drive the vehicle (5.12, 5.13)
    assert dx[M.X_YAW_RATE] == pytest.approx((FYF * car.lF - FYR * car.lR) / car.Iz, rel=1e-9,
                                             abs=1e-9)
