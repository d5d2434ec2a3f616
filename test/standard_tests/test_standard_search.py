"""Every search of the catalogue converges to its target or says it cannot (target_not_reached,
with the best the car reaches), and a run past the car's limit stops there.

The expectations are independent of the code under test:
* a found amplitude is re-simulated here with simulate.simulate (a held angle for ISO 7401, the
  weave's sine for ISO 13674-1) and its response read off the series with this file's own
  window, so a search that stops early, loses the sign or passes the lock fails;
* the best a friction-limited car reaches is bounded by `friction_limit` below: each axle's two
  Magic Formula tyres at their peak (D = mu (PDY1 + PDY2 dfz) Fz, TYRES.md 4.E22/4.E23) with
  the lateral load transfer of that axle's share, solved for the lateral acceleration at which
  the axle's share of m ay (lR/l at the front, lF/l at the rear) equals that peak. The tyres of
  an axle peak at slightly different slip angles, so this is an upper bound; the car reaches a
  few per cent less (the searches' run ends steady or periodic, not at the tyres' peak).
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from vehicle_sim import params
from vehicle_sim.maneuvers import Sine
from vehicle_sim.standard_tests import TESTS, iso13674, iso7401
from vehicle_sim.standard_tests import simulate as S

from conftest import CONFIG, critical_speed

G = 9.80665
LIMIT = params.load(str(CONFIG / 'limit_handling.yaml'))
DEFAULT = params.load(str(CONFIG / 'default.yaml'))
# config/default.yaml with a soft rear axle: oversteer, critical speed 60.6 km/h (5.42)
DIVERGING = DEFAULT.replace(**{'tyres.cornering_stiffness_rear': 50000.0})
CARS = {'limit mu 0.6': LIMIT.replace(**{'road.friction': 0.6}), 'limit mu 1.0': LIMIT,
        'default': DEFAULT}
# the searches end within 0.5 % of their targets (search.SEARCH_TOLERANCE, the brief's bound)
TOLERANCE = 0.005


def friction_limit(p) -> float:
    """The largest steady lateral acceleration (m/s^2) the tyres of either axle can carry (see
    the module docstring): the smaller of the two axles' roots of
    m ay l_other / l = mu sum_i (PDY1 + PDY2 (Fz_i - Fz0)/Fz0) Fz_i, Fz_i = Fz/2 +- dFz,
    dFz = share m ay h / track."""
    v, t = p.vehicle, p.tyres
    m, l, h, mu = v.mass, v.cg_to_front_axle + v.cg_to_rear_axle, v.cg_height, p.road.friction
    d1, d2, fn = t.magic_formula_pdy1, t.magic_formula_pdy2, t.magic_formula_fnomin
    out = []
    for other, share, track in ((v.cg_to_rear_axle, v.load_transfer_share_front, v.track_front),
                                (v.cg_to_front_axle, 1.0 - v.load_transfer_share_front,
                                 v.track_rear)):
        fz = m * G * other / l
        k = share * m * h / track                          # dFz per m/s^2
        # sum Fz_i = fz, sum Fz_i^2 = fz^2/2 + 2 (k ay)^2: a quadratic in ay
        a2 = mu * d2 * 2.0 * k * k / fn
        a1 = -m * other / l
        a0 = mu * ((d1 - d2) * fz + d2 * fz * fz / (2.0 * fn))
        roots = np.roots([a2, a1, a0])
        out.append(min(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0.0))
    return min(out)


def _best(message: str) -> float:
    """The best value a target_not_reached message names ('... at most X m/s^2', 'peaks at
    X m/s^2' or '|ay| = Y g (X m/s^2')."""
    found = (re.search(r'(?:peaks at|at most(?: \|ay\| =)?) ([0-9.]+) m/s\^2', message)
             or re.search(r'\|ay\| = [0-9.]+ g \(([0-9.]+) m/s\^2', message))
    assert found, message
    return float(found.group(1))


def _steady_ay(p, speed: float, angle: float) -> float:
    s = S.simulate(p, S.OpenLoop(speed, 8.0, lambda t: np.full_like(t, angle)))
    return float(s.lateral_acceleration[-1])


# ----------------------------------------------------------------------------------------------
# searches that reach their targets
# ----------------------------------------------------------------------------------------------

def _searched(test: str, p, direction: str):
    """The run of a test whose amplitude is searched, and that amplitude signed by the
    requested direction; the search answered within the lock."""
    (run,) = TESTS[test].simulate(p, direction)
    assert run.status == 'ok', run.message
    a = run.run['amplitude']
    assert 0.0 < a <= p.steering.max_wheel_angle
    return run, (1.0 if direction == 'left' else -1.0) * a


@pytest.mark.parametrize('car', sorted(CARS))
@pytest.mark.parametrize('direction', ['left', 'right'])
def test_iso7401_search_reaches_its_steady_target(car, direction):
    p = CARS[car]
    run, amplitude = _searched('iso7401-step', p, direction)
    sign = math.copysign(1.0, amplitude)
    ay = _steady_ay(p, iso7401.COMMON['speed'], amplitude)
    assert sign * ay == pytest.approx(iso7401.COMMON['lateral_acceleration'], rel=TOLERANCE)


def _weave_peak(p, o: dict, amplitude: float) -> tuple[float, float]:
    """(largest |ay|, mean of ay * dH) over the weave's measured periods, re-simulated here:
    the sine starts at start_time, settle_cycles periods are skipped, cycles are measured."""
    n = o['settle_cycles'] + o['cycles']
    profile = Sine(amplitude, o['frequency'], o['start_time'], n)
    s = S.simulate(p, S.OpenLoop(o['speed'], o['start_time'] + n / o['frequency'] + 0.5,
                                 profile))
    t0 = o['start_time'] + o['settle_cycles'] / o['frequency']
    sel = (s.t >= t0) & (s.t <= t0 + o['cycles'] / o['frequency'])
    return (float(np.max(np.abs(s.lateral_acceleration[sel]))),
            float(np.mean(s.lateral_acceleration[sel] * s.steering_wheel_angle[sel])))


@pytest.mark.parametrize('car', sorted(CARS))
@pytest.mark.parametrize('direction', ['left', 'right'])
def test_weave_search_reaches_its_peak_target(car, direction):
    """The weave's amplitude gives the standard's peak lateral acceleration of the measured
    periods (2 m/s^2), in phase with the steer's direction (left: ay and dH of one sign)."""
    p = CARS[car]
    run, amplitude = _searched('iso13674-weave', p, direction)
    peak, product = _weave_peak(p, dict(iso13674.DEFAULTS), amplitude)
    assert peak == pytest.approx(2.0, rel=TOLERANCE)
    assert product > 0.0                       # ay follows dH: the direction kept
    assert run.kpis['lateral_acceleration_amplitude'] == pytest.approx(2.0, rel=TOLERANCE)


# ----------------------------------------------------------------------------------------------
# targets a car cannot reach
# ----------------------------------------------------------------------------------------------

LOW = LIMIT.replace(**{'road.friction': 0.3})


def test_friction_limit_is_near_mu_g():
    """The bound itself: with the tyres' own friction (PDY1 1.05 at Fz0, 1.07 at the static
    load) and a little lost to load transfer it lies within 10 % above mu g."""
    assert 1.0 < friction_limit(LOW) / (0.3 * G) < 1.1


@pytest.mark.slow
def test_iso7401_unreachable_target_names_the_best_the_car_reaches():
    (run,) = TESTS['iso7401-step'].simulate(LOW, 'left')
    assert run.status == 'target_not_reached'
    assert all(v is None for v in run.kpis.values())
    best = _best(run.message)
    # at most the tyres' bound (+ the message's 3 digits), within 5 % of it
    assert 0.95 * friction_limit(LOW) <= best <= friction_limit(LOW) * 1.002, run.message


@pytest.mark.slow
def test_weave_unreachable_target_names_the_best_the_car_reaches():
    (run,) = TESTS['iso13674-weave'].simulate(LOW, 'right', lateral_acceleration=4.0)
    assert run.status == 'target_not_reached'
    assert run.kpis == {} or all(v is None for v in run.kpis.values())
    best = _best(run.message)
    # a 0.2 Hz sine's peak may pass the steady limit by the transient's overshoot: 5 % each way
    assert 0.95 * friction_limit(LOW) <= best <= 1.05 * friction_limit(LOW), run.message


def test_sis_that_never_reaches_its_level_says_so():
    """FMVSS 126: at mu 0.25 the slowly increasing steer cannot reach 0.3 g: no sine with
    dwell runs, and the message names the largest |ay| the SIS reached."""
    p = LIMIT.replace(**{'road.friction': 0.25})
    runs = TESTS['fmvss126-sine-with-dwell'].simulate(p, 'left')
    assert [r.status for r in runs] == ['target_not_reached']
    best = _best(runs[0].message)
    assert best < 0.3 * G
    # the SIS is quasi-steady (13.5 deg/s): within 3 % of the tyres' bound
    assert 0.97 * friction_limit(p) <= best <= friction_limit(p) * 1.002, runs[0].message


def test_sine_with_dwell_series_stops_at_the_steering_lock():
    """A lock below the series' 270 deg: the runs up to the lock answer, the first amplitude
    beyond it is input_limited (no KPIs) and ends the series."""
    lock = 2.0
    p = LIMIT.replace(**{'steering.max_wheel_angle': lock})
    runs = TESTS['fmvss126-sine-with-dwell'].simulate(p, 'left')
    *answered, last = runs
    assert answered and all(r.status in ('ok', 'failed gate') for r in answered)
    assert all(r.run['amplitude'] <= lock for r in answered)
    assert last.status == 'input_limited' and last.run['amplitude'] > lock
    assert all(v is None for v in last.kpis.values())
    assert 'steering lock' in last.message or 'max_wheel_angle' in last.message


def test_release_from_a_circle_the_car_cannot_hold_is_target_not_reached():
    (run,) = TESTS['iso17288-release'].simulate(LOW, 'left')
    assert run.status == 'target_not_reached'
    best = _best(run.message)
    assert best <= 1.05 * friction_limit(LOW), run.message


# ----------------------------------------------------------------------------------------------
# ISO 4138: the run stops at the car's limit
# ----------------------------------------------------------------------------------------------

def _limit_of(message: str) -> float:
    found = re.search(r'up to ([0-9.]+) m/s\^2', message)
    assert found, message
    return float(found.group(1))


@pytest.mark.parametrize('mu', [0.6, 1.0])
def test_constant_radius_stops_where_the_car_leaves_the_circle(mu):
    """Asked for 12 m/s^2 (beyond any road's grip): the run stops once the path curvature
    leaves the circle by more than 2 %; every sample it keeps up to there is on the circle
    (the KPIs come from those), the limit it names is below the tyres' bound and the car never
    runs away (the old run: 179 km/h 'on' the circle for 400 s)."""
    p = LIMIT.replace(**{'road.friction': mu})
    (run,) = TESTS['iso4138-constant-radius'].simulate(p, 'left', lateral_acceleration_end=12.0)
    assert run.status == 'ok', run.message
    held = _limit_of(run.message)
    assert held <= friction_limit(p)
    assert 'stopped' in run.message
    s = run.series
    assert s.t[-1] < 400.0
    # the held part: up to the named limit, on the circle to 2 % (after the 5 s entry)
    keep = (s.t >= 5.0) & (np.abs(s.lateral_acceleration) <= held + 5e-3)
    keep &= s.t <= s.t[np.argmax(np.abs(s.lateral_acceleration))]
    # 2 % is checked at the driver's 100 Hz decisions; between two of them the curvature error
    # grows by a further ~2e-5 at the limit (measured 2.0018 % at most): 2.01 % on every sample
    assert np.all(np.abs(s.yaw_rate[keep] / s.speed[keep] * 100.0 - 1.0) <= 0.0201)
    # the speed of a circle at that limit, sqrt(ay R), not more (+ one control tick)
    assert np.max(s.speed) <= math.sqrt(held * 100.0) * 1.02
    assert np.max(np.abs(s.steering_wheel_angle)) < p.steering.max_wheel_angle


def test_constant_radius_below_the_fit_range_gives_no_gradient():
    (run,) = TESTS['iso4138-constant-radius'].simulate(LOW, 'right')
    assert run.status == 'target_not_reached'
    assert all(v is None for v in run.kpis.values())
    assert _limit_of(run.message) < 4.0 and 'fit_range' in run.message


def test_constant_radius_in_steps_keeps_only_the_steps_on_the_circle():
    p = LIMIT.replace(**{'road.friction': 0.6})
    (run,) = TESTS['iso4138-constant-radius'].simulate(p, 'left', lateral_acceleration_step=0.5,
                                                       lateral_acceleration_end=8.0)
    assert run.status == 'ok', run.message
    points = run.extra['points']
    # each kept step's mean curvature is the circle's to 2 %
    assert np.all(np.abs(points.yaw_rate / points.speed * 100.0 - 1.0) <= 0.02)
    assert len(points.t) < 16 and np.max(points.lateral_acceleration) <= friction_limit(p)
    assert 'the series stopped there' in run.message


def test_constant_speed_stops_at_the_steering_lock():
    """A lock the ramp reaches before the fit range's 4 m/s^2 (the default car at 80 km/h has
    about 8 m/s^2 per rad: 0.3 rad gives some 2.4 m/s^2): target_not_reached naming the lock,
    the angle never past it."""
    p = DEFAULT.replace(**{'steering.max_wheel_angle': 0.3})
    (run,) = TESTS['iso4138-constant-speed'].simulate(p, 'left')
    assert run.status == 'target_not_reached'
    assert 'steering lock' in run.message and _limit_of(run.message) < 4.0


def test_constant_speed_stops_at_the_limit():
    p = LIMIT.replace(**{'road.friction': 0.6})
    (run,) = TESTS['iso4138-constant-speed'].simulate(p, 'right', lateral_acceleration_end=12.0)
    assert run.status == 'ok', run.message
    held = _limit_of(run.message)
    # at the tyres' limit: within 5 % below the bound
    assert 0.95 * friction_limit(p) <= held <= friction_limit(p)


# ----------------------------------------------------------------------------------------------
# a car above its critical speed
# ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize('amplitude', [None, 0.05])
def test_weave_above_the_critical_speed_is_unstable(amplitude):
    (run,) = TESTS['iso13674-weave'].simulate(DIVERGING, 'left', amplitude=amplitude)
    # the weave drives the car past its critical speed's instability until the model holds a
    # state: diverged (the stronger verdict), with the cause named
    assert run.status in ('unstable', 'diverged'), run.message
    assert all(v is None for v in run.kpis.values())
    assert 'critical speed' in run.message


@pytest.mark.slow
def test_every_test_on_a_diverging_car_has_no_answer():
    """`vehicle_sim_test run all` over the car at 100 km/h: every run diverged or unstable,
    without a KPI. The ISO 4138 speed ramps (no `speed` option) start slow: such a run may
    answer, but only from samples below the critical speed, where the car has a steady state."""
    v_crit = critical_speed(DIVERGING)
    for name, test in sorted(TESTS.items()):
        at_speed = 'speed' in test.defaults
        speed = {'speed': 100.0 / 3.6} if at_speed else {}
        for run in test.simulate(DIVERGING, 'left', **speed):
            if name in ('brake-stop', 'iso7975-braking-in-turn', 'iso9816-power-off'):
                # a speed_lag car has no brakes to test: no answer either, and it says why
                assert run.status == 'invalid' and 'longitudinal_model force' in run.message
                assert all(v is None for v in run.kpis.values())
                continue
            if not at_speed and run.status not in ('diverged', 'unstable'):
                assert run.status in ('ok', 'target_not_reached'), (name, run.status)
                assert np.max(run.series.speed) < v_crit, (name, run.message)
                continue
            assert run.status in ('diverged', 'unstable'), (name, run.status, run.message)
            assert all(v is None for v in run.kpis.values()), name

