"""Parameter sets whose fastest mode the 1 kHz RK4 cannot integrate are rejected up front."""
import pytest

from vehicle_sim import model as M
from vehicle_sim import params

BASE = params.load('config/complex.yaml')


@pytest.mark.parametrize('key, value', [('steering.rack_inertia', 0.3),
                                        ('vehicle.mass', 20.0)])
def test_too_fast_a_mode_is_rejected_naming_the_key(key, value):
    # rack: h (dR/JR) alone is 1e-3 * 1100 / 0.3 = 3.7 > 2.78, RK4's real-axis limit;
    # vehicle: h (CaF + CaR) / (m v_kin/2) = 1e-3 * 440000 / (20 * 1) = 22
    with pytest.raises(params.ParameterError) as err:
        BASE.replace(**{key: value})
    message = str(err.value)
    assert f"'{key}'" in message and 'physics_rate_hz' in message and '\n' not in message


def test_a_faster_physics_rate_admits_the_same_parameters():
    # 4 kHz cuts h*|lambda| by four: 0.3 kg m^2 of rack inertia is then integrable
    BASE.replace(**{'steering.rack_inertia': 0.3, 'simulation.physics_rate_hz': 4000.0})


@pytest.mark.parametrize('key, value', [('steering.rack_inertia', 1.0),
                                        ('steering.wheel_inertia', 0.001)])
def test_accepted_light_steering_runs_without_diverging(key, value):
    p = BASE.replace(**{key: value})
    for mode, value in ((M.MODE_ANGLE, 0.5), (M.MODE_TORQUE, 0.0), (M.MODE_TORQUE, 20.0)):
        sim = M.Simulator(p)
        sim.set_inputs(steering_wheel_angle=0.5, speed=sim.x[M.X_SPEED])
        sim.advance(2000)
        sim.set_inputs(mode=mode, steering_wheel_angle=value, steering_wheel_torque=value)
        sim.advance(3000)
        assert not int(sim.output('status')) & M.STATUS_DIVERGED
