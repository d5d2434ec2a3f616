"""The steering actuator behind a commanded tyre angle (vehicle_sim.interfaces.steering_actuator:
Autoware's steering_tire_angle, ackermann_msgs' steering_angle), offline through Session.

Expectations are the chapter's closed forms, derived here (conftest.steady_state for the
mechanical car; the rigid-steering form for steer-by-wire, as in test_steering_interfaces), not
the code under test. 10 m/s, 0.05 rad: a lateral acceleration of about 1.6 m/s^2, well inside
the linear range. 8 s of simulation time: the slowest mode at 10 m/s (wheel held or rack loop)
decays faster than at 80 km/h (-9.2 1/s there, conftest), so e^-70 of the step remains and the
model meets the closed forms to rounding; tolerance CLOSE_REL (1e-9).
"""
from __future__ import annotations

import math

import pytest

import helpers_model as H
from conftest import CLOSE_REL, steady_state
from vehicle_sim import model as M
from vehicle_sim.interfaces import steering_actuator as A
from vehicle_sim.session import Session

V, DELTA, SECONDS = 10.0, 0.05, 8.0


def _car(system: str):
    p = H.load('default.yaml', **{'simulation.initial_speed': V, 'command_timeout': 0.0})
    return p.replace(**{'steering.system': system}) if system != 'mechanical' else p


def _drive(p, tyre_angle=DELTA, speed=V):
    """Session after SECONDS of the commands drive_commands makes of (tyre_angle, speed)."""
    commands = A.drive_commands(p, tyre_angle, speed)
    s = Session(p)
    for name, value in commands:
        assert s.submit(name, value, at_step=0) is None
    s.run_to(round(SECONDS * p.simulation.physics_rate_hz))
    return commands, s.outputs


def test_the_actuator_follows_the_steering_system():
    """steer_by_wire: the rack loop's reference is the tyre angle; mechanical: the column angle
    is iS times it (5.19, iS = 16 in default.yaml: 0.05 rad -> 0.8 rad)."""
    sbw, mech = _car('steer_by_wire'), _car('mechanical')
    assert A.steering_command(sbw, DELTA) == ('road_wheel_angle_cmd', DELTA)
    assert A.steering_command(mech, DELTA) == ('steering_wheel_angle_cmd', 16.0 * DELTA)
    assert A.drive_commands(mech, -0.02, 7.5) == [('steering_wheel_angle_cmd', 16.0 * -0.02),
                                                  ('speed_cmd', 7.5)]


@pytest.mark.parametrize('system', ['steer_by_wire', 'mechanical'])
@pytest.mark.parametrize('angle, speed, refused', [
    (math.nan, V, 0), (math.inf, V, 0), (DELTA, -1.0, 1), (DELTA, math.nan, 1)])
def test_unusable_drive_commands_are_refused(system, angle, speed, refused):
    """A NaN or infinite angle, and a reverse (negative) or NaN speed, become commands the
    session refuses with its one-line reason (the node prefixes the message field)."""
    p = _car(system)
    commands = A.drive_commands(p, angle, speed)
    reasons = [Session(p).check_command(name, value) for name, value in commands]
    assert reasons[1 - refused] is None
    assert reasons[refused].startswith(commands[refused][0] + ': ')
    assert '\n' not in reasons[refused]


def test_steer_by_wire_puts_the_road_wheels_at_the_command():
    """Rigid steering in steady state (steer_by_wire.py): delta = delta_cmd and the yaw rate of
    5.45 with iS = 1 and the tyres' own stiffnesses, K = m (CaR lR - CaF lF)/(CaF CaR l^2)."""
    p = _car('steer_by_wire')
    _, y = _drive(p)
    m, lF, lR = p.vehicle.mass, p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
    CF, CR, l = p.tyres.cornering_stiffness_front, p.tyres.cornering_stiffness_rear, lF + lR
    K = m * (CR * lR - CF * lF) / (CF * CR * l * l)                          # 5.42
    assert y[M.Y_RW_ANGLE] == pytest.approx(DELTA, rel=CLOSE_REL)
    assert y[M.Y_YAW_RATE] == pytest.approx(V * DELTA / (l * (1.0 + K * V * V)), rel=CLOSE_REL)
    assert y[M.Y_SPEED] == V


def test_mechanical_column_angle_leaves_the_compliance_shortfall():
    """Angle controller on the column, dH = iS delta_cmd: the yaw rate of the held steering-
    wheel angle (5.45 with CaF,eff, conftest.steady_state), and road wheels short of the
    command by the compliance under the aligning torque, delta = dH/iS - r FYF / CS with
    FYF = m v r_z lR / l (5.12, 5.13), CS from 5.27."""
    p = _car('mechanical')
    commands, y = _drive(p)
    dH = commands[0][1]
    yaw_rate, _, _, _ = steady_state(p, V, sw_angle=dH)
    assert y[M.Y_YAW_RATE] == pytest.approx(yaw_rate, rel=CLOSE_REL)
    s, v = p.steering, p.vehicle
    l = v.cg_to_front_axle + v.cg_to_rear_axle
    CS = 1.0 / (1.0 / s.axle_stiffness + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2
                                                * s.assist_ratio))             # 5.27
    FYF = v.mass * V * yaw_rate * v.cg_to_rear_axle / l
    delta = dH / s.ratio - (s.caster_trail + s.pneumatic_trail) * FYF / CS   # 5.21, 5.24
    assert y[M.Y_RW_ANGLE] == pytest.approx(delta, rel=CLOSE_REL)
    assert y[M.Y_RW_ANGLE] < 0.99 * DELTA          # a shortfall a controller has to take up
