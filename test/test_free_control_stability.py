"""The free-control flutter speed (vehicle_sim.stability) raises no false alarm on any shipped car.

A stable car must never be flagged: the linearisation covers every state the configuration's
equations evolve (the tyre lags and the load-transfer lags of the nonlinear tyres too), a pure
integrator's zero eigenvalue does not count, and instability is decided against the Jacobian's
rounding noise (GROWTH_TOLERANCE of the largest |lambda|), not against a bare 0. Each decision is
checked independently by simulating the release: the steering wheel let go 0.02 rad off centre
(free control, driver torque 0) must die away below the flutter speed and grow above it.
"""
from __future__ import annotations

import numpy as np
import pytest

from vehicle_sim import model as M
from vehicle_sim import params, stability
from vehicle_sim.session import Session

from conftest import CONFIG

CONFIGS = sorted(CONFIG.glob('*.yaml'))
STEERED = [f for f in CONFIGS if params.load(str(f)).steering.model != 'analytic']
H_SAMPLE = 0.01           # s, sampling of the release


def release(p, v, seconds=20.0):
    """|steering-wheel angle| every H_SAMPLE of a free-control release at speed v."""
    sim = M.Simulator(p)
    sim.reset(v)
    sim.set_inputs(mode=M.MODE_TORQUE, steering_wheel_torque=0.0, speed=v)
    sim.x[M.X_SW_ANGLE] = 0.02
    n = int(round(H_SAMPLE / sim.h))
    out = np.empty(int(round(seconds / H_SAMPLE)))
    for i in range(len(out)):
        sim.advance(n)
        out[i] = abs(sim.x[M.X_SW_ANGLE])
    return out


def envelope_ratio(a):
    """Peak of the last 2 s over the peak of 1..3 s (a window holds several periods of the
    yaw-steer mode, 1.3 Hz at 250 km/h): 17 s apart, so exp(17 sigma) for the slowest mode."""
    early = a[int(1.0 / H_SAMPLE):int(3.0 / H_SAMPLE)].max()
    late = a[-int(2.0 / H_SAMPLE):].max()
    return late / early


def test_states_left_out_of_the_linearisation_neither_move_nor_matter():
    """The full Jacobian over every RK4 state: each state outside dynamic_states has a zero row
    (the equations do not move it) or is a pure integrator, and no row of dynamic_states reads
    it (a zero column there). So the block's eigenvalues are those of the whole car minus the
    integrators' zeros."""
    everything = list(range(M.NX_RK))
    for f in STEERED:
        p = params.load(str(f)).replace(**{'steering.model': 'simple'})
        for tweak in ({}, {'tyres.relaxation_length': 0.5}):
            q = p.replace(**tweak) if p.tyres.model == 'linear' else p
            P = M.pack(q)
            v = 30.0
            x0 = M.initial_state(q, v)
            u = M.inputs(mode=M.MODE_TORQUE, speed=v)
            J = stability.jacobian(P, x0, u, everything)
            keep = stability.dynamic_states(P)
            for i in everything:
                if i in keep:
                    assert np.any(J[i] != 0.0), (f.name, tweak, i)   # it does move
                    continue
                assert not np.any(J[list(keep), i]), (f.name, tweak, i)
                if i not in stability.PURE_INTEGRATORS:
                    assert not np.any(J[i]), (f.name, tweak, i)


def test_limit_handling_car_is_not_flagged_at_low_speed():
    """The reported case: Magic Formula tyres, torque mode, 7.2 km/h and up were flagged (a zero
    mode's +4e-14 against a strict > 0). Its flutter speed is now above 200 km/h."""
    p = params.load(str(CONFIG / 'limit_handling.yaml'))
    v = stability.free_control_unstable_speed(p)
    assert v is not None and v * 3.6 > 200.0
    P = M.pack(p.replace(**{'steering.model': 'simple'}))
    x = M.initial_state(p, 10.0)
    for s in (2.0, 2.5, 5.0, 20.0, 50.0):
        assert not stability.free_control_unstable(P, x, s), s


def test_session_in_torque_mode_with_magic_formula_tyres_raises_no_flutter_status():
    p = params.load(str(CONFIG / 'limit_handling.yaml')).replace(
        **{'simulation.initial_speed': 10.0})
    statuses = []
    s = Session(p, on_frame=lambda k, t, y, u: statuses.append(int(y[M.Y_STATUS])))
    s.submit('speed_cmd', 10.0)
    s.submit('steering_wheel_torque_cmd', 0.0)
    s.run_to(2000)
    assert s.u[M.U_MODE] == M.MODE_TORQUE and len(statuses) > 100
    assert not any(st & M.STATUS_FREE_CONTROL_UNSTABLE for st in statuses)


def test_tolerance_ignores_round_off_and_catches_real_growth():
    lam = np.array([-50.0 + 0j, -1.0 + 8j, -1.0 - 8j, 4e-14 + 0j])   # a zero mode's round-off
    assert not stability.is_unstable(lam)
    assert stability.is_unstable(np.array([-50.0, 1e-6 + 8j, 1e-6 - 8j]))   # slow real growth


@pytest.mark.parametrize('path', STEERED, ids=lambda f: f.name)
def test_eigenvalue_decision_agrees_with_a_simulated_release(path):
    """For every shipped car with steering dynamics, at low, middle and high speed and 3 % either
    side of the flutter speed found: the simple-level release (the level linearised) decays where
    the speed is below it (the last peak under half the early one; measured ratios 0.3 at 2.5
    m/s and at 0.97 v_flutter, the slowest cases) and grows above it (measured ratio about 3).
    The car's own level (complex: friction) never grows at a speed it is not flagged at."""
    p = params.load(str(path))
    v_flutter = stability.free_control_unstable_speed(p)
    assert v_flutter is not None
    simple = p.replace(**{'steering.model': 'simple'})
    P, x = M.pack(simple), M.initial_state(simple, 10.0)
    for v in (2.5, 5.0, 10.0, 30.0, 60.0, 0.97 * v_flutter, 1.03 * v_flutter):
        flagged = stability.free_control_unstable(P, x, v)
        assert flagged is (v > v_flutter), (v, v_flutter)
        ratio = envelope_ratio(release(simple, v))
        if flagged:
            assert ratio > 2.0, (v, ratio)
        else:
            assert ratio < 0.5, (v, ratio)
            if p.steering.model != 'simple':
                # friction stops the wheel off centre: held in the pre-sliding range it creeps
                # by ~4e-12 of its angle over the 17 s (measured), which is no growth
                assert envelope_ratio(release(p, v)) <= 1.0 + 1e-9, v


@pytest.mark.parametrize('name, kmh', [('default.yaml', 263.0), ('power_assist.yaml', 255.0)])
def test_table_5_2_flutter_speeds_are_still_found(name, kmh):
    """README 'Table 5.2': 263 km/h, 255 km/h with assist ratio 2 (the tyre-lag-free linear car;
    the hand-built matrix of test_maneuver_status checks the first independently)."""
    v = stability.free_control_unstable_speed(params.load(str(CONFIG / name)))
    assert v * 3.6 == pytest.approx(kmh, abs=0.5)
