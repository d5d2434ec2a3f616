"""Parameter sets whose fastest mode the 1 kHz RK4 cannot integrate are rejected up front;
the ones accepted are integrated correctly: RK4's transient against scipy's Radau (rtol 1e-10)
on the model's own derivatives, a second integrator of the same equations."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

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


def _switch_against_radau(p, mode, value, rate_khz=1):
    """Steer 0.5 rad for 2 s, switch to `mode` with `value`, run 0.3 s: RK4's yaw rate at the
    end and the same interval integrated by Radau from the state at the switch."""
    sim = M.Simulator(p)
    sim.set_inputs(steering_wheel_angle=0.5, speed=sim.x[M.X_SPEED])
    sim.advance(2000 * rate_khz)
    sim.set_inputs(mode=mode, steering_wheel_angle=value, steering_wheel_torque=value)
    x0, u, P = sim.x.copy(), sim.u.copy(), sim.P
    sim.advance(300 * rate_khz)

    def f(t, x):
        out = np.zeros(M.NX)
        M.derivatives(np.ascontiguousarray(x), u, P, out)
        return out
    exact = solve_ivp(f, (0.0, 0.3), x0, method='Radau', rtol=1e-10, atol=1e-12).y[:, -1]
    return sim, exact[M.X_YAW_RATE]


# RK4 at h |lambda| ~ 2.5 (the accepted parameter sets' fastest modes) is stable but not
# exact there: against Radau it misses the yaw rate 0.3 s after a switch by up to 2.7e-4
# relative (measured: the 1 g m^2 wheel released), the other cases by 1e-14 to 3e-6. 1e-3
# leaves room for that, and a wrong RK4 weight (3 % off) misses by ~1e-2.
RK4_TRANSIENT = 1e-3


def test_a_faster_physics_rate_admits_the_same_parameters():
    # 4 kHz cuts h*|lambda| by four: 0.3 kg m^2 of rack inertia is then integrable
    p = BASE.replace(**{'steering.rack_inertia': 0.3, 'simulation.physics_rate_hz': 4000.0})
    assert (p.steering.rack_inertia, p.simulation.physics_rate_hz) == (0.3, 4000.0)
    sim, exact = _switch_against_radau(p, M.MODE_TORQUE, 0.0, rate_khz=4)
    assert sim.output('yaw_rate') == pytest.approx(exact, rel=RK4_TRANSIENT)


@pytest.mark.slow
@pytest.mark.parametrize('key, value', [('steering.rack_inertia', 1.0),
                                        ('steering.wheel_inertia', 0.001)])
def test_accepted_light_steering_runs_without_diverging(key, value):
    p = BASE.replace(**{key: value})
    for mode, value in ((M.MODE_ANGLE, 0.5), (M.MODE_TORQUE, 0.0), (M.MODE_TORQUE, 20.0)):
        sim, exact = _switch_against_radau(p, mode, value)
        assert not int(sim.output('status')) & M.STATUS_DIVERGED
        assert sim.output('yaw_rate') == pytest.approx(exact, rel=RK4_TRANSIENT), (mode, value)
