"""EPS motor input, external assist, motor limits, hands-on driver.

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


# ------------------------------------------------------------------------------ steer-by-wire

def _sbw(**flat):
    return H.load('complex.yaml', **{'steering.model': 'simple',
                                     'steering.system': 'steer_by_wire', **flat})


def _rack_step(p, A=0.05, k0=10, n_steps=400):
    """Rack angle d* and actuator force at boundaries 0..n_steps for a road-wheel angle command
    step A at boundary k0, the car at standstill (v = 0: no tyre force, MS = 0)."""
    sim = M.Simulator(p)
    rack, force = [], []
    for k in range(n_steps + 1):
        if k == k0:
            sim.set_inputs(road_wheel_angle=A)
        rack.append(sim.x[M.X_RACK_ANGLE])
        force.append(sim.outputs()[M.Y_RACK_ACTUATOR_FORCE])
        sim.advance(1)
    return np.arange(n_steps + 1), np.array(rack), np.array(force)


def test_steer_by_wire_rack_follows_a_step_with_the_actuator_dynamics():
    """Standstill (MS = 0), simple level, no saturation: the position loop with feedforward
    (steer_by_wire.py) makes JR d*'' = JR (w^2 (d_ref - d*) - 2 zeta w d*'), so with zeta = 1
    the response to a reference step A at t0 is critically damped:
        d*(t) = A (1 - (1 + w (t - t0)) exp(-w (t - t0))),  t0 = t_{k0 + n}
    (the reference follows the command after the dead time of n steps, held over a step as the
    motor torque is). RK4 at w h = 0.031 is exact to ~1e-9 A; tolerance 1e-7 A."""
    f, n, A, k0, h = 5.0, 3, 0.05, 10, 1e-3
    p = _sbw(**{'simulation.initial_speed': 0.0, 'steering.rack_actuator_bandwidth': f,
                'steering.rack_actuator_dead_time_steps': float(n)})
    k, rack, _ = _rack_step(p, A, k0)
    w = 2.0 * math.pi * f
    tau = np.maximum(k - k0 - n, 0) * h
    expected = A * (1.0 - (1.0 + w * tau) * np.exp(-w * tau))
    assert np.abs(rack - expected).max() < 1e-7 * A
    assert rack[k0 + n] == 0.0 and rack[k0 + n + 1] > 0.0


def test_steer_by_wire_rack_force_limit_and_rate_limit():
    """Force limit F_max = 1000 N at the rack (c_R F_max = 120 N m about the steering axes):
    the first demand JR w^2 A = 16 (2 pi 10)^2 0.05 = 3158 N m saturates, and while saturated
    JR d*'' = c_R F_max - dR d*' (MS = 0, standstill), so
        d*(t) = (F/dR) (t - (JR/dR) (1 - exp(-dR t / JR))),  F = c_R F_max;
    the published actuator force is F_max. Tolerance 1e-6 of the travel: RK4's truncation error
    for the rack's own mode dR/JR = 69 1/s, (69 h)^4 / 120 = 2e-7 per unit. Rate limit R on the
    reference: d_ref = R h (k - k0)."""
    p = _sbw(**{'simulation.initial_speed': 0.0, 'steering.rack_actuator_max_force': 1000.0})
    k, rack, force = _rack_step(p, 0.05, 10, 60)
    s = p.steering
    F, JR, dR, h = 1000.0 * s.rack_travel_ratio, s.rack_inertia, s.rack_damping, 1e-3
    t = np.maximum(k - 10, 0) * h
    expected = F / dR * (t - JR / dR * (1.0 - np.exp(-dR * t / JR)))
    early = slice(0, 31)                                 # 20 ms of saturation
    assert np.abs(rack[early] - expected[early]).max() < 1e-6 * expected[30]
    assert force[11:31] == pytest.approx(1000.0, rel=1e-12)
    p = _sbw(**{'simulation.initial_speed': 0.0, 'steering.rack_actuator_max_rate': 0.5})
    sim = M.Simulator(p)
    sim.set_inputs(road_wheel_angle=0.05)
    refs = []
    for _ in range(120):
        sim.advance(1)
        refs.append(sim.outputs()[M.Y_RW_ANGLE_REF])
    assert refs[:100] == pytest.approx([0.5e-3 * (i + 1) for i in range(100)], rel=1e-12)
    assert refs[100:] == [0.05] * 20


def test_steer_by_wire_steady_yaw_rate_is_that_of_rigid_steering():
    """80 km/h, road-wheel angle command d = 0.005 rad: in steady state the loop puts the road
    wheels exactly at d (its reference includes the axle compliance MS/CR), so the yaw rate is
    the closed form of the road-wheel angle with the tyres' own stiffnesses (rigid steering,
    CaF,eff = CaF): r = v d / (l (1 + K v^2)), K = m (CaR lR - CaF lF) / (CaF CaR l^2) (5.42,
    5.45 with iS = 1). Tolerance 1e-6: settled (last second constant to 1e-8)."""
    d = 0.005
    p = _sbw()
    m, lF, lR, CF, CR = 1700.0, 1.4, 1.4, 220000.0, 220000.0
    l = lF + lR
    K = m * (CR * lR - CF * lF) / (CF * CR * l * l)
    expected = V80 * d / (l * (1.0 + K * V80 ** 2))
    sim = M.Simulator(p)
    sim.set_inputs(road_wheel_angle=d, mode=M.MODE_TORQUE)
    sim.advance(4000)
    before = sim.output('yaw_rate')
    sim.advance(1000)
    assert sim.output('yaw_rate') == pytest.approx(before, rel=1e-8)
    assert sim.output('yaw_rate') == pytest.approx(expected, rel=1e-6)
    assert sim.output('road_wheel_angle') == pytest.approx(d, rel=1e-9)
    # the mechanical car with the same road-wheel angle would need CaF,eff < CaF: no effect
    # here, and the tie-rod force is published for the user's feedback law (MS / c_R > 0)
    assert sim.output('rack_force') > 0.0 and sim.output('torsion_bar_torque') == 0.0


def test_steer_by_wire_wheel_stays_where_the_feedback_torque_puts_it():
    """The steering wheel is decoupled: with a hands-on driver (k_d, target 0) and a feedback
    torque T_fb its steady angle is T_fb / k_d, whatever the road wheels do (the aligning
    torque reaches the driver only through T_fb): the wheel's trajectory is bit-identical for
    two road-wheel commands. Hands off with T_fb = 0 the wheel stays at 0 while cornering."""
    k_d, T_fb = 10.0, 0.5
    p = _sbw(**{'steering.driver_model': 'hands_on', 'steering.driver_arm_stiffness': k_d})
    wheels = []
    for d in (0.0, 0.005):
        sim = M.Simulator(p)
        sim.set_inputs(mode=M.MODE_TORQUE, road_wheel_angle=d, feedback_torque=T_fb)
        trace = []
        for _ in range(60):
            sim.advance(100)
            trace.append(sim.output('steering_wheel_angle'))
        wheels.append(trace)
        assert trace[-1] == pytest.approx(T_fb / k_d, rel=1e-9)
    assert wheels[0] == wheels[1]
    free = M.Simulator(_sbw())
    free.set_inputs(mode=M.MODE_TORQUE, road_wheel_angle=0.005)
    free.advance(3000)
    assert free.output('steering_wheel_angle') == 0.0 and free.output('yaw_rate') > 0.01


def test_session_accepts_steer_by_wire_commands_only_in_steer_by_wire():
    from vehicle_sim.session import Session
    s = Session(H.load('complex.yaml'))
    for name in ('road_wheel_angle_cmd', 'feedback_torque_cmd'):
        reason = s.submit(name, 0.01)
        assert reason and reason.startswith(name) and 'steer_by_wire' in reason
    s = Session(_sbw())
    assert s.submit('road_wheel_angle_cmd', 0.01) is None
    assert s.submit('feedback_torque_cmd', 1.0) is None
