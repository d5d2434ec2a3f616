"""Free control (the chapter's Fig. 5.17).

* Released after steady cornering at 4 m/s^2 (80 km/h), the wheel returns toward the centre; the
  simple model's oscillation decays more slowly than the complex model's, whose friction stops it.
* No config in config/ is unstable in free control below 200 km/h: every eigenvalue of the
  linearised simple-level model (torque mode, driver torque 0) has a negative real part at
  20..200 km/h.
"""
import math
import os
import sys
from functools import lru_cache

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helpers_model as H  # noqa: E402

from vehicle_sim import model as M  # noqa: E402

V = 80 * H.KMH
AY = 4.0
HOLD_TIME = 5.0
RELEASE_TIME = 5.0


# --------------------------------------------------------------------------------------------
# Stability in free control, every config, 20..200 km/h
# --------------------------------------------------------------------------------------------
def free_control_eigenvalues(p, v):
    """Eigenvalues of the model linearised (central differences of model.derivatives) about
    straight running at speed v, simple level, torque mode with zero driver torque. The states
    are the six lateral ones (beta, psi', dH, dH', d*, d*'); positions and yaw angle do not feed
    back, the speed is constant (command = speed)."""
    p = p.replace(**{'steering.model': 'simple'})
    x0 = M.initial_state(p, v)
    u = M.inputs(mode=M.MODE_TORQUE, steering_wheel_torque=0.0, speed=v)
    return np.linalg.eigvals(H.jacobian(M.pack(p), x0, u, H.LATERAL_STATES))


@pytest.mark.parametrize('path', H.CONFIG_FILES, ids=lambda f: f.name)
def test_no_config_is_unstable_in_free_control_below_200_kmh(path):
    """The simple level is the one to linearise: the analytic level has no steering dynamics
    (its free control fixes FYF = 0), and the complex level's friction element, linearised at
    rest, is a stiff spring to ground (sticking), which says nothing about the released wheel.
    The config's own steering parameters (assist ratio, inertias, damping) are kept."""
    from vehicle_sim import params
    p = params.load(str(path))
    if p.tyres.model != 'linear':
        # nonlinear tyres (config/limit_handling.yaml) scaled to match_linear: at
        # small slip the car is its linear configuration, whose lateral states are these
        p = p.replace(**{'tyres.model': 'linear'})
    worst = []
    for kmh in range(20, 201, 10):
        lam = free_control_eigenvalues(p, kmh * H.KMH)
        assert len(lam) == 6
        k = int(np.argmax(lam.real))
        worst.append((float(lam[k].real), kmh, complex(lam[k])))
        assert np.all(lam.real < 0.0), \
            f'{path.name}: unstable in free control at {kmh} km/h, eigenvalue {lam[k]:.4g}'
    # report the margin (pytest -s): the least damped mode is the yaw-steer mode at 200 km/h
    print(f'{path.name}: least stable eigenvalue {max(worst)[2]:.4g} at {max(worst)[1]} km/h')


def test_free_control_eigenvalues_are_exact_linearisation():
    """Central differences are exact for the linear simple level: a 1e-7 and a 1e-3 step agree."""
    p = H.load('default.yaml')
    x0 = M.initial_state(p, V)
    u = M.inputs(mode=M.MODE_TORQUE, steering_wheel_torque=0.0, speed=V)
    J1 = H.jacobian(M.pack(p), x0, u, H.LATERAL_STATES, eps=1e-7)
    J2 = H.jacobian(M.pack(p), x0, u, H.LATERAL_STATES, eps=1e-3)
    np.testing.assert_allclose(J1, J2, rtol=1e-7, atol=1e-9 * np.abs(J2).max())


# --------------------------------------------------------------------------------------------
# Release after steady cornering at 4 m/s^2 (Fig. 5.17)
# --------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def release(name):
    """Hold the closed-form steady-state angle for 4 m/s^2 at 80 km/h (5.30 with R = v^2/ay) for
    5 s, then let go (torque mode, 0 N m) for 5 s. Returns (dH0, ay0, outputs after release)."""
    p = H.load(name)
    car = H.Car.of(p)
    dH = car.steady_radius(V * V / AY, AY)['steering_wheel_angle']
    sim = H.simulator(p, V, mode=M.MODE_ANGLE, steering_wheel_angle=dH)
    sim.advance(int(round(HOLD_TIME / sim.h)))
    y0 = sim.outputs()
    n = int(round(RELEASE_TIME / sim.h))
    U = np.tile(M.inputs(mode=M.MODE_TORQUE, steering_wheel_torque=0.0, speed=V), (n, 1))
    Y = H.run_outputs(sim.P, sim.x, U, sim.h)
    return dH, float(y0[M.Y_LAT_ACC]), Y


def settle_time(Y, h, band):
    """Last time |dH - dH_final| exceeds band (s after the release)."""
    d = Y[:, M.Y_SW_ANGLE]
    out = np.nonzero(np.abs(d - d[-1]) > band)[0]
    return (out[-1] + 1) * h if len(out) else 0.0


@pytest.mark.parametrize('name', ['default.yaml', 'complex.yaml', 'power_assist.yaml'])
def test_released_wheel_returns_toward_centre(name):
    dH0, ay0, Y = release(name)
    # steady cornering at 4 m/s^2 before the release (friction shifts it by < 2 %)
    assert ay0 == pytest.approx(AY, rel=0.02)
    d = Y[:, M.Y_SW_ANGLE]
    assert np.all(np.isfinite(Y))
    assert Y[-1, M.Y_STATUS] in (0, M.STATUS_BEYOND_LINEAR_RANGE)
    # the wheel turns back: it never goes further out than where it was held, and ends at
    # less than a fifth of the held angle
    assert d.max() <= dH0 * (1 + 1e-9)
    assert abs(d[-1]) < 0.2 * dH0


def test_simple_model_returns_to_centre_as_fast_as_its_eigenvalues_say():
    """Without friction the free-control system is linear and stable (see above), so the wheel
    returns to the centre, no slower than its slowest eigenvalue sigma allows:
    |dH(t)| <= c exp(sigma t) dH0, with c = 10 as room for the modes' initial amplitudes."""
    p = H.load('default.yaml')
    sigma = float(np.max(free_control_eigenvalues(p, V).real))
    dH0, _, Y = release('default.yaml')
    t = (np.arange(Y.shape[0]) + 1) / p.simulation.physics_rate_hz
    envelope = 10.0 * np.exp(sigma * t) * dH0 + 1e-12
    assert np.all(np.abs(Y[:, M.Y_SW_ANGLE]) <= envelope)
    assert abs(Y[-1, M.Y_SW_ANGLE]) < 1e-3 * dH0


@pytest.mark.parametrize('name', ['complex.yaml', 'power_assist.yaml'])
def test_friction_stops_the_wheel_where_it_balances_the_aligning_torque(name):
    """With friction the released wheel comes to rest off-centre. At rest in free control
    (MH = 0): wheel  0 = -MT - F_H, |F_H| <= Fc (column friction); rack  iS AS MT = MS + F_R,
    |F_R| <= Fr (5.22), so |MS| <= iS AS Fc + Fr, and with MS = r m ay lR / l (5.21 and the
    steady front force) the remaining lateral acceleration is bounded by
        |ay| <= (iS AS Fc + Fr) l / (r m lR)     (0.78 m/s^2 for complex.yaml, 0.90 with AS = 2)."""
    p = H.load(name)
    car, s = H.Car.of(p), p.steering
    dH0, _, Y = release(name)
    last = Y[-1000:]                                           # the last second
    assert np.all(np.abs(last[:, M.Y_SW_RATE]) < 1e-3)        # at rest
    assert np.ptp(last[:, M.Y_SW_ANGLE]) < 1e-5 * dH0
    bound = (car.iS * car.AS * s.column_friction + s.rack_friction) * car.l / (car.r * car.m
                                                                               * car.lR)
    ay_end = abs(last[-1, M.Y_LAT_ACC])
    assert 0.0 < ay_end <= bound * (1 + 1e-6), (ay_end, bound)


def test_simple_model_oscillation_decays_more_slowly_than_complex():
    """Fig. 5.17: 'The simple steering model without friction takes much longer to fade away.'

    Two measures, both after the release at 4 m/s^2, 80 km/h:
    * settle time into a band of 1 % of the held angle around the final angle (0.33 deg of the
      steering wheel): simple > 1.3 x complex;
    * the residual motion after 1 s (the oscillation's tail): simple > 10 x complex. The complex
      model's friction stops the wheel dead (Coulomb friction ends an oscillation in finite
      time), the frictionless simple model only decays exponentially."""
    dH0_s, _, Ys = release('default.yaml')
    dH0_c, _, Yc = release('complex.yaml')
    h = 1.0 / H.load('default.yaml').simulation.physics_rate_hz
    ts = settle_time(Ys, h, 0.01 * dH0_s)
    tc = settle_time(Yc, h, 0.01 * dH0_c)
    assert ts > 1.3 * tc, (ts, tc)
    tail = int(round(1.0 / h))
    res_s = np.max(np.abs(Ys[tail:, M.Y_SW_ANGLE] - Ys[-1, M.Y_SW_ANGLE]))
    res_c = np.max(np.abs(Yc[tail:, M.Y_SW_ANGLE] - Yc[-1, M.Y_SW_ANGLE]))
    assert res_s > 10 * res_c, (res_s, res_c)
    print(f'settle (1 %): simple {ts:.3f} s, complex {tc:.3f} s; residual after 1 s: simple '
          f'{math.degrees(res_s):.3f} deg, complex {math.degrees(res_c):.5f} deg')
