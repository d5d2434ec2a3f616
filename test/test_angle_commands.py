"""Steering-wheel angle commands sent at controller rate. Expectations from the
command stream itself: a 1 rad/s ramp sent at 100 Hz has the wheel moving at 1 rad/s at every
physics step when angle_command_interpolation is on (one command period late), with a torque
free of steps (second difference ~0, against several N m when each command is applied at its
boundary); steering.max_wheel_rate caps the wheel's rate and a jump takes |jump| / rate; a run
recorded with interpolation re-simulates bit for bit."""
from __future__ import annotations

import math
import pathlib
import sys

import numpy as np
import pytest

from conftest import CONFIG, ROOT
from vehicle_sim import model, params
from vehicle_sim.bags import check as bag_check
from vehicle_sim.bags.reader import BagReader
from vehicle_sim.ros.maneuver import main
from vehicle_sim.session import Session

sys.path.insert(0, str(ROOT / 'tools'))
import plot_angle_ramp as R  # noqa: E402

P = params.load(str(CONFIG / 'default.yaml'))


def test_interpolated_ramp_has_steady_rate_and_smooth_torque():
    Y = R.ramp_run(angle_command_interpolation=True)
    steady = Y[R.START + 2 * R.COMMAND_STEPS:]
    np.testing.assert_allclose(steady[:, model.Y_SW_RATE], R.RAMP_RATE, rtol=1e-9)
    # the smooth transient of the ramp start curves the torque by < 1e-3 N m per step^2
    assert np.abs(np.diff(steady[:, model.Y_SW_TORQUE], 2)).max() < 1e-2
    # one command period late: the wheel reaches command c_i when c_{i+1} arrives
    k = R.START + 50 * R.COMMAND_STEPS
    assert Y[k, model.Y_SW_ANGLE] == pytest.approx(R.RAMP_RATE * (k - R.START - 10) * 1e-3,
                                                   abs=1e-12)
    held = R.ramp_run()[R.START + 2 * R.COMMAND_STEPS:]
    assert np.abs(np.diff(held[:, model.Y_SW_TORQUE], 2)).max() > 1.0      # the artefact
    assert held[:, model.Y_SW_RATE].min() == 0.0


def test_max_wheel_rate_limits_a_jump():
    limit = 10.0
    s = Session(P.replace(**{'steering.max_wheel_rate': limit}))
    free = Session(P)
    jump = math.radians(30)
    for sess in (s, free):
        sess.submit('steering_wheel_angle_cmd', jump, at_step=100)
    rates, torques, free_torques, angles = [], [], [], []
    y, yf = np.empty(model.NY), np.empty(model.NY)
    for k in range(100, 300):
        s.run_to(k)
        free.run_to(k)
        model.outputs(s.sim.x, s.sim.u, s.sim.P, y)
        model.outputs(free.sim.x, free.sim.u, free.sim.P, yf)
        rates.append(y[model.Y_SW_RATE])
        angles.append(y[model.Y_SW_ANGLE])
        torques.append(abs(y[model.Y_SW_TORQUE]))
        free_torques.append(abs(yf[model.Y_SW_TORQUE]))
    assert max(rates) <= limit * (1 + 1e-12)
    steps = math.ceil(jump / (limit * 1e-3))              # 53 steps of 1 ms
    assert angles[steps] == jump and angles[steps - 1] < jump
    assert max(torques) < 0.5 * max(free_torques)


def test_interpolated_run_rechecks_bit_for_bit(tmp_path, capsys):
    extra = tmp_path / 'interp.yaml'
    extra.write_text('/**:\n  ros__parameters:\n    angle_command_interpolation: true\n')
    bag = tmp_path / 'ramp'
    assert main(['vehicle_sim_maneuver', 'ramp_steer', '--speed-kmh', '80', '--rate-deg-s', '20',
                 '--duration', '3', '--offline', '--params', str(CONFIG / 'default.yaml'),
                 '--params', str(extra), '-o', str(bag)]) == 0
    capsys.readouterr()
    with BagReader(str(bag)) as b:
        result = bag_check.check(b)
        rate = b.tables(['/steering/joint_states'])['/steering/joint_states']
    assert result.ok and all(sig.max_error == 0 for sig in result.signals)
    v = rate.columns['velocity[0]'] if 'velocity[0]' in rate.columns else None
    if v is not None:
        assert np.allclose(v[-100:], math.radians(20), rtol=1e-9)
