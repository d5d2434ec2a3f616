"""FMVSS 126 / UN R140 / GTR 8 sine with dwell (ESC), as in GB/T 30677-2014 (its full text,
"modified in relation to GTR 8"; MANEUVERS_AND_KPIS.md section 7).

Procedure (test `fmvss126-sine-with-dwell`, both directions):
1. Slowly increasing steer (SIS): 80 km/h held, dH rising at 13.5 deg/s until |ay| = 0.5 g, once
   counter-clockwise and once clockwise (the regulation's three runs each are identical in a
   deterministic simulation). A = the dH at which the linear regression of ay on dH over
   0.1 g <= |ay| <= 0.375 g reaches 0.3 g (the regression window is from NHTSA's procedure via
   a secondary source: a parameter); A = mean of |A_ccw|, |A_cw|, rounded to 0.1 deg.
2. Sine with dwell: dH = A_k sin(2 pi 0.7 t) up to 3/4 period, held at -A_k for 0.5 s (the
   dwell begins at the second peak), then the last quarter sine back to zero; 'left' turns
   counter-clockwise first. The run coasts from 80 km/h from the start of steer (throttle
   released: no drive force, the car slows by its tyres' longitudinal force components,
   rolling resistance and drag, and never speeds up; model.U_COAST). Amplitudes A_k = 1.5 A, 2 A, ... in 0.5 A steps up to
   the greater of 6.5 A and 270 deg, but no run above 300 deg (a step beyond 300 deg is run at
   300 deg and ends the series).

Data processing (GB/T 30677 7.10, FMVSS 126 S7.11): dH filtered by a 12-pole phaseless Butterworth
at 10 Hz, yaw rate and ay at 6 Hz (a 6th-order Butterworth run forwards and backwards: 12 poles
in all, zero phase); SW rate = derivative of the filtered dH, 0.1 s moving average; zeroing
range = the 1 s before the first instant the SW rate exceeds 75 deg/s and stays above for
200 ms; every signal is zeroed by its mean over it. BOS = first instant the zeroed dH reaches
5 deg in the direction of the first steer; COS = the instant dH returns to zero after the
dwell (both interpolated). Peak yaw rate = the first local yaw-rate extremum produced by the
steering reversal (opposite to the first steer; extrema smaller than peak_threshold = 0.1 times
the first peak are ripples, not that peak). KPIs:
* yaw_rate_ratio_1s     = yaw rate(COS + 1.000 s) / peak yaw rate   (limit |.| <= 0.35)
* yaw_rate_ratio_1_75s  = yaw rate(COS + 1.750 s) / peak yaw rate   (limit |.| <= 0.20)
* lateral_displacement  = double integral of the zeroed ay from BOS, at BOS + 1.07 s, m, + in
                          the direction of the first steer (limit >= 1.83 m, or 1.52 m above
                          3500 kg, for runs with A_k >= 5 A)
* passed                = all applicable limits met (ratios taken by magnitude, so a spin either
                          way fails)
A linear-tyre car passes trivially (no saturation): the test means most with a tyre model that
saturates.
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from .. import model
from ..constants import DEG, G, KMH
from ..errors import InvalidInput
from ..params import Params
from . import drivers, validity
from .catalogue import Series, StandardTest, TestRun
from .validity import NoAnswer

STANDARD = 'FMVSS 126 / UN R140 / GTR 8'
SIGNALS = ('steering_wheel_angle', 'yaw_rate', 'lateral_acceleration')

EVALUATION = {'steering_cutoff_hz': 10.0, 'response_cutoff_hz': 6.0, 'filter_order': 6,
              'filter': True, 'rate_threshold': 75.0 * DEG, 'rate_hold': 0.2,
              'rate_average': 0.1, 'bos_angle': 5.0 * DEG, 'displacement_time': 1.07,
              'yaw_rate_ratio_1s_limit': 0.35, 'yaw_rate_ratio_1_75s_limit': 0.20,
              'displacement_limit': None, 'sis_amplitude': None, 'responsiveness_factor': 5.0,
              'peak_threshold': 0.1}
DEFAULTS = {**EVALUATION, 'speed': 80.0 * KMH, 'frequency': 0.7, 'dwell': 0.5,
            'sis_rate': 13.5 * DEG, 'sis_end': 0.5 * G, 'sis_window': (0.1 * G, 0.375 * G),
            'sis_level': 0.3 * G, 'amplitude': None, 'start_factor': 1.5, 'factor_step': 0.5,
            'end_factor': 6.5, 'end_angle': 270.0 * DEG, 'max_angle': 300.0 * DEG,
            'lead_time': 2.0, 'after_time': 3.0}


class SineWithDwellError(InvalidInput):
    """A series the procedure cannot evaluate (one-line message)."""


# ----------------------------------------------------------------------------------------------
# input profiles
# ----------------------------------------------------------------------------------------------

def sine_with_dwell(t, amplitude: float, frequency: float = 0.7, dwell: float = 0.5):
    """dH(t) of the sine with dwell (rad), t from the start of steer (s); 0 outside."""
    t = np.asarray(t, dtype=float)
    w, T = 2.0 * math.pi * frequency, 1.0 / frequency
    out = np.where((t >= 0.0) & (t < 0.75 * T), amplitude * np.sin(w * t), 0.0)
    out = np.where((t >= 0.75 * T) & (t < 0.75 * T + dwell), -amplitude, out)
    back = (t >= 0.75 * T + dwell) & (t < T + dwell)
    return np.where(back, amplitude * np.sin(w * (t - dwell)), out)


def amplitude_series(A: float, start_factor: float = 1.5, factor_step: float = 0.5,
                     end_factor: float = 6.5, end_angle: float = 270.0 * DEG,
                     max_angle: float = 300.0 * DEG) -> list[float]:
    """The run amplitudes (rad): start_factor A in factor_step A steps up to the greater of
    end_factor A and end_angle; a step beyond max_angle is run at max_angle and is the last."""
    final = max(end_factor * A, end_angle)
    out, k = [], 0
    while True:
        a = (start_factor + k * factor_step) * A
        if a >= max_angle - 1e-12:
            out.append(max_angle)
            return out
        out.append(a)
        if a >= final - 1e-9 * final:
            return out
        k += 1


# ----------------------------------------------------------------------------------------------
# data processing and KPIs
# ----------------------------------------------------------------------------------------------

def lowpass(x: np.ndarray, dt: float, cutoff_hz: float, order: int = 6) -> np.ndarray:
    """Phaseless Butterworth: order-`order` filter forwards and backwards (2 x order poles)."""
    from scipy.signal import butter, sosfiltfilt

    sos = butter(order, cutoff_hz, fs=1.0 / dt, output='sos')
    return sosfiltfilt(sos, np.asarray(x, dtype=float))


def _crossing(t, y, level, i0: int = 0) -> Optional[float]:
    """First instant from index i0 on at which y reaches level (rising), interpolated."""
    above = np.nonzero(y[i0:] >= level)[0]
    if above.size == 0:
        return None
    i = i0 + int(above[0])
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (t[i] - t[i - 1]) * (level - y[i - 1]) / (y[i] - y[i - 1]))


def _uniform_dt(t: np.ndarray) -> float:
    dt = np.diff(t)
    if dt.size < 10 or np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean():
        raise SineWithDwellError('sine with dwell: the series must be sampled uniformly')
    return float(dt.mean())


def process(series: Series, o: dict) -> dict[str, Any]:
    """Filter, zero and time a sine-with-dwell series; returns the processed signals and the
    instants (s): rate_start, bos, cos, peak_time, and the first steer's sign."""
    t = np.asarray(series.t, dtype=float)
    dt = _uniform_dt(t)
    sw, r, ay = (np.asarray(a, dtype=float) for a in (series.steering_wheel_angle,
                                                      series.yaw_rate,
                                                      series.lateral_acceleration))
    if o['filter']:
        sw = lowpass(sw, dt, o['steering_cutoff_hz'], o['filter_order'])
        r = lowpass(r, dt, o['response_cutoff_hz'], o['filter_order'])
        ay = lowpass(ay, dt, o['response_cutoff_hz'], o['filter_order'])
    rate = np.gradient(sw, dt)
    n_avg = max(1, int(round(o['rate_average'] / dt)))
    rate = np.convolve(rate, np.ones(n_avg) / n_avg, mode='same')
    fast = np.abs(rate) > o['rate_threshold']
    n_hold = max(1, int(round(o['rate_hold'] / dt)))
    run = np.convolve(fast.astype(int), np.ones(n_hold, dtype=int), mode='valid')
    starts = np.nonzero(run == n_hold)[0]
    if starts.size == 0:
        raise SineWithDwellError('sine with dwell: the steering-wheel rate never exceeds '
                                 f'{o["rate_threshold"] / DEG:g} deg/s for '
                                 f'{o["rate_hold"]:g} s')
    i_rate = int(starts[0])
    zero = (t >= t[i_rate] - 1.0) & (t < t[i_rate])
    if np.count_nonzero(zero) < 2:
        raise SineWithDwellError('sine with dwell: less than 1 s of data before the steer')
    sw, r, ay = sw - sw[zero].mean(), r - r[zero].mean(), ay - ay[zero].mean()
    sign = math.copysign(1.0, rate[i_rate])
    s_sw = sign * sw
    bos = _crossing(t, s_sw, o['bos_angle'], int(np.nonzero(zero)[0][0]))
    i_min = int(np.argmin(s_sw))                        # the dwell (opposite peak)
    cos_ = _crossing(t, s_sw, 0.0, i_min)
    i_rev = np.nonzero((t > (bos if bos is not None else t[-1])) & (s_sw <= 0.0))[0]
    if bos is None or cos_ is None or i_rev.size == 0:
        raise SineWithDwellError('sine with dwell: no BOS, steering reversal or COS found')
    # first local extremum of the yaw rate opposite to the first steer, after the reversal, at
    # least peak_threshold times the first (steer-direction) peak: ripples near zero are not it
    s_r = sign * r
    j = int(i_rev[0])
    first = float(np.max(s_r[:j])) if j > 0 else 0.0
    d = np.diff(s_r[j:])
    turn = j + 1 + np.nonzero((d[:-1] < 0.0) & (d[1:] >= 0.0))[0]
    turn = turn[s_r[turn] <= -o['peak_threshold'] * first]
    if turn.size == 0 or first <= 0.0:
        raise SineWithDwellError('sine with dwell: no yaw-rate peak after the steering reversal')
    i_peak = int(turn[0])
    return {'t': t, 'steering_wheel_angle': sw, 'yaw_rate': r, 'lateral_acceleration': ay,
            'sign': sign, 'rate_start': float(t[i_rate]), 'bos': bos, 'cos': cos_,
            'peak_time': float(t[i_peak]), 'peak_yaw_rate': float(r[i_peak]),
            'amplitude': float(np.max(np.abs(sw)))}


def lateral_displacement(t, ay, t0: float, t1: float) -> float:
    """Double integral of ay from t0 (velocity and displacement zero there) to t1, m
    (trapezoidal rule on the samples, the interval ends interpolated)."""
    grid = np.concatenate(([t0], t[(t > t0) & (t < t1)], [t1]))
    a = np.interp(grid, t, ay)
    v = np.concatenate(([0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(grid))))
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(grid)))


def evaluate(series: Series, **overrides) -> dict[str, Any]:
    """The sine-with-dwell KPIs of one run (see the module docstring)."""
    o = drivers.options('fmvss126-sine-with-dwell', EVALUATION, overrides)
    missing = series.missing(SIGNALS)
    if missing:
        raise SineWithDwellError(f"fmvss126-sine-with-dwell: missing signal(s) "
                                 f"{', '.join(missing)}")
    q = process(series, o)
    t, r = q['t'], q['yaw_rate']
    end = q['cos'] + 1.75
    if t[-1] < end or t[-1] < q['bos'] + o['displacement_time']:
        raise SineWithDwellError(f'sine with dwell: the series ends at {t[-1]:.3f} s, before '
                                 f'COS + 1.75 s = {end:.3f} s')
    ratio_1 = float(np.interp(q['cos'] + 1.0, t, r)) / q['peak_yaw_rate']
    ratio_175 = float(np.interp(q['cos'] + 1.75, t, r)) / q['peak_yaw_rate']
    y = q['sign'] * lateral_displacement(t, q['lateral_acceleration'], q['bos'],
                                         q['bos'] + o['displacement_time'])
    passed = abs(ratio_1) <= o['yaw_rate_ratio_1s_limit'] and \
        abs(ratio_175) <= o['yaw_rate_ratio_1_75s_limit']
    if o['displacement_limit'] is not None and o['sis_amplitude'] is not None and \
            q['amplitude'] >= o['responsiveness_factor'] * o['sis_amplitude'] * 0.999:
        passed = passed and y >= o['displacement_limit']
    return {'yaw_rate_ratio_1s': ratio_1, 'yaw_rate_ratio_1_75s': ratio_175,
            'lateral_displacement': y, 'passed': bool(passed),
            'peak_yaw_rate': q['peak_yaw_rate'], 'steering_wheel_angle_amplitude': q['amplitude'],
            'bos_time': q['bos'], 'cos_time': q['cos']}


def rising_part(series: Series) -> np.ndarray:
    """Mask of the SIS record up to its largest |ay|: past it the car is beyond its limit (the
    steering still rises, |ay| no longer does) and |ay| falling back into the regression window
    belongs to no steady state."""
    ay = np.abs(series.signal('lateral_acceleration'))
    return np.arange(len(ay)) <= int(np.argmax(ay))


def sis_amplitude_of(series: Series, window, level: float) -> float:
    """A of one SIS run: the |dH| at which the regression line of |ay| on |dH| over
    window[0] <= |ay| <= window[1] (up to the run's largest |ay|) reaches level (rad)."""
    rising = rising_part(series)
    sw = np.abs(series.signal('steering_wheel_angle'))[rising]
    ay = np.abs(series.signal('lateral_acceleration'))[rising]
    sel = (ay >= window[0]) & (ay <= window[1])
    if np.count_nonzero(sel) < 3:
        raise SineWithDwellError('slowly increasing steer: fewer than 3 points in the '
                                 'regression window')
    slope, intercept = np.polyfit(sw[sel], ay[sel], 1)
    return float((level - intercept) / slope)


# ----------------------------------------------------------------------------------------------
# procedure
# ----------------------------------------------------------------------------------------------

def slowly_increasing_steer(params: Params, direction: str, o: dict) -> drivers.Run:
    """80 km/h held, dH rising at sis_rate (after 1 s straight) until |ay| >= sis_end, the
    command reaching the steering lock, or the model flagging the car (above its critical
    speed, diverged), whichever comes first."""
    sign = drivers.direction_sign(direction)
    v, rate, dt = o['speed'], o['sis_rate'], 0.01
    lock = params.steering.max_wheel_angle

    def driver(t, y):
        if abs(y[model.Y_LAT_ACC]) >= o['sis_end'] or int(y[model.Y_STATUS]) & (
                model.STATUS_ABOVE_CRITICAL_SPEED | model.STATUS_DIVERGED):
            return None
        angle = rate * max(t + dt - 1.0, 0.0)
        if angle > lock:
            return None
        return drivers.Command(speed=v, steering_wheel_angle=sign * angle)
    duration = 1.0 + 2.0 * o['max_angle'] / rate
    return drivers.simulate(params, driver, duration, v, control_rate_hz=1.0 / dt)


def sis_amplitude(params: Params, o: dict) -> float:
    """A (rad): the mean of the counter-clockwise and clockwise SIS runs' |A|, to 0.1 deg.
    A run the model flags raises NoAnswer with its verdict; one that never reaches the top of
    the regression window (a low-friction road, the steering lock) raises
    NoAnswer('target_not_reached') with the largest |ay| it reaches."""
    values = []
    for d in ('left', 'right'):
        run = slowly_increasing_steer(params, d, o)
        verdict = validity.model_verdict(run.status)
        if verdict is not None:
            raise NoAnswer(*verdict, {'speed': o['speed']}, _KPIS)
        series = run.series()
        _sis_covers_window(series, params, d, o)
        values.append(sis_amplitude_of(series, o['sis_window'], o['sis_level']))
    return round(float(np.mean(np.abs(values))) / DEG, 1) * DEG


def _sis_covers_window(series: Series, params: Params, direction: str, o: dict) -> None:
    """A car whose SIS never reaches the top of the regression window (a low-friction road)
    has no linear-range fit to read A from: say so (the fit over its saturating points gives an
    A whose sine with dwell is too small to be evaluated, an unrelated-looking error)."""
    ay = np.abs(series.signal('lateral_acceleration'))
    i = int(np.argmax(ay))
    if ay[i] >= o['sis_window'][1]:
        return
    sw = abs(series.signal('steering_wheel_angle')[i])
    raise NoAnswer(validity.TARGET_NOT_REACHED,
                   f'the slowly increasing steer ({direction}) peaks at |ay| = {ay[i] / G:.3f} g '
                   f'({ay[i]:.3g} m/s^2, at dH = {sw / DEG:.1f} '
                   f'deg, road.friction {params.road.friction:g}, steering lock '
                   f'{params.steering.max_wheel_angle / DEG:.4g} deg), below the top of its '
                   f"regression window {o['sis_window'][1] / G:.3f} g (sis_window) and the {o['sis_end'] / G:.3g} g "
                   f"it steers to (sis_end): no linear fit gives A, the dH of "
                   f"{o['sis_level'] / G:.3g} g", run={'speed': o['speed']}, kpis=_KPIS)


def sine_with_dwell_run(params: Params, direction: str, amplitude: float, o: dict
                        ) -> drivers.Run:
    """One sine-with-dwell run: lead_time straight at speed, the steer, after_time after COS;
    coasting from the start of steer (the first step whose command is the sine's)."""
    h = 1.0 / params.simulation.physics_rate_hz
    T = 1.0 / o['frequency']
    n = int(round((o['lead_time'] + T + o['dwell'] + o['after_time']) / h))
    t_end = (np.arange(n) + 1) * h                   # each step's command: its end's angle
    tau = t_end - o['lead_time']
    sw = drivers.direction_sign(direction) * sine_with_dwell(tau, amplitude, o['frequency'],
                                                             o['dwell'])
    return drivers.run_profile(params, sw, np.full(n, o['speed']),
                               coast_from=int(np.argmax(tau > 0.0)))


_KPIS = ('yaw_rate_ratio_1s', 'yaw_rate_ratio_1_75s', 'lateral_displacement', 'passed',
         'peak_yaw_rate', 'steering_wheel_angle_amplitude', 'bos_time', 'cos_time')


def simulate(params: Params, direction: str, **overrides) -> list[TestRun]:
    name = 'fmvss126-sine-with-dwell'
    drivers.direction_sign(direction)
    o = drivers.options(name, DEFAULTS, overrides)
    A = o['amplitude'] if o['amplitude'] is not None else sis_amplitude(params, o)
    limit = o['displacement_limit']
    if limit is None:
        limit = 1.83 if params.vehicle.mass <= 3500.0 else 1.52
    ev = {k: o[k] for k in EVALUATION}
    ev.update(displacement_limit=limit, sis_amplitude=A)
    out: list[TestRun] = []
    series_ = amplitude_series(A, o['start_factor'], o['factor_step'], o['end_factor'],
                               o['end_angle'], o['max_angle'])
    last = series_[-1]
    for Ak in series_:
        ident = {'speed': o['speed'], 'amplitude': Ak, 'amplitude_factor': Ak / A,
                 'sis_amplitude': A}
        try:
            run = sine_with_dwell_run(params, direction, Ak, o)
        except NoAnswer as exc:
            if not out or exc.status != validity.INPUT_LIMITED:
                raise
            # the series goes on to larger amplitudes, which the lock limits all the more
            out.append(TestRun(name, '', direction, ident, validity.void(_KPIS), None,
                               {}, exc.status, f'the series stops at A_k = {Ak / DEG:.4g} deg '
                               f'({Ak / A:g} A), short of the {last / DEG:.4g} deg it goes on '
                               f'to: {exc.message}'))
            break
        series = run.series()
        verdict = validity.model_verdict(run.status)
        if verdict is not None:        # no yaw-rate peak or COS to evaluate on such a run
            out.append(TestRun(name, '', direction, ident, validity.void(_KPIS), series,
                               {'status': run.status, **run.recording()}, *verdict))
            continue
        kp = evaluate(series, **ev)
        out.append(TestRun(name, '', direction, ident, kp, series,
                           {'status': run.status, 'evaluation': dict(ev), **run.recording()}))
    return out


TESTS = (StandardTest('fmvss126-sine-with-dwell', STANDARD,
                      'ESC sine with dwell (0.7 Hz, 500 ms dwell) after the slowly increasing '
                      'steer', SIGNALS, DEFAULTS, simulate, evaluate),)
