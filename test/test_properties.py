"""Property tests: mirror symmetry, small-input linearity,
determinism, no NaN/inf anywhere in the documented input ranges, and divergence reported as a
status for an oversteering car above its critical speed.

Inputs are piecewise constant (1-3 segments) over all three levels, tyre lag off and on,
speeds 0..100 m/s including standstill. Example counts are modest (40) and deadline=None because
the first example compiles or loads the numba kernels.
"""
import math
import os
import sys

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helpers_model as H  # noqa: E402

from vehicle_sim import model as M  # noqa: E402

SETTINGS = dict(max_examples=40, deadline=None)
SEGMENT_STEPS = 400                 # 0.4 s per input segment at 1 kHz
BASE = H.load('complex.yaml')       # Table 5.2 car with every steering parameter set
MAX_ANGLE = BASE.steering.max_wheel_angle
MAX_TORQUE = BASE.steering.max_wheel_torque

# Outputs that change sign under the mirror y -> -y (everything lateral), and those that do not.
LATERAL_OUTPUTS = [M.OUTPUT_NAMES.index(n) for n in (
    'yaw_rate', 'sideslip_angle', 'lateral_acceleration', 'steering_wheel_angle',
    'steering_wheel_rate', 'steering_wheel_torque', 'road_wheel_angle', 'road_wheel_rate',
    'aligning_torque', 'torsion_bar_torque', 'assist_torque', 'lateral_force_front',
    'lateral_force_rear', 'slip_angle_front', 'slip_angle_rear', 'y', 'yaw', 'yaw_acceleration',
    'motor_torque', 'motor_angle', 'motor_rate', 'torsion_bar_twist', 'torsion_bar_twist_rate',
    'rack_travel', 'rack_velocity', 'rack_force', 'rack_actuator_force',
    'road_wheel_angle_reference', 'feedback_torque')]
EVEN_OUTPUTS = [M.OUTPUT_NAMES.index(n) for n in (
    'speed', 'longitudinal_acceleration', 'x', 'status', 'wheel_speed_front', 'wheel_speed_rear',
    'slip_ratio_front', 'slip_ratio_rear', 'longitudinal_force_front', 'longitudinal_force_rear',
    'drive_torque', 'brake_torque')]
assert sorted(LATERAL_OUTPUTS + EVEN_OUTPUTS) == list(range(M.NY))
# the lateral inputs; mode and speed are even
LATERAL_INPUTS = [M.U_SW_ANGLE, M.U_SW_TORQUE, M.U_REAR_STEER, M.U_FY_AERO, M.U_MZ_AERO,
                  M.U_EPS_MOTOR_TORQUE, M.U_RW_ANGLE_CMD, M.U_FEEDBACK_TORQUE]

_PACKED = {}


def packed(level, sigma, friction=True):
    key = (level, sigma, friction)
    if key not in _PACKED:
        over = {'steering.model': level, 'tyres.relaxation_length': sigma}
        if not friction:
            over.update({'steering.column_friction': 0.0, 'steering.rack_friction': 0.0})
        _PACKED[key] = M.pack(BASE.replace(**over))
    return _PACKED[key]


speeds = st.one_of(st.sampled_from([0.0, 0.3, 1.0, 1.5, 2.0]), st.floats(0.0, 100.0))


def segments(angle, torque, rear, force, moment, n_max=3):
    seg = st.tuples(st.sampled_from([M.MODE_ANGLE, M.MODE_TORQUE]), st.floats(-angle, angle),
                    st.floats(-torque, torque), speeds, st.floats(-rear, rear),
                    st.floats(-force, force), st.floats(-moment, moment))
    return st.lists(seg, min_size=1, max_size=n_max)


def input_rows(segs, steps=SEGMENT_STEPS):
    U = np.zeros((len(segs) * steps, M.NU))
    for k, (mode, angle, torque, v_cmd, rear, fy, mz) in enumerate(segs):
        U[k * steps:(k + 1) * steps] = M.inputs(mode, angle, torque, v_cmd, rear, fy, mz)
    return U


def simulate(P, v0, U, decimation=1):
    x = np.zeros(M.NX)
    x[M.X_SPEED] = v0
    Y = np.zeros((U.shape[0] // decimation, M.NY))
    M.run(x, np.ascontiguousarray(U), P, 1e-3, U.shape[0], Y, decimation)
    return x, Y


levels = st.sampled_from(['analytic', 'simple', 'complex'])
lags = st.sampled_from([0.0, 0.05, 0.5])      # off, the smallest allowed, a typical one


# --------------------------------------------------------------------------------------------
@settings(**SETTINGS)
@given(level=levels, sigma=lags, v0=speeds,
       segs=segments(MAX_ANGLE, MAX_TORQUE, 0.1, 5000.0, 5000.0))
def test_no_nan_or_inf_for_inputs_in_the_documented_ranges(level, sigma, v0, segs):
    """Steering-wheel angle within +-steering.max_wheel_angle, torque within
    +-steering.max_wheel_torque, speeds 0..100 m/s (initial and commanded, standstill included),
    rear steer +-0.1 rad, gusts up to 5 kN / 5 kN m: every output and state finite at every step,
    whatever the status (large inputs may legitimately leave the linear range or diverge)."""
    x, Y = simulate(packed(level, sigma), v0, input_rows(segs))
    assert np.all(np.isfinite(Y)), M.OUTPUT_NAMES[int(np.nonzero(~np.isfinite(Y))[1][0])]
    assert np.all(np.isfinite(x))
    assert np.all(Y[:, M.Y_SPEED] >= 0.0)


@pytest.mark.parametrize('level', ['analytic', 'simple', 'complex'])
@pytest.mark.parametrize('sigma', [0.0, 0.05])
@pytest.mark.parametrize('v0', [0.0, 1.0, 100.0])
def test_extreme_corner_inputs_stay_finite(level, sigma, v0):
    """The corners of the documented ranges, switched abruptly: full lock one way to full lock
    the other, full torque, standstill and 100 m/s."""
    segs = [(M.MODE_ANGLE, MAX_ANGLE, 0, v0, 0.1, 5000, -5000),
            (M.MODE_ANGLE, -MAX_ANGLE, 0, 100 - v0, -0.1, -5000, 5000),
            (M.MODE_TORQUE, 0, MAX_TORQUE, v0, 0, 0, 0),
            (M.MODE_TORQUE, 0, -MAX_TORQUE, 0.0, 0, 0, 0)]
    x, Y = simulate(packed(level, sigma), v0, input_rows(segs))
    assert np.all(np.isfinite(Y)) and np.all(np.isfinite(x))


# --------------------------------------------------------------------------------------------
def mirrored(U):
    Um = U.copy()
    Um[:, LATERAL_INPUTS] *= -1.0
    return Um


@settings(**SETTINGS)
@given(level=levels, sigma=lags, v0=speeds,
       segs=segments(2.0, 10.0, 0.05, 3000.0, 3000.0))
def test_mirror_symmetry(level, sigma, v0, segs):
    """Negated steering and disturbance inputs give exactly negated lateral outputs and identical
    longitudinal ones (the car is symmetric about its x-z plane). IEEE arithmetic is symmetric
    under negation (rounding to nearest is), so the mirror image is exact, bit for bit."""
    P = packed(level, sigma)
    U = input_rows(segs)
    x, Y = simulate(P, v0, U)
    xm, Ym = simulate(P, v0, mirrored(U))
    np.testing.assert_array_equal(Ym[:, LATERAL_OUTPUTS], -Y[:, LATERAL_OUTPUTS])
    np.testing.assert_array_equal(Ym[:, EVEN_OUTPUTS], Y[:, EVEN_OUTPUTS])


# --------------------------------------------------------------------------------------------
# Small-input linearity: the analytic level (and the simple level, and the complex level without
# friction) is linear in the lateral inputs at any speed profile: y(a u1 + b u2) = a y(u1) +
# b y(u2). Positions x, y are excluded (cos/sin of the course angle); everything else lateral,
# yaw angle included, is linear. Inputs are small so no divergence limit is approached (at the
# low-speed blend 1 N m turns the wheel by ~0.5 rad/s, so torques stay below 0.2 N m).
LINEAR_OUTPUTS = [i for i in LATERAL_OUTPUTS if i != M.Y_POS_Y]
small_segments = st.lists(
    st.tuples(st.sampled_from([M.MODE_ANGLE, M.MODE_TORQUE]), st.floats(-0.05, 0.05),
              st.floats(-0.2, 0.2), st.floats(-0.002, 0.002), st.floats(-300.0, 300.0),
              st.floats(-300.0, 300.0)), min_size=1, max_size=3)


def _lateral_rows(mode_and_speed, lateral):
    U = np.zeros((len(lateral) * SEGMENT_STEPS, M.NU))
    for k, ((mode, v_cmd), (angle, torque, rear, fy, mz)) in enumerate(zip(mode_and_speed,
                                                                        lateral)):
        U[k * SEGMENT_STEPS:(k + 1) * SEGMENT_STEPS] = M.inputs(mode, angle, torque, v_cmd,
                                                                rear, fy, mz)
    return U


@settings(**SETTINGS)
@given(level=st.sampled_from(['analytic', 'simple', 'complex-no-friction']), sigma=lags,
       v0=st.floats(0.0, 60.0), v_cmd=st.floats(0.0, 60.0), segs=small_segments,
       other=small_segments, a=st.floats(-1.0, 1.0), b=st.floats(-1.0, 1.0))
def test_small_input_linearity(level, sigma, v0, v_cmd, segs, other, a, b):
    # the steering lock is a saturation: below the kinematic speed the aligning torque fades
    # (FYF -> 0 with the lateral acceleration), so a driver torque turns the wheel to the lock
    kinematic_speed = BASE.vehicle.kinematic_speed
    assume(min(v0, v_cmd) >= kinematic_speed
           or all(s[0] == M.MODE_ANGLE for s in segs + other))
    if level == 'complex-no-friction':
        P = packed('complex', sigma, friction=False)
    else:
        P = packed(level, sigma)
    n = len(segs)
    modes = [(s[0], v_cmd) for s in segs]
    u1 = [s[1:] for s in segs]
    u2 = [o[1:] for o in (other * 3)[:n]]
    combo = [tuple(a * p + b * q for p, q in zip(s1, s2)) for s1, s2 in zip(u1, u2)]
    _, Y1 = simulate(P, v0, _lateral_rows(modes, u1))
    _, Y2 = simulate(P, v0, _lateral_rows(modes, u2))
    _, Y = simulate(P, v0, _lateral_rows(modes, combo))
    expected = a * Y1[:, LINEAR_OUTPUTS] + b * Y2[:, LINEAR_OUTPUTS]
    # rounding: each output is a sum of O(1e3) terms over the run; 1e-9 of the largest value of
    # that output in the three runs is far above it and far below any nonlinearity
    scale = np.maximum(np.max(np.abs(Y1[:, LINEAR_OUTPUTS]), axis=0) * abs(a)
                       + np.max(np.abs(Y2[:, LINEAR_OUTPUTS]), axis=0) * abs(b), 1e-300)
    # a slip angle is a difference of angles (5.8, 5.9): it rounds relative to them, so where it
    # is ~0 in theory (torque mode without torque: FYF = 0) its scale is theirs
    names = [M.OUTPUT_NAMES[i] for i in LINEAR_OUTPUTS]
    angle_scale = max(scale[names.index('sideslip_angle')], scale[names.index('road_wheel_angle')])
    for slip in ('slip_angle_front', 'slip_angle_rear'):
        scale[names.index(slip)] = max(scale[names.index(slip)], angle_scale)
    err = np.max(np.abs(Y[:, LINEAR_OUTPUTS] - expected), axis=0) / scale
    worst = int(np.argmax(err))
    assert err[worst] < 1e-9, (M.OUTPUT_NAMES[LINEAR_OUTPUTS[worst]], err[worst])
    np.testing.assert_array_equal(Y[:, M.Y_SPEED], Y1[:, M.Y_SPEED])


# --------------------------------------------------------------------------------------------
@settings(**SETTINGS)
@given(level=levels, sigma=lags, v0=speeds, segs=segments(3.0, 20.0, 0.05, 3000.0, 3000.0))
def test_determinism(level, sigma, v0, segs):
    """Bit-identical repeats; and the Simulator stepped one step at a time with the inputs set
    before each step (as the node does) equals one model.run over the recorded input stream."""
    P = packed(level, sigma)
    U = input_rows(segs, steps=150)
    x1, Y1 = simulate(P, v0, U)
    x2, Y2 = simulate(P, v0, U)
    np.testing.assert_array_equal(Y1, Y2)
    np.testing.assert_array_equal(x1, x2)
    p = BASE.replace(**{'steering.model': level, 'tyres.relaxation_length': sigma})
    sim = M.Simulator(p)
    sim.reset(speed=v0)
    names = ('mode', 'steering_wheel_angle', 'steering_wheel_torque', 'speed',
             'rear_steer_angle', 'side_force', 'yaw_moment')
    idx = (M.U_MODE, M.U_SW_ANGLE, M.U_SW_TORQUE, M.U_SPEED, M.U_REAR_STEER, M.U_FY_AERO,
           M.U_MZ_AERO)
    Ys = np.zeros_like(Y1)
    for k in range(U.shape[0]):
        sim.set_inputs(**{n: U[k, i] for n, i in zip(names, idx)})
        sim.advance(1)
        Ys[k] = sim.outputs()
    np.testing.assert_array_equal(Ys, Y1)
    np.testing.assert_array_equal(sim.x, x1)
    # and a reset starts over identically
    sim.reset(speed=v0)
    sim.set_inputs(**{n: U[0, i] for n, i in zip(names, idx)})
    sim.advance(1)
    np.testing.assert_array_equal(sim.outputs(), Y1[0])


# --------------------------------------------------------------------------------------------
OVERSTEER = H.parameter_sets()['oversteer']          # v_crit ~ 229 km/h (helpers_model)


@settings(**SETTINGS)
@given(level=levels, factor=st.floats(1.1, 1.5), dH=st.floats(1e-4, 0.01),
       sign=st.sampled_from([-1.0, 1.0]), lag=st.sampled_from([0.0, 0.3]))
def test_oversteer_above_critical_speed_reports_divergence(level, factor, dH, sign, lag):
    """Above v_crit (5.42: 1 + K v^2 < 0) the fixed-control car is unstable; it must end as
    status 'diverged' (and 'above critical speed'), never NaN/inf. The run time comes from the
    unstable eigenvalue of the 2x2 system (helpers_model.Car.matrix): growth from the input's
    steady-state scale to the divergence limits (|beta| 0.7 rad, |psi'| 5 rad/s) needs
    ln(1e6)/lambda at most; twice that is given (tyre lag shifts lambda only slightly).
    One input only, so no combination of inputs can cancel the unstable mode's excitation."""
    p = OVERSTEER.replace(**{'steering.model': level, 'tyres.relaxation_length': lag})
    car = H.Car.of(p)
    v = min(factor * car.critical_speed, 100.0)
    assert 1.0 + car.K * v * v < 0.0
    lam = float(np.max(np.linalg.eigvals(car.matrix(v)).real))
    assert lam > 0.0
    n = int(math.ceil(2.0 * math.log(1e6) / lam / 1e-3))
    U = M.inputs(M.MODE_ANGLE, sign * dH, 0.0, v).reshape(1, M.NU)
    x = M.initial_state(p, v)
    Y = np.zeros((max(n // 100, 1), M.NY))
    M.run(x, U, M.pack(p), 1e-3, n, Y, 100)
    assert np.all(np.isfinite(Y)) and np.all(np.isfinite(x))
    status = int(Y[-1, M.Y_STATUS])
    assert status & M.STATUS_DIVERGED, status
    assert status & M.STATUS_ABOVE_CRITICAL_SPEED, status
    assert int(Y[0, M.Y_STATUS]) & M.STATUS_ABOVE_CRITICAL_SPEED      # flagged from the start


@pytest.mark.parametrize('level', ['analytic', 'simple', 'complex'])
def test_oversteer_below_critical_speed_is_stable_and_not_flagged(level):
    p = OVERSTEER.replace(**{'steering.model': level})
    car = H.Car.of(p)
    v = 0.9 * car.critical_speed
    sim = H.simulator(p, v, mode=M.MODE_ANGLE, steering_wheel_angle=0.005)
    sim.advance(60000)
    y = H.outputs_dict(sim.outputs())
    assert not int(y['status']) & (M.STATUS_DIVERGED | M.STATUS_ABOVE_CRITICAL_SPEED)
    if level != 'complex':       # friction shifts the steady state; the others are the closed form
        assert H.rel_close(y['yaw_rate'], car.steady_angle(v, 0.005)['yaw_rate'], 1e-6)


# --------------------------------------------------------------------------------------------
# Known limitation: torque mode near the low-speed blend has no equilibrium
# --------------------------------------------------------------------------------------------
def test_small_torque_gives_a_finite_steady_angle_at_every_low_speed():
    """'Standstill and near-zero speed give finite, sensible results': a held driver torque of
    1 N m at constant speed, from standstill to 3 m/s. The linear model's aligning torque fades
    with the lateral force as v -> 0 (MS = FYF r, FYF = m ay lR / l: 5.21), so at the lowest
    speeds nothing but the steering lock (steering.max_wheel_angle) holds the wheel, as in a real
    car without the static kingpin torque of 5.40. The analytic level settles (20 s and 40 s
    agree within 1 %) within the lock; the simple level, whose rack damping makes the creep at
    1-2 m/s take minutes, stays within the lock (+ torsion-bar wind-up) and moves towards the
    analytic level's angle. Nothing diverges."""
    def angles_at_20_and_40_s(p, v):
        sim = H.simulator(p, v, mode=M.MODE_TORQUE, steering_wheel_torque=1.0)
        sim.advance(20000)
        a20 = sim.output('steering_wheel_angle')
        sim.advance(20000)
        assert not int(sim.output('status')) & M.STATUS_DIVERGED, (p.steering.model, v)
        return a20, sim.output('steering_wheel_angle')

    lock = BASE.steering.max_wheel_angle
    analytic = BASE.replace(**{'steering.model': 'analytic'})
    simple = BASE.replace(**{'steering.model': 'simple'})
    for v in (0.0, 0.5, 0.9, 1.0, 1.1, 1.5, 2.0, 3.0):
        a20, target = angles_at_20_and_40_s(analytic, v)
        assert abs(target - a20) <= 0.01 * abs(target), (v, a20, target)
        assert abs(target) <= lock, (v, target)
        s20, s40 = angles_at_20_and_40_s(simple, v)
        # wind-up: 1 N m over the torsion bar, 1/CT = 0.013 rad; 0.1 rad is far above it
        assert abs(s40) <= lock + 0.1, (v, s40)
        assert abs(s40 - target) <= abs(s20 - target) + 1e-3, (v, s20, s40, target)


# --------------------------------------------------------------------------------------------
# Rate outputs are the time derivatives of the angle outputs
# --------------------------------------------------------------------------------------------
RATE_PAIRS = [('steering_wheel_angle', 'steering_wheel_rate'),
              ('road_wheel_angle', 'road_wheel_rate'), ('yaw', 'yaw_rate'),
              ('yaw_rate', 'yaw_acceleration'), ('speed', 'longitudinal_acceleration')]


@pytest.mark.parametrize('level', ['analytic', 'simple', 'complex'])
@pytest.mark.parametrize('sigma', [0.0, 0.3])
@pytest.mark.parametrize('mode', [M.MODE_ANGLE, M.MODE_TORQUE], ids=['angle', 'torque'])
@pytest.mark.parametrize('v0, v_cmd', [(22.2, 22.2), (10.0, 20.0), (1.5, 1.5)])
def test_rate_outputs_are_derivatives_of_the_angle_outputs(level, sigma, mode, v0, v_cmd):
    """After a step of the steering input (then held), each rate output equals the central
    difference (y[k+1] - y[k-1]) / 2h of its angle output. The difference quotient's own error
    is (h w)^2 / 6 for a mode of frequency w: the fastest, the steering modes at ~50 rad/s, give
    4e-4, so 2e-3 of the signal's peak is the tolerance (a missing or wrong rate is O(1))."""
    p = BASE.replace(**{'steering.model': level, 'tyres.relaxation_length': sigma})
    n = 2000
    U = np.tile(M.inputs(mode, 0.05, 2.0, v_cmd), (n, 1))
    Y = H.run_outputs(p, M.initial_state(p, v0), U)
    for angle, rate in RATE_PAIRS:
        ia, ir = M.OUTPUT_NAMES.index(angle), M.OUTPUT_NAMES.index(rate)
        fd = (Y[2:, ia] - Y[:-2, ia]) / 2e-3
        r = Y[1:-1, ir]
        fd, r = fd[100:], r[100:]                  # skip the step's first 0.1 s
        peak = max(np.abs(r).max(), np.abs(fd).max())
        assert np.abs(fd - r).max() <= 2e-3 * peak + 1e-12, (rate, np.abs(fd - r).max(), peak)


# --------------------------------------------------------------------------------------------
# Switching the input mode at a steady state with the value that holds it changes nothing
# --------------------------------------------------------------------------------------------
SWITCH_OUTPUTS = ('yaw_rate', 'sideslip_angle', 'lateral_acceleration', 'steering_wheel_angle',
                  'steering_wheel_torque', 'road_wheel_angle', 'lateral_force_front',
                  'lateral_force_rear', 'aligning_torque')


@pytest.mark.parametrize('level', ['analytic', 'simple', 'complex'])
@pytest.mark.parametrize('sigma', [0.0, 0.3])
@pytest.mark.parametrize('first', ['angle', 'torque'])
def test_mode_switch_at_a_steady_state_is_seamless(level, sigma, first):
    """Steady cornering in one mode, then the other mode with the value that holds the same
    state (the current steering-wheel angle, or the current steering-wheel torque): the state
    is an equilibrium of both, so the outputs must not move (1e-6 of their value) one step and
    one second after the switch."""
    p = BASE.replace(**{'steering.model': level, 'tyres.relaxation_length': sigma})
    v = 80 * H.KMH
    if first == 'angle':
        sim = H.simulator(p, v, mode=M.MODE_ANGLE, steering_wheel_angle=0.05)
    else:
        sim = H.simulator(p, v, mode=M.MODE_TORQUE, steering_wheel_torque=2.0)
    sim.advance(10000)
    before = H.outputs_dict(sim.outputs())
    if first == 'angle':
        sim.set_inputs(mode=M.MODE_TORQUE, steering_wheel_torque=before['steering_wheel_torque'])
    else:
        sim.set_inputs(mode=M.MODE_ANGLE, steering_wheel_angle=before['steering_wheel_angle'])
    for steps in (1, 999):
        sim.advance(steps)
        after = H.outputs_dict(sim.outputs())
        for k in SWITCH_OUTPUTS:
            assert after[k] == pytest.approx(before[k], rel=1e-6, abs=1e-12), \
                (k, steps, before[k], after[k])
