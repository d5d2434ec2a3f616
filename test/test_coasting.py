"""Coasting (model.U_COAST, the node's coast_cmd): with the throttle released there is no drive
force in 5.11, so the car only loses speed: by rolling resistance and drag straight ahead
(against a closed-form solution), and by the tyres' longitudinal force components in a turn
(against the steady-state closed forms of the linear car). The standard tests that release the
throttle (FMVSS 126 sine with dwell, ISO 3888-2) never speed the car up again, and their kept
bags replay bit for bit through the Session's coast_cmd. Expected values are derived here, not
read from the model."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import CONFIG
from vehicle_sim import model
from vehicle_sim.bags import check as bag_check
from vehicle_sim import params as vparams
from vehicle_sim.bags.reader import BagReader
from vehicle_sim.ros.messages import Codec
from vehicle_sim.ros.offline import record_inputs
from vehicle_sim.bags.writer import Recorder
from vehicle_sim.session import Session
from vehicle_sim.standard_tests import TESTS, drivers, fmvss126, iso3888

G = model.GRAVITY
DEFAULT = vparams.load(str(CONFIG / 'default.yaml'))
LIMIT = vparams.load(str(CONFIG / 'limit_handling.yaml'))


def coast_closed_form(p, v0: float, t):
    """v(t) of a straight coast: dv/dt = -(a + b v^2), a = f_R g, b = 1/2 rho c_w A / m:
    v = sqrt(a/b) tan(atan(v0 sqrt(b/a)) - sqrt(a b) t), until it stops."""
    a = p.vehicle.rolling_resistance * G
    b = 0.5 * p.vehicle.air_density * p.vehicle.drag_area / p.vehicle.mass
    phase = np.arctan(v0 * math.sqrt(b / a)) - math.sqrt(a * b) * np.asarray(t)
    return np.where(phase > 0.0, math.sqrt(a / b) * np.tan(np.maximum(phase, 0.0)), 0.0)


def run_inputs(p, U, speed):
    """model.run over the input rows U from straight running at `speed`: (t, outputs)."""
    x = model.initial_state(p, speed)
    Y = np.empty((len(U), model.NY))
    h = 1.0 / p.simulation.physics_rate_hz
    model.run(x, U, model.pack(p), h, len(U), Y, 1)
    return (np.arange(len(U)) + 1) * h, Y


@pytest.mark.parametrize('car', ['default', 'limit_handling'])
def test_a_straight_coast_follows_the_closed_form_down_to_standstill(car):
    """Wheel centred: no tyre force, so m dv/dt = -f_R m g - 1/2 rho c_w A v^2 exactly (linear
    and Magic Formula tyres alike). RK4 at h = 1 ms on this smooth equation, whose time scale
    1/sqrt(ab) is ~190 s, errs by ~(h sqrt(ab))^4 ~ 1e-18 relative; rounding over 60 000 steps
    stays near 1e-12, so 1e-9 relative is the model's equation, not luck. From 30 m/s the car
    stops at t = atan(v0 sqrt(b/a)) / sqrt(ab) and stays stopped (never below 0)."""
    p = DEFAULT if car == 'default' else LIMIT
    v0 = 30.0
    a = p.vehicle.rolling_resistance * G
    b = 0.5 * p.vehicle.air_density * p.vehicle.drag_area / p.vehicle.mass
    t_stop = math.atan(v0 * math.sqrt(b / a)) / math.sqrt(a * b)
    n = int((t_stop + 2.0) * p.simulation.physics_rate_hz)
    U = np.tile(model.inputs(speed=v0, coast=True), (n, 1))
    t, Y = run_inputs(p, U, v0)
    v = Y[:, model.Y_SPEED]
    moving = t < t_stop - 1.0
    np.testing.assert_allclose(v[moving], coast_closed_form(p, v0, t[moving]), rtol=1e-9)
    # the deceleration output is the equation's right-hand side
    np.testing.assert_allclose(Y[moving, model.Y_LON_ACC], -(a + b * v[moving] ** 2),
                               rtol=1e-9)
    assert np.all(v >= 0.0) and np.all(np.diff(v) <= 0.0)
    assert np.all(v[t > t_stop + 1e-3] == 0.0)
    assert v[t < t_stop - 1e-3].min() > 0.0
    assert np.all(Y[:, model.Y_YAW_RATE] == 0.0) and np.all(Y[:, model.Y_POS_Y] == 0.0)


def steady_cornering(p, v, sw_angle):
    """Steady cornering of the linear car at speed v, wheel held at sw_angle (analytic
    steering): (lateral acceleration, FYF, FYR) from 5.12/5.13 with dbeta/dt = d2psi/dt2 = 0,
    the yaw gain with 5.27, 5.28 and 5.42."""
    m, lF, lR = p.vehicle.mass, p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
    l = lF + lR
    s = p.steering
    CS = 1.0 / (1.0 / s.axle_stiffness + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2
                                                * s.assist_ratio))                # 5.27
    CFe = 1.0 / (1.0 / p.tyres.cornering_stiffness_front
                 + (s.caster_trail + s.pneumatic_trail) / CS)                    # 5.28
    CR = p.tyres.cornering_stiffness_rear
    K = m * (CR * lR - CFe * lF) / (CFe * CR * l * l)                             # 5.42
    ay = v * v * sw_angle / s.ratio / (l * (1.0 + K * v * v))
    return ay, m * ay * lR / l, m * ay * lF / l          # yaw moment balance, lateral balance


def test_a_steered_coast_loses_speed_by_the_cornering_resistance():
    """Wheel held at 0.74 rad (ay ~ 6 m/s^2 at 25 m/s), steady at 25 m/s, then the throttle is
    released. 5.1/5.2 projected on the velocity, small angles: the tyres' longitudinal
    components are -FYF delta + (FYF + FYR) beta, which with 5.8/5.9 and the steady yaw
    balance FYF lF = FYR lR is -(FYF alphaF + FYR alphaR) = -(FYF^2/CaF + FYR^2/CaR) (the tyre's
    own CaF: the steering compliance stores no energy). So, with FYF, FYR from the steady
    closed forms at the current speed,
        dv/dt = -(f_R g + b v^2) - (FYF^2/CaF + FYR^2/CaR) / m.
    Tolerance: the coast is quasi-steady, not steady: the speed falls by ~1.6 %/s while the
    yaw/sideslip modes (~0.1 s) follow it, so ay lags the steady value at the same speed by
    ~0.2 % and the tyre term (~ ay^2) by ~0.4 %; the 5.12 term m a_t beta (a_t beta ~ 0.01 ay)
    shifts the forces by <0.2 %. 1e-2 of the tyre term bounds both with margin; the run also
    shows the steered car decelerating faster than the straight one at the same speed."""
    p = DEFAULT.replace(**{'steering.model': 'analytic'})
    v0, sw = 25.0, 0.74
    rate = p.simulation.physics_rate_hz
    hold, coast = int(5 * rate), int(3 * rate)
    U = np.tile(model.inputs(steering_wheel_angle=sw, speed=v0), (hold + coast, 1))
    U[hold:, model.U_COAST] = 1.0
    t, Y = run_inputs(p, U, v0)
    v = Y[:, model.Y_SPEED]
    assert np.all(v[:hold] == v0)                        # the speed law held it
    ay0 = v0 * Y[hold - 1, model.Y_YAW_RATE]
    assert ay0 == pytest.approx(steady_cornering(p, v0, sw)[0], rel=1e-6)   # steady by then
    assert 5.0 < ay0 < 7.0
    a = p.vehicle.rolling_resistance * G
    b = 0.5 * p.vehicle.air_density * p.vehicle.drag_area / p.vehicle.mass
    CF, CR = p.tyres.cornering_stiffness_front, p.tyres.cornering_stiffness_rear
    h = 1.0 / rate
    for after in (1.0, 2.0, 2.9):
        k = hold + int(after * rate)
        dv = (v[k + 1] - v[k - 1]) / (2.0 * h)           # central difference, O(h^2) ~ 1e-9
        ay, FYF, FYR = steady_cornering(p, v[k], sw)
        tyres = (FYF ** 2 / CF + FYR ** 2 / CR) / p.vehicle.mass
        straight = a + b * v[k] ** 2
        assert tyres > 0.3 * straight                    # a term worth testing
        assert -dv - straight == pytest.approx(tyres, rel=1e-2), after
        assert -dv > straight


def test_a_magic_formula_coast_obeys_5_1_and_5_2_projected_on_the_velocity():
    """Nonlinear tyres, wheel at 2 rad (ay ~ 7 m/s^2), throttle released: the speed's rate (a
    central difference of the integrated state, O(h^2) ~ 1e-8 m/s^2) equals 5.1 and 5.2 with
    no drive force projected on the velocity, evaluated by hand from the published forces and
    angles: m dv/dt = (-f_R m g - FYF sin d) cos b + (FYF cos d + FYR) sin b - D. This checks
    the equation (the forces are the model's); 1e-6 relative covers the difference quotient
    and the forces' change within a step."""
    p = LIMIT
    m = p.vehicle.mass
    rate = p.simulation.physics_rate_hz
    n = int(3 * rate)
    U = np.tile(model.inputs(steering_wheel_angle=2.0, speed=25.0, coast=True), (n, 1))
    t, Y = run_inputs(p, U, 25.0)
    a = p.vehicle.rolling_resistance * G
    b = 0.5 * p.vehicle.air_density * p.vehicle.drag_area / m
    for k in (500, 1500, 2500):
        v, beta, d = Y[k, model.Y_SPEED], Y[k, model.Y_SIDESLIP], Y[k, model.Y_RW_ANGLE]
        FYF, FYR = Y[k, model.Y_FY_FRONT], Y[k, model.Y_FY_REAR]
        Fx = -a * m - FYF * math.sin(d)
        Fy = FYF * math.cos(d) + FYR
        expected = (Fx * math.cos(beta) + Fy * math.sin(beta)) / m - b * v * v
        dv = (Y[k + 1, model.Y_SPEED] - Y[k - 1, model.Y_SPEED]) * rate / 2.0
        assert dv == pytest.approx(expected, rel=1e-6)
        assert expected < -(a + b * v * v) * 1.5      # the tyres' share is not negligible


def test_coasting_sine_with_dwell_never_speeds_up():
    """FMVSS 126 on the limit-handling car (Magic Formula tyres): from the start of steer the
    throttle is released, so the speed never rises (before, the speed command fell at 0.5 m/s^2
    and drove a car that had scrubbed off more back up, to 17.3 m/s at 270 deg). At 270 deg the
    car now spins (no drive force: the scrub's deceleration moves load to the front axle, the
    rear lets go): it ends sliding backwards far below 80 km/h - 0.5 m/s^2 x 5.2 s. Once it
    spins (|beta| > model.SPIN_SIDESLIP) the speed is not monotonic any more, and need not be:
    yaw energy (Iz r^2 / 2) and the tyres' relaxation (the force lags the slip) flow back into
    translation; so monotonic is asserted up to the spin, over the whole run below it."""
    o = {**fmvss126.DEFAULTS}
    lead = int(round(o['lead_time'] * LIMIT.simulation.physics_rate_hz))
    for amplitude in (100.0 * fmvss126.DEG, 270.0 * fmvss126.DEG):
        run = fmvss126.sine_with_dwell_run(LIMIT, 'left', amplitude, o)
        v = run.signal('speed')
        assert np.all(v[:lead + 1] == o['speed'])                 # held up to the steer
        assert np.all(run.U[lead:, model.U_COAST] == 1.0) and \
            np.all(run.U[:lead, model.U_COAST] == 0.0)
        spinning = np.abs(run.signal('sideslip_angle')) > model.SPIN_SIDESLIP
        end = int(np.argmax(spinning)) if spinning.any() else len(v)
        assert end > lead + 1000                                  # a second of steering first
        assert np.all(np.diff(v[lead:end]) <= 0.0), amplitude
        assert spinning.any() == (amplitude > 200.0 * fmvss126.DEG)
    assert v[-1] < o['speed'] - 0.5 * 5.2 - 1.0


def test_iso3888_2_coasts_after_the_entry_gate():
    """ISO 3888-2 releases the throttle once the CG passes the entry gate (x = 0): the speed
    is held before it and never rises after it."""
    o = iso3888._options('iso3888-2', DEFAULT, {})
    run, _ = iso3888.drive(DEFAULT, 'iso3888-2', 'left', o['speed'], o)
    x, v = run.signal('x'), run.signal('speed')
    coasting = run.U[:, model.U_COAST] == 1.0
    assert coasting.any() and not coasting[0]
    k0 = int(np.argmax(coasting))                # the first step of the coast (an input row)
    assert x[k0] >= 0.0 and x[k0 - 10] < 0.0     # decided at the control tick after the gate
    assert np.all(coasting[k0:])
    assert np.all(v[:k0 + 1] == pytest.approx(o['speed'], rel=1e-12))
    assert np.all(np.diff(v[k0:]) <= 0.0)
    assert v[-1] < o['speed'] - 0.3


def test_a_command_says_coast():
    """drivers.Command(speed=None) coasts: U_COAST 1, the speed command held for later; a
    speed command returns to the speed law."""
    seen = []

    def driver(t, y):
        seen.append(t)
        return drivers.Command(speed=None if 0.5 <= t < 1.0 else 20.0)
    run = drivers.simulate(DEFAULT, driver, 1.5, 20.0)
    rows = int(0.5 * DEFAULT.simulation.physics_rate_hz)
    assert np.all(run.U[:rows, model.U_COAST] == 0.0)
    assert np.all(run.U[rows:2 * rows, model.U_COAST] == 1.0)
    assert np.all(run.U[2 * rows:, model.U_COAST] == 0.0)
    assert np.all(run.U[:, model.U_SPEED] == 20.0)
    v = run.signal('speed')
    assert v[rows] == 20.0 and v[2 * rows] < 20.0 and v[-1] > v[2 * rows]
    assert drivers.Command(speed=None).coast and not drivers.Command(speed=1.0).coast


def test_coast_cmd_in_the_session(tmp_path):
    """coast_cmd 1 releases the throttle, 0 or any speed_cmd restores the speed law; other
    values are refused with a one-line reason. The bag re-simulates bit for bit."""
    rec = Recorder(str(tmp_path / 'bag'))
    s = Session(DEFAULT, codec=Codec(), recorder=rec)
    assert s.check_command('coast_cmd', 0.5) == \
        'coast_cmd: 0.5 is neither 1 (throttle released) nor 0 (speed law)'
    assert s.submit('coast_cmd', 1.0, at_step=100) is None
    s.run_to(1100)
    assert s.u[model.U_COAST] == 1.0
    v_coast = s.outputs[model.Y_SPEED]
    assert v_coast < DEFAULT.simulation.initial_speed
    assert s.submit('speed_cmd', 25.0, at_step=1100) is None
    s.run_to(1200)
    assert s.u[model.U_COAST] == 0.0 and s.u[model.U_SPEED] == 25.0
    assert s.submit('coast_cmd', 1.0, at_step=1200) is None
    assert s.submit('coast_cmd', 0.0, at_step=1500) is None
    s.run_to(2000)
    assert s.u[model.U_COAST] == 0.0 and s.u[model.U_SPEED] == 25.0
    s.close()
    rec.close()
    with BagReader(str(tmp_path / 'bag')) as bag:
        assert bag.topics['/coast_cmd'].count == 3
        result = bag_check.check(bag)
    assert result.ok and result.signals
    assert max(x.max_error for x in result.signals) == 0.0


def test_a_kept_sine_with_dwell_bag_replays_its_coast_bit_for_bit(tmp_path):
    """The largest-amplitude sine with dwell on the limit-handling car, kept as a bag through
    the Session (speed_cmd, then coast_cmd at the start of steer): `vehicle_sim_bag check`
    re-simulates it exactly."""
    o = {**fmvss126.DEFAULTS}
    run = fmvss126.sine_with_dwell_run(LIMIT, 'left', 270.0 * fmvss126.DEG, o)
    e = run.recording()
    bag = str(tmp_path / 'swd')
    record_inputs(e['params'], e['input_table'], bag, e['initial_state'])
    with BagReader(bag) as b:
        coast = b.tables(['/coast_cmd'])['/coast_cmd']
        assert list(coast.columns['data']) == [1.0]
        result = bag_check.check(b)
    assert result.ok and result.signals
    assert max(x.max_error for x in result.signals) == 0.0
    assert TESTS['fmvss126-sine-with-dwell'].defaults.get('coast_deceleration') is None
