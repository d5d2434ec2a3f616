"""ISO 4138:2021 passenger cars, steady-state circular driving behaviour (open-loop test methods).

Three methods, each run left and right (MANEUVERS_AND_KPIS.md section 2):
* iso4138-constant-radius  method 1: a driver holds the path radius R (default 100 m; the
  curvature-holding driver of drivers.py) while the speed rises slowly (continuous variant,
  default 0.2 m/s^2), until |ay| reaches lateral_acceleration_end; or, with the option
  lateral_acceleration_step, in steps of that many m/s^2 (discrete variant, one point a step).
* iso4138-constant-steer   method 2: the steering-wheel angle is held (default: the Ackermann
  angle of a 100 m circle, iS l / 100 m), the speed rises slowly.
* iso4138-constant-speed   method 3: constant speed (default 80 km/h), the steering-wheel angle
  increases slowly (default 1 deg/s).
The continuous variants give a cross-plot point every log sample (0.01 s), far closer than the
standard's "at most 0.5 m/s^2 apart"; the rates are slow enough that the car is quasi-steady
(a linear car's lag only shifts the cross plots, it does not change their slopes: see the docs).

KPIs, each a least-squares slope of a cross plot over the linear range
fit_range[0] <= |ay| <= fit_range[1] (default 1..4 m/s^2, the chapter's linear range), from
settle_time on (default 5 s: the entry transient is not a steady state):
* steering_wheel_angle_gradient  d(dH)/d(ay), rad per m/s^2
* understeer_gradient  U = d(dH/iS - l/R)/d(ay), rad per m/s^2 at the road wheels, with the
  path curvature 1/R = yaw_rate / v measured at every point (ISO 4138 9.3, ISO 8855), so one
  definition serves all three methods (constant radius: dH/iS slope; constant speed:
  (1/iS) d(dH)/d(ay) - l/v^2)
* characteristic_speed  sqrt(l/U) for U > 0 (m/s), None otherwise; critical_speed sqrt(-l/U)
  for U < 0, None otherwise
* sideslip_gradient  d(beta)/d(ay), rad per m/s^2 (beta at the CG)
* steering_torque_gradient  d(MH)/d(ay), N m per m/s^2
Signs: the slopes of a right turn are those of a left turn (both axes change sign).
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from .. import model
from ..constants import KMH
from ..errors import InvalidInput
from ..params import Params
from . import drivers, validity
from .catalogue import Series, StandardTest, TestRun
from .validity import NoAnswer

STANDARD = 'ISO 4138:2021'
SIGNALS = ('steering_wheel_angle', 'yaw_rate', 'lateral_acceleration', 'speed')
OPTIONAL_SIGNALS = ('sideslip_angle', 'steering_wheel_torque')

# evaluation options, shared by the three methods (steering_ratio and wheelbase: the car's,
# taken from the params when simulating; a recorded series needs them given)
EVALUATION = {'fit_range': (1.0, 4.0), 'settle_time': 5.0, 'steering_ratio': None,
              'wheelbase': None}
COMMON = {**EVALUATION, 'lateral_acceleration_end': 4.5, 'control_rate_hz': 100.0,
          'log_rate_hz': 100.0, 'max_duration': 400.0}
CONSTANT_RADIUS = {**COMMON, 'radius': 100.0, 'start_speed': 5.0, 'acceleration': 0.2,
                   'integral_gain': 2.0, 'lateral_acceleration_step': None, 'step_time': 8.0,
                   'average_time': 2.0, 'curvature_tolerance': 0.02}
CONSTANT_STEER = {**COMMON, 'steering_wheel_angle': None, 'reference_radius': 100.0,
                  'start_speed': 5.0, 'acceleration': 0.2, 'max_speed': 70.0,
                  'plateau_time': 2.0}
CONSTANT_SPEED = {**COMMON, 'speed': 80.0 * KMH, 'steer_rate': math.radians(1.0),
                  'plateau_time': 2.0}


class Iso4138Error(InvalidInput):
    """A recorded series cannot be evaluated (the message is one line)."""


# ----------------------------------------------------------------------------------------------
# KPIs
# ----------------------------------------------------------------------------------------------

def gradient(lateral_acceleration: np.ndarray, quantity: np.ndarray, fit_range) -> float:
    """Least-squares slope d(quantity)/d(ay) over fit_range[0] <= |ay| <= fit_range[1]
    (ISO 4138 10.3.2: gradient over the linear range of the cross plot)."""
    ay = np.asarray(lateral_acceleration, dtype=float)
    sel = (np.abs(ay) >= fit_range[0]) & (np.abs(ay) <= fit_range[1])
    if np.count_nonzero(sel) < 3:
        raise Iso4138Error(f'fewer than 3 points with {fit_range[0]:g} <= |ay| <= '
                           f'{fit_range[1]:g} m/s^2 (fit_range)')
    a, q = ay[sel], np.asarray(quantity, dtype=float)[sel]
    a0 = a - a.mean()
    return float(np.dot(a0, q - q.mean()) / np.dot(a0, a0))


def understeer_gradient(series: Series, steering_ratio: float, wheelbase: float,
                        fit_range) -> float:
    """U = d(dH/iS - l/R)/d(ay), rad per m/s^2, with 1/R = yaw_rate/v at every point (the
    Ackermann angle of the path actually driven)."""
    v = np.asarray(series.signal('speed'), dtype=float)
    curvature = np.where(v > 0.0, series.signal('yaw_rate') / np.where(v > 0.0, v, 1.0), 0.0)
    return gradient(series.signal('lateral_acceleration'),
                    series.signal('steering_wheel_angle') / steering_ratio - wheelbase * curvature,
                    fit_range)


def characteristic_speed(U: float, wheelbase: float) -> Optional[float]:
    """v_ch = sqrt(l/U), m/s, for an understeering car (U > 0); None otherwise."""
    return math.sqrt(wheelbase / U) if U > 0.0 else None


def critical_speed(U: float, wheelbase: float) -> Optional[float]:
    """v_crit = sqrt(-l/U), m/s, for an oversteering car (U < 0); None otherwise."""
    return math.sqrt(-wheelbase / U) if U < 0.0 else None


def evaluate(series: Series, fit_range=EVALUATION['fit_range'], steering_ratio=None,
             wheelbase=None, settle_time=EVALUATION['settle_time']) -> dict[str, Any]:
    """The ISO 4138 KPIs of one run (any of the three methods), SI units; samples before
    settle_time (s after the series' first sample) are left out."""
    if steering_ratio is None or wheelbase is None:
        raise Iso4138Error('iso4138: evaluation needs the options steering_ratio and wheelbase '
                           '(the car\'s overall steering ratio and wheelbase, m)')
    missing = series.missing(SIGNALS)
    if missing:
        raise Iso4138Error(f"iso4138: missing signal(s) {', '.join(missing)}")
    series = series.where(series.t >= series.t[0] + settle_time)
    ay = series.signal('lateral_acceleration')
    U = understeer_gradient(series, steering_ratio, wheelbase, fit_range)
    out: dict[str, Any] = {
        'steering_wheel_angle_gradient': gradient(ay, series.signal('steering_wheel_angle'),
                                                  fit_range),
        'understeer_gradient': U,
        'characteristic_speed': characteristic_speed(U, wheelbase),
        'critical_speed': critical_speed(U, wheelbase),
        'sideslip_gradient': None, 'steering_torque_gradient': None,
    }
    if series.sideslip_angle is not None:
        out['sideslip_gradient'] = gradient(ay, series.sideslip_angle, fit_range)
    if series.steering_wheel_torque is not None:
        out['steering_torque_gradient'] = gradient(ay, series.steering_wheel_torque, fit_range)
    return out


# ----------------------------------------------------------------------------------------------
# procedures
# ----------------------------------------------------------------------------------------------

class _Until:
    """A driver that ends the run (returns None) and records why (`reason`, `t_stop`): |ay|
    reached the end level ('end'), the speed its limit ('max speed'), the driver's command the
    steering lock ('lock'), the model flagged the car ('model': above its critical speed,
    diverged), or the car reached its limit ('limit'): with `curvature` (constant radius) the
    path curvature yaw_rate / v more than `tolerance` (relative) off the target's from
    `settle_time` on; without it (constant steer, constant speed) |ay| not rising above its
    largest value since `settle_time` for `plateau_time` s. `held` is the last instant the
    car still met the test's condition (on the circle, or at its largest |ay| so far)."""

    def __init__(self, driver, ay_end: float, lock: float, *, max_speed: float = math.inf,
                 curvature=None, tolerance: float = 0.02, settle_time: float = 5.0,
                 plateau_time: float = 2.0):
        self.driver, self.ay_end, self.lock, self.max_speed = driver, ay_end, lock, max_speed
        self.curvature, self.tolerance = curvature, tolerance
        self.settle_time, self.plateau_time = settle_time, plateau_time
        self.reason: Optional[str] = None
        self.held = 0.0
        self.ay_max = 0.0
        self.t_max = 0.0

    def _stop(self, reason: str, t: float):
        self.reason = reason
        return None

    def __call__(self, t, y):
        ay = abs(y[model.Y_LAT_ACC])
        if int(y[model.Y_STATUS]) & (model.STATUS_ABOVE_CRITICAL_SPEED | model.STATUS_DIVERGED):
            return self._stop('model', t)
        if self.curvature is not None:
            v = y[model.Y_SPEED]
            kappa = self.curvature(t)
            off = abs(y[model.Y_YAW_RATE] / v - kappa) / abs(kappa) if v > 0.0 else math.inf
            if t >= self.settle_time and off > self.tolerance:
                return self._stop('limit', t)
            self.held = t
        elif t >= self.settle_time:   # the entry transient's overshoot is no limit
            if ay > self.ay_max:
                self.ay_max, self.t_max = ay, t
            self.held = self.t_max
            if t - self.t_max >= self.plateau_time:
                return self._stop('limit', t)
        else:
            self.held = t
        if ay >= self.ay_end:
            self.held = t
            return self._stop('end', t)
        if y[model.Y_SPEED] >= self.max_speed:
            return self._stop('max speed', t)
        cmd = self.driver(t, y)
        if cmd.steering_wheel_torque is None and abs(cmd.steering_wheel_angle) >= self.lock:
            return self._stop('lock', t)
        return cmd


def _held(series: Series, t_held: float) -> Series:
    """The part of a series up to t_held (the part of the run that met the test's condition)."""
    return series.where(series.t <= t_held + 1e-9)


# why a run stopped (driver.reason), with 'limit' per procedure (WHY_LIMIT)
WHY_LIMIT = {'radius': 'the path curvature left the circle by more than {tol:g} %',
             'steer': 'the lateral acceleration stopped rising (the car at its limit)'}
WHY = {'lock': 'the driver reached the steering lock ({lock:g} rad)',
       'max speed': 'the speed reached max_speed = {max_speed:g} m/s',
       'time': 'the run reached max_duration = {max_duration:g} s'}


def _limit_message(what: str, held: Series, reason: str, o: dict, lock: float) -> str:
    """'the car holds the 100 m circle up to 7.9 m/s^2 (at 101 km/h); the run stopped there:
    <why>'."""
    ay_held = held.signal('lateral_acceleration')
    i = int(np.argmax(np.abs(ay_held)))
    ay, v = abs(float(ay_held[i])), float(held.signal('speed')[i])
    why = (WHY_LIMIT['radius' if what.startswith('the car holds') else 'steer']
           if reason == 'limit' else WHY[reason])
    why = why.format(tol=100.0 * o.get('curvature_tolerance', 0.0), lock=lock,
                     max_speed=o.get('max_speed', math.inf), max_duration=o['max_duration'])
    return (f'{what} up to {ay:.3g} m/s^2 (at {v * 3.6:.4g} km/h, steering-wheel angle '
            f'{abs(float(held.signal("steering_wheel_angle")[i])):.3g} rad); the run stopped '
            f'there: {why}')


def _end_message(o: dict) -> str:
    return (f"the run ended at lateral_acceleration_end = {o['lateral_acceleration_end']:g} "
            'm/s^2')


def _model_no_answer(bits: int, where: dict) -> NoAnswer:
    """The NoAnswer of a run the driver stopped for the model's status bits."""
    verdict = validity.model_verdict(bits)
    assert verdict is not None, 'the driver stops for the model only on a verdict'
    return NoAnswer(*verdict, where)


def _run(name: str, params: Params, direction: str, o: dict, driver: _Until, speed: float,
         ident: dict, what: str) -> list[TestRun]:
    """Run until the end level or the car's limit; the KPIs from the part that met the test's
    condition. A car that stops short of the fit range (its gradients need |ay| up to
    fit_range[1]) answers nothing: NoAnswer('target_not_reached'); one the model flags,
    NoAnswer with the model's verdict."""
    run = drivers.simulate(params, driver, o['max_duration'], speed,
                           control_rate_hz=o['control_rate_hz'], log_rate_hz=o['log_rate_hz'])
    series = run.series()
    reason = driver.reason or 'time'
    where = {'speed': speed, **ident}
    if reason == 'model':
        raise _model_no_answer(run.status, where)
    held = _held(series, driver.held)
    reached = float(np.max(np.abs(held.signal('lateral_acceleration'))))
    message = '' if reason == 'end' else _limit_message(what, held, reason, o,
                                                        params.steering.max_wheel_angle)
    if reached < o['fit_range'][1]:
        raise NoAnswer(validity.TARGET_NOT_REACHED,
                       f"{message or _end_message(o)}; the gradients need |ay| up to "
                       f"{o['fit_range'][1]:g} m/s^2 (fit_range)", where)
    kp = evaluate(held, o['fit_range'], o['steering_ratio'], o['wheelbase'], o['settle_time'])
    ident = {**where, 'speed_end': float(held.signal('speed')[-1]),
             'lateral_acceleration_end': float(held.signal('lateral_acceleration')[-1])}
    return [TestRun(name, '', direction, ident, kp, series,
                    {'cross_plot_x': 'lateral_acceleration', 'fit_range': o['fit_range'],
                     'status': run.status, 'evaluation': _evaluation(o), **run.recording()},
                    message=message)]


def _evaluation(o: dict) -> dict:
    """The options that evaluate a recording of the run to its KPIs (the car's data)."""
    return {k: o[k] for k in EVALUATION}


def _car_options(params: Params, o: dict) -> dict:
    o = dict(o)
    if o['steering_ratio'] is None:
        o['steering_ratio'] = params.steering.ratio
    if o['wheelbase'] is None:
        o['wheelbase'] = params.wheelbase
    return o


def simulate_constant_radius(params: Params, direction: str, **overrides) -> list[TestRun]:
    """Method 1, speed rising continuously; with lateral_acceleration_step (m/s^2) in steps
    instead: the speeds of ay = step, 2 step, ... up to lateral_acceleration_end, each held
    step_time s, one cross-plot point per step (the means over its last average_time s).
    The car holds the circle while its path curvature yaw_rate / v is within
    curvature_tolerance of 1/R (after settle_time; in steps, over each step's averaging
    window) and the driver is off the steering lock; the run stops where it no longer does."""
    name = 'iso4138-constant-radius'
    o = _car_options(params, drivers.options(name, CONSTANT_RADIUS, overrides))
    sign = drivers.direction_sign(direction)
    R, step = o['radius'], o['lateral_acceleration_step']
    lock = params.steering.max_wheel_angle
    what = f'the car holds the {R:g} m circle'
    if step is None:
        v0, a = o['start_speed'], o['acceleration']
        hold = drivers.CurvatureHold(lambda t: sign / R, lambda t: v0 + a * t,
                                     o['steering_ratio'], o['wheelbase'], o['integral_gain'])
        driver = _Until(hold, o['lateral_acceleration_end'], lock, curvature=lambda t: sign / R,
                        tolerance=o['curvature_tolerance'], settle_time=o['settle_time'])
        return _run(name, params, direction, o, driver, v0, {'radius': R}, what)
    levels = np.arange(1, int(math.floor(o['lateral_acceleration_end'] / step + 1e-9)) + 1) * step
    speeds = np.sqrt(levels * R)
    T = o['step_time']
    hold = drivers.CurvatureHold(lambda t: sign / R,
                                 lambda t: float(speeds[min(int(t // T), len(speeds) - 1)]),
                                 o['steering_ratio'], o['wheelbase'], o['integral_gain'])
    driver = _Until(hold, math.inf, lock, plateau_time=math.inf)
    run = drivers.simulate(params, driver, T * len(speeds), float(speeds[0]),
                           control_rate_hz=o['control_rate_hz'], log_rate_hz=o['log_rate_hz'])
    series = run.series()
    where = {'speed': float(speeds[0]), 'radius': R, 'lateral_acceleration_step': step}
    if driver.reason == 'model':
        raise _model_no_answer(run.status, where)
    k = np.floor(series.t / T - 1e-9)
    last = series.t - k * T > T - o['average_time']
    off = np.abs(series.signal('yaw_rate') / np.maximum(series.signal('speed'), 1e-9) * sign * R
                 - 1.0)
    # a step holds the circle where its whole averaging window was driven and stayed on it
    held = 0
    while held < len(speeds) and np.count_nonzero((k == held) & last) and \
            series.t[-1] >= (held + 1) * T - 1e-9 and \
            np.max(off[(k == held) & last]) <= o['curvature_tolerance']:
        held += 1
    message = ''
    if held < len(speeds):
        why = (WHY['lock'].format(lock=lock) if driver.reason == 'lock' else
               WHY_LIMIT['radius'].format(tol=100.0 * o['curvature_tolerance']))
        message = (f'{what} up to {levels[held - 1] if held else 0.0:.3g} m/s^2 (the step at '
                   f'{speeds[held] * 3.6:.4g} km/h does not: {why}); the series stopped there')
    if held == 0 or levels[held - 1] < o['fit_range'][1]:
        raise NoAnswer(validity.TARGET_NOT_REACHED,
                       f"{message}; the gradients need |ay| up to {o['fit_range'][1]:g} m/s^2 "
                       '(fit_range)', where)
    means = {name_: np.array([np.mean(series.signal(name_)[(k == i) & last])
                              for i in range(held)])
             for name_ in ('steering_wheel_angle', 'steering_wheel_torque', 'yaw_rate',
                           'lateral_acceleration', 'sideslip_angle', 'speed')}
    points = Series(t=(np.arange(held) + 1) * T, **means)
    kp = evaluate(points, o['fit_range'], o['steering_ratio'], o['wheelbase'], 0.0)
    ident = {**where, 'speed_end': float(speeds[held - 1])}
    # a recording evaluates as a continuous run (the step means are this procedure's own)
    return [TestRun(name, '', direction, ident, kp, series,
                    {'cross_plot_x': 'lateral_acceleration', 'fit_range': o['fit_range'],
                     'points': points, 'status': run.status, 'evaluation': _evaluation(o),
                     **run.recording()}, message=message)]


def simulate_constant_steer(params: Params, direction: str, **overrides) -> list[TestRun]:
    """Method 2; the run stops where |ay| no longer rises (plateau_time s without a new
    largest value: the car at its limit, no steady state further on), or at max_speed."""
    name = 'iso4138-constant-steer'
    o = _car_options(params, drivers.options(name, CONSTANT_STEER, overrides))
    sign = drivers.direction_sign(direction)
    dH = o['steering_wheel_angle']
    if dH is None:
        dH = o['steering_ratio'] * o['wheelbase'] / o['reference_radius']
    dH = sign * abs(dH)
    v0, a = o['start_speed'], o['acceleration']
    driver = _Until(lambda t, y: drivers.Command(speed=v0 + a * t, steering_wheel_angle=dH),
                    o['lateral_acceleration_end'], params.steering.max_wheel_angle,
                    max_speed=o['max_speed'], settle_time=o['settle_time'],
                    plateau_time=o['plateau_time'])
    return _run(name, params, direction, o, driver, v0, {'steering_wheel_angle': dH},
                f'the lateral acceleration at {abs(dH):.3g} rad rises')


def simulate_constant_speed(params: Params, direction: str, **overrides) -> list[TestRun]:
    """Method 3; the run stops where |ay| no longer rises (plateau_time s without a new
    largest value) or the steering-wheel angle reaches the steering lock."""
    name = 'iso4138-constant-speed'
    o = _car_options(params, drivers.options(name, CONSTANT_SPEED, overrides))
    sign = drivers.direction_sign(direction)
    v, rate = o['speed'], o['steer_rate']
    dt = 1.0 / o['control_rate_hz']
    # the command at t is reached at t + dt (the wheel is ramped over the control period)
    driver = _Until(lambda t, y: drivers.Command(speed=v,
                                                 steering_wheel_angle=sign * rate * (t + dt)),
                    o['lateral_acceleration_end'], params.steering.max_wheel_angle,
                    settle_time=o['settle_time'], plateau_time=o['plateau_time'])
    return _run(name, params, direction, o, driver, v, {'steer_rate': sign * rate},
                f'the lateral acceleration at {v * 3.6:.4g} km/h rises')


def _evaluator(test: str):
    def evaluate_series(series: Series, **overrides) -> dict[str, Any]:
        o = drivers.options(test, EVALUATION, overrides)
        return evaluate(series, o['fit_range'], o['steering_ratio'], o['wheelbase'],
                        o['settle_time'])
    return evaluate_series


TESTS = (
    StandardTest('iso4138-constant-radius', STANDARD,
                 'steady-state circular driving, constant radius (speed rising slowly)',
                 SIGNALS, CONSTANT_RADIUS, simulate_constant_radius,
                 _evaluator('iso4138-constant-radius')),
    StandardTest('iso4138-constant-steer', STANDARD,
                 'steady-state circular driving, constant steering-wheel angle (speed rising)',
                 SIGNALS, CONSTANT_STEER, simulate_constant_steer,
                 _evaluator('iso4138-constant-steer')),
    StandardTest('iso4138-constant-speed', STANDARD,
                 'steady-state circular driving, constant speed (steering-wheel angle rising '
                 'slowly)', SIGNALS, CONSTANT_SPEED, simulate_constant_speed,
                 _evaluator('iso4138-constant-speed')),
)
