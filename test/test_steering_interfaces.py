"""Issue 12 acceptance: EPS motor input, external assist, motor limits, hands-on driver.

Every expected value is derived here from the chapter's equations (numbers as in
shared/PHYSICS.md) and the parameter values; the model is touched through Session, Simulator
and model.outputs only. docs/steering_interfaces.md has the signal flow and conventions.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import helpers_model as H
from vehicle_sim import model as M
from vehicle_sim.params import ParameterError

V80 = 80.0 / 3.6


def _cornering_stiffness_eff(y, iS, lF, v):
    """CaF,eff measured from a steady state in angle mode: FYF = CaF,eff (dH/iS - beta - lF r/v)
    (5.4 and 5.8 with the kinematic steer angle dH/iS, which is how 5.28 enters 5.30)."""
    alpha = y[M.Y_SW_ANGLE] / iS - y[M.Y_SIDESLIP] - lF * y[M.Y_YAW_RATE] / v
    return y[M.Y_FY_FRONT] / alpha


def _session_steady_state(p, law=None, seconds=4.0, angle=0.03):
    """A Session at 1 kHz publishing, wheel held at `angle` (angle mode); law(y) -> motor torque
    command, answered every step (applied at the next boundary, as a lockstep controller's)."""
    from vehicle_sim.session import Session
    s = Session(p.replace(**{'publish_rate_hz': 1000.0, 'command_timeout': 0.0}))
    s.submit('steering_wheel_angle_cmd', angle, at_step=0)
    for _ in range(int(seconds * 1000)):
        s.run_steps(1)
        if law is not None:
            s.submit('eps_motor_torque_cmd', law(s.outputs))
    return s.outputs.copy()


def test_external_assist_with_the_user_law_reproduces_the_internal_assist():
    """assist_source external + motor torque = (AS-1) MT / i_M (column type: the motor adds
    i_M T_M = (AS-1) MT at the pinion, exactly the internal assist MA = (AS-1) MT of 5.22) gives
    the steady state of the internal assist AS = 2: CaF,eff = 138715 N/rad (Table 5.2) within
    0.5 %, and the same steering-wheel torque, yaw rate and road-wheel angle as the internal
    run. Steady states do not depend on the one-step loop delay; the tolerance 0.5 % is the
    issue's (the config's steering values give 138705, -0.008 %)."""
    p_int = H.load('power_assist.yaml', **{'steering.model': 'simple'})
    p_ext = p_int.replace(**{'steering.assist_source': 'external'})
    AS, i_M, iS = 2.0, p_ext.steering.eps_ratio, 16.0
    lF = 1.4
    y_int = _session_steady_state(p_int)
    y_ext = _session_steady_state(
        p_ext, law=lambda y: (AS - 1.0) * y[M.Y_TORSION_BAR_TORQUE] / i_M)
    for y in (y_int, y_ext):
        assert abs(_cornering_stiffness_eff(y, iS, lF, V80) / 138715.0 - 1.0) < 5e-3
    # the two runs' steady states agree far better than that (only the settling differs)
    for i in (M.Y_YAW_RATE, M.Y_SW_TORQUE, M.Y_RW_ANGLE, M.Y_TORSION_BAR_TORQUE):
        assert y_ext[i] == pytest.approx(y_int[i], rel=1e-6)
    # the motor carries the assist: i_M T_M = (AS - 1) MT; the internal one is off
    assert y_ext[M.Y_ASSIST_TORQUE] == 0.0
    assert i_M * y_ext[M.Y_MOTOR_TORQUE] == pytest.approx(y_int[M.Y_ASSIST_TORQUE], rel=1e-6)
    # without the user's law the external car has no assist: CaF,eff of AS = 1 (119438)
    y_none = _session_steady_state(p_ext)
    assert abs(_cornering_stiffness_eff(y_none, iS, lF, V80) / 119438.0 - 1.0) < 5e-3


def _motor_response(n_steps=200, **flat):
    """motor_torque output at boundaries 0..n_steps for a motor command step of 4 N m applied
    at boundary k0 = 10 (simple level, car at 80 km/h, wheel held at 0)."""
    p = H.load('complex.yaml', **{'steering.model': 'simple', **flat})
    sim = M.Simulator(p)
    out = []
    for k in range(n_steps + 1):
        if k == 10:
            sim.set_inputs(eps_motor_torque=4.0)
        out.append(sim.outputs()[M.Y_MOTOR_TORQUE])
        sim.advance(1)
    return np.arange(n_steps + 1), np.array(out)


def test_motor_lag_and_dead_time_against_the_closed_form():
    """First-order lag f_M = 20 Hz (tau = 1/(2 pi f_M)) after a dead time of n = 5 steps: the
    motor torque published at boundary k is the continuous response to a step at t_k0 delayed
    by n h, sampled at t_k: T(t_k) = A (1 - exp(-(k - k0 - n) h / tau)) for k >= k0 + n, 0
    before (vehicle_sim/steering/eps.py: the exact discretisation of the lag for a command held
    over the step). Rounding only: 1e-12 N m."""
    k, T = _motor_response(**{'steering.eps_bandwidth': 20.0,
                              'steering.eps_dead_time_steps': 5.0})
    A, k0, n, h, tau = 4.0, 10, 5, 1e-3, 1.0 / (2.0 * math.pi * 20.0)
    expected = np.where(k >= k0 + n, A * (1.0 - np.exp(-(k - k0 - n) * h / tau)), 0.0)
    assert np.abs(T - expected).max() < 1e-12
    assert T[k0 + n] == 0.0 and T[k0 + n + 1] > 0.0        # dead time exactly n steps


def test_motor_rate_limit_and_saturation_against_the_closed_form():
    """Rate limit R = 1000 N m/s, no lag, dead time 2 steps: a ramp T(t_k) = R h (k - k0 - n)
    up to the command; with eps_max_torque 3 N m the command 4 N m saturates at 3 N m."""
    k, T = _motor_response(**{'steering.eps_max_torque_rate': 1000.0,
                              'steering.eps_dead_time_steps': 2.0})
    A, k0, n, Rh = 4.0, 10, 2, 1000.0 * 1e-3
    expected = np.clip(Rh * (k - k0 - n), 0.0, A)
    assert np.abs(T - expected).max() < 1e-12
    k, T = _motor_response(**{'steering.eps_max_torque': 3.0})
    assert T[:11].max() == 0.0 and (T[11:] == 3.0).all()     # no lag, no delay: at once


def test_motor_torque_acts_in_angle_and_torque_mode_and_vanishes_unused():
    """A motor torque changes the rack balance in angle mode (the wheel held, a motor torque
    turns the road wheels: the torsion bar twists against it) and in free control (the wheel
    turns); with no command the motor states stay 0 and the outputs equal a run without it."""
    p = H.load('complex.yaml', **{'steering.model': 'simple'})
    base, eps = M.Simulator(p), M.Simulator(p)
    eps.set_inputs(eps_motor_torque=0.1)
    base.advance(2000)
    eps.advance(2000)
    assert eps.output('road_wheel_angle') > 1e-4 and eps.output('torsion_bar_torque') < 0.0
    assert base.output('motor_torque') == 0.0 and base.output('road_wheel_angle') == 0.0
    free = M.Simulator(p)
    free.set_inputs(mode=M.MODE_TORQUE, eps_motor_torque=0.1)
    free.advance(2000)
    assert free.output('steering_wheel_angle') > 1e-3        # the wheel follows the rack (left)


def test_hands_on_driver_against_an_overlay_torque_step():
    """A hands-on driver (k_d, d_d, J_d, target 0) holds straight at 80 km/h while a column EPS
    overlay torque T_M steps on. Steady state (simple level, AS = 1, rates 0):

        wheel:   MH = MT,  MH = k_d (0 - dH)             (driver torque, driver.py)
        rack:    AS MT + i_M T_M = MS / iS               (5.22 with the motor at the pinion)
        tyre:    MS = c_d d, c_d = r m lR v^2 / (l^2 (1 + K v^2))
                 (5.21; steady FYF = m v r lR / l and r = v d / (l (1 + K v^2)) from the road-wheel
                 angle d with the tyres' own CaF, CaR: K = 0 for this car)
        chain:   dH = MT / CT + iS d*,  d* = d + MS / CR  (5.23, 5.24)

    Eliminating d and MT with G = iS^2 (1/c_d + 1/CR) and the steering's stiffness at the wheel
    k_s = 1 / (1/CT + G AS) (the static MH/dH with no overlay):

        dH = T_w / (k_d + k_s),   T_w = i_M T_M G k_s

    i.e. the overlay torque referred to the steering wheel over (driver stiffness + steering
    stiffness). Tolerance 1e-5: the run settles (its last two seconds agree to 1e-7)."""
    k_d = 10.0
    p = H.load('complex.yaml', **{'steering.model': 'simple', 'steering.driver_model': 'hands_on',
                                  'steering.driver_arm_stiffness': k_d})
    s = p.steering
    m, lR, l, CT, CR, iS, i_M = 1700.0, 1.4, 2.8, s.torsion_bar_stiffness, s.axle_stiffness, \
        s.ratio, s.eps_ratio
    r = s.caster_trail + s.pneumatic_trail
    T_M = 0.1
    c_d = r * m * lR * V80 ** 2 / l ** 2
    G = iS ** 2 * (1.0 / c_d + 1.0 / CR)
    k_s = 1.0 / (1.0 / CT + G * 1.0)
    T_w = i_M * T_M * G * k_s
    expected = T_w / (k_d + k_s)
    sim = M.Simulator(p)
    sim.set_inputs(mode=M.MODE_TORQUE, steering_wheel_torque=0.0)
    sim.advance(500)
    assert abs(sim.output('steering_wheel_angle')) < 1e-12          # held straight
    sim.set_inputs(eps_motor_torque=T_M)
    sim.advance(6000)
    before = sim.output('steering_wheel_angle')
    sim.advance(2000)
    got = sim.output('steering_wheel_angle')
    assert abs(got - before) < 1e-7 * abs(got)
    assert got == pytest.approx(expected, rel=1e-5)
    # the driver feels it: MH = -k_d dH
    assert sim.output('steering_wheel_torque') == pytest.approx(-k_d * got, rel=1e-6)


def test_hands_off_is_the_torque_mode_of_before():
    """driver_model hands_off (default) leaves torque mode alone: MH is the command."""
    p = H.load('complex.yaml', **{'steering.model': 'simple'})
    sim = M.Simulator(p)
    sim.set_inputs(mode=M.MODE_TORQUE, steering_wheel_torque=1.0)
    sim.advance(100)
    assert sim.output('steering_wheel_torque') == 1.0


def test_joint_outputs_are_consistent():
    """The EPS controller's signals: twist = dH - iS d* = MT / CT (5.23), motor angle and rack
    travel proportional to d*, rack force = MS / c_R (5.24)."""
    p = H.load('complex.yaml', **{'steering.model': 'simple', 'steering.eps_type': 'rack',
                                  'steering.eps_ratio': 2500.0})
    sim = M.Simulator(p)
    sim.set_inputs(steering_wheel_angle=0.05)
    sim.advance(1500)
    y = sim.outputs()
    s = p.steering
    assert y[M.Y_TWIST] == pytest.approx(y[M.Y_TORSION_BAR_TORQUE] / s.torsion_bar_stiffness,
                                         rel=1e-12)
    rack = sim.x[M.X_RACK_ANGLE]
    assert y[M.Y_RACK_TRAVEL] == pytest.approx(s.rack_travel_ratio * rack, rel=1e-15)
    assert y[M.Y_MOTOR_ANGLE] == pytest.approx(2500.0 * s.rack_travel_ratio * rack, rel=1e-15)
    assert y[M.Y_RACK_FORCE] == pytest.approx(y[M.Y_ALIGNING_TORQUE] / s.rack_travel_ratio,
                                              rel=1e-15)
    assert y[M.Y_RACK_FORCE] > 0.0                      # left turn: positive (ISO 8855)


@pytest.mark.parametrize('key, value, words', [
    ('steering.assist_source', 'external', 'steering.model simple or complex'),
    ('steering.driver_model', 'hands_on', 'steering.model simple or complex'),
])
def test_analytic_level_refuses_the_steering_dynamics_options(key, value, words):
    with pytest.raises(ParameterError) as e:
        H.load('analytic.yaml', **{key: value})
    assert key in str(e.value) and words in str(e.value) and '\n' not in str(e.value)


@pytest.mark.parametrize('key, value', [
    ('steering.eps_dead_time_steps', 2.5), ('steering.eps_dead_time_steps', 17.0),
    ('steering.eps_type', 'belt'), ('steering.assist_source', 'user'),
    ('steering.eps_max_torque', 0.0), ('steering.driver_arm_stiffness', -1.0)])
def test_bad_eps_parameters_name_the_key(key, value):
    with pytest.raises(ParameterError) as e:
        H.load('complex.yaml', **{key: value})
    assert f"'{key}'" in str(e.value) and '\n' not in str(e.value)


def test_session_rejects_motor_torque_at_the_analytic_level():
    from vehicle_sim.session import Session
    s = Session(H.load('analytic.yaml'))
    reason = s.submit('eps_motor_torque_cmd', 1.0)
    assert reason and reason.startswith('eps_motor_torque_cmd:') and 'analytic' in reason
    assert s.submit('eps_motor_torque_cmd', float('nan')) is not None
