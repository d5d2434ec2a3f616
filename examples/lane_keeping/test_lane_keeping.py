"""Integration tests of the lane-keeping controller against vehicle_sim, in lockstep.

Run with `pytest examples/lane_keeping` wherever vehicle_sim is installed: its pytest plugin
gives the `vehicle_sim_node` fixture (a simulator subprocess on a private ROS domain). The car
follows a circle of R = 100 m at 60 km/h; in steady state its lateral offset must equal the
controller's closed form (docs/testing.md, "Steady offset on a circle").
"""
from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
from rclpy.parameter import Parameter

from lane_keeping_controller import DEFAULTS, LaneKeepingController
from vehicle_sim import params
from vehicle_sim.testing import read_bag, steady_value, wait_for
from vehicle_sim.testing.plugin import default_params_file

RADIUS = 100.0                 # m, a left circle through the start point, centre (0, R)
POINTS = 6284                  # 0.1 m apart: the polyline lies < 13 um inside the circle
SPEED = 60.0 / 3.6             # m/s
DURATION = 40.0                # s of simulation time (the loop settles in ~5 s)
PERIODS = round(DURATION * 100)


def circle_csv(path: pathlib.Path) -> pathlib.Path:
    phi = np.linspace(0.0, 2.0 * math.pi, POINTS)
    np.savetxt(path, np.column_stack((RADIUS * np.sin(phi), RADIUS - RADIUS * np.cos(phi))),
               delimiter=',', header='x,y', comments='')
    return path


def steady_offset(p, v, radius, kappa, mode, k_offset, k_heading, k_curvature):
    """The steady lateral offset e_y (m) and heading error (rad) of the closed loop.

    In steady state the car runs on a circle concentric with the path, radius rho = R - e_y,
    so its course is the path heading and e_psi = -beta. The linear single-track model in
    steady cornering (5.12, 5.13, 5.21-5.28, 5.42) needs the command X / rho and has the
    sideslip B / rho with
        X = iS l (1 + K v^2)                    (angle mode, steering-wheel angle)
        X = r m v^2 lR / (l iS AS)              (torque mode, steering-wheel torque)
        B = lR - m v^2 lF / (l CR)
    and the law gives -k_y e_y + k_psi B / rho + k_kappa kappa. Equal, with rho = R - e_y:
        k_y e_y^2 - (k_y R + k_kappa kappa) e_y + (k_kappa kappa R - X + k_psi B) = 0,
    whose small root is the offset."""
    m, lF, lR = p.vehicle.mass, p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
    l, s = lF + lR, p.steering
    r = s.caster_trail + s.pneumatic_trail
    CS = 1.0 / (1.0 / s.axle_stiffness + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2
                                                * s.assist_ratio))           # 5.27
    CF = 1.0 / (1.0 / p.tyres.cornering_stiffness_front + r / CS)            # 5.28
    CR = p.tyres.cornering_stiffness_rear
    K = m * (CR * lR - CF * lF) / (CF * CR * l * l)                           # 5.42
    X = s.ratio * l * (1.0 + K * v * v) if mode == 'angle' else \
        r * m * v * v * lR / (l * s.ratio * s.assist_ratio)
    B = lR - m * v * v * lF / (l * CR)
    b = k_offset * radius + k_curvature * kappa
    c = k_curvature * kappa * radius - X + k_heading * B
    e_y = (b - math.sqrt(b * b - 4.0 * k_offset * c)) / (2.0 * k_offset)
    return e_y, -B / (radius - e_y)


def run_circle(vehicle_sim_node, tmp_path, mode, **gains):
    command = {'angle': 'steering_wheel_angle_cmd', 'torque': 'steering_wheel_torque_cmd'}[mode]
    sim = vehicle_sim_node(params_file=default_params_file(), overrides={
        'simulation.sync': 'lockstep', 'simulation.lockstep_topics': [command],
        'real_time_factor': 0.0, 'simulation.initial_speed': SPEED,
        'reference_path.file': str(circle_csv(tmp_path / 'circle.csv')),
        'reference_path.preview_distance': 5.0})
    ctl = LaneKeepingController(context=sim.ros.context, parameter_overrides=[
        Parameter('mode', value=mode), *[Parameter(k, value=float(v)) for k, v in gains.items()]])
    sim.ros.add(ctl)
    wait_for(lambda: ctl.answered >= PERIODS, 300.0, f'{PERIODS} control periods')
    assert sim.stop() == 0
    data = read_bag(sim.bag, ['/lateral_offset', '/heading_error', '/path_curvature'])
    t, e_y = data['/lateral_offset'][0], data['/lateral_offset'][1]['data']
    e_psi = data['/heading_error'][1]['data']
    kappa = float(data['/path_curvature'][1]['data'][-1])
    return t, e_y, e_psi, kappa, {**DEFAULTS[mode], **gains}


@pytest.mark.parametrize('mode, gains', [
    ('angle', {}),                                    # pure feedback: a large steady offset
    ('angle', {'k_curvature': 16.0 * 2.8}),           # + Ackermann feedforward iS l
    ('torque', {}),
])
def test_the_car_follows_a_circle_with_the_closed_form_steady_offset(vehicle_sim_node, tmp_path,
                                                                     mode, gains):
    t, e_y, e_psi, kappa, all_gains = run_circle(vehicle_sim_node, tmp_path, mode, **gains)
    assert t[-1] >= DURATION - 0.5
    assert abs(kappa * RADIUS - 1.0) < 1e-6          # the polyline's curvature (module doc)
    mean, spread = steady_value(t, e_y, window=5.0)
    assert spread < 1e-4, 'not steady'
    p = params.load(str(default_params_file()))
    expected, heading = steady_offset(p, SPEED, RADIUS, kappa, mode, **all_gains)
    # the polyline lies 0..13 um inside the circle; the loop has settled to << 1 um
    assert mean == pytest.approx(expected, abs=3e-5), (mean, expected)
    assert steady_value(t, e_psi, 5.0)[0] == pytest.approx(heading, abs=1e-6)


def test_an_unstable_controller_leaves_the_circle(vehicle_sim_node, tmp_path):
    t, e_y, _, _, _ = run_circle(vehicle_sim_node, tmp_path, 'angle', k_offset=-0.5)
    assert np.max(np.abs(e_y)) > 10.0
