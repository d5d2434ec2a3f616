"""ISO 17288-1:2011 steering release and ISO 17288-2:2011 steering pulse, free control (hands off).

Procedures (MANEUVERS_AND_KPIS.md section 5; the standards' texts were not readable, so the
levels are choices, documented in docs/standard_tests_closed_loop.md and all options):
* iso17288-release  100 km/h; the curvature-holding driver of drivers.py holds a steady circle
  at `lateral_acceleration` (default 4 m/s^2, the top of the linear range) for hold_time, then
  lets go of the wheel (torque mode, 0 N m) and the car runs free for release_time.
* iso17288-pulse    100 km/h straight; a half-sine steering-wheel angle pulse of pulse_width
  (default 0.3 s) and `amplitude` (default: the steady dH of the release test's circle), then
  hands off at the end of the pulse.
Both run with the steering system's dynamics (simple or complex level; at the analytic level
free control has no steering-wheel dynamics and the KPIs say little).

KPIs, from the release instant t_r on (yaw rate psi', steering-wheel angle dH; evaluating a
recording, t_r is the option release_time_instant, or the sample after which the driver
torque stays below release_torque = 0.05 N m):
* yaw_rate_overshoot       release: -(first psi' extremum of the opposite sign) / psi'(t_r);
                           pulse: the same relative to the pulse's yaw-rate peak. 0 if psi'
                           does not change sign (fraction).
* damping_ratio            from the logarithmic decrement of the successive opposite-sign
                           extrema of psi' after t_r: per half cycle L = ln|x_1/x_n| / (n-1),
                           decrement D = 2 L, zeta = D / sqrt(4 pi^2 + D^2); None with fewer
                           than two extrema (no oscillation).
* yaw_rate_log_decrement   that decrement D per cycle (None likewise).
* yaw_rate_frequency       damped frequency, Hz: half the inverse of the mean spacing of those
                           extrema.
* residual_yaw_rate        |psi'| at t_r + residual_time (3 s, QC/T 480's returnability), rad/s.
* time_to_centre           release: first instant dH crosses zero after t_r, minus t_r (s);
                           None if it does not, and for the pulse (which ends on centre).
* steering_wheel_angle_overshoot  as yaw_rate_overshoot, for dH (release: relative to dH(t_r)).
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from ..constants import KMH
from ..params import Params
from . import drivers, validity
from .catalogue import Series, StandardTest, TestRun
from .validity import NoAnswer

STANDARDS = {'iso17288-release': 'ISO 17288-1:2011', 'iso17288-pulse': 'ISO 17288-2:2011'}
SIGNALS = ('steering_wheel_angle', 'yaw_rate')

EVALUATION = {'release_time_instant': None, 'release_torque': 0.05, 'residual_time': 3.0,
              'peak_floor': 1e-3}
COMMON = {**EVALUATION, 'speed': 100.0 * KMH, 'lateral_acceleration': 4.0, 'hold_time': 8.0,
          'release_time': 6.0, 'integral_gain': 2.0, 'curvature_tolerance': 0.02}
DEFAULTS = {'iso17288-release': dict(COMMON),
            'iso17288-pulse': {**COMMON, 'amplitude': None, 'pulse_width': 0.3,
                               'lead_time': 1.0}}


def extrema(t: np.ndarray, x: np.ndarray, t0: float, floor: float) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """Times and values of the local extrema of x after t0 whose magnitude exceeds floor,
    each refined by a parabola through the sample and its neighbours; successive extrema of
    the same sign (ripples) are merged, keeping the larger."""
    i = np.nonzero(t > t0)[0]
    if i.size < 3:
        return np.array([]), np.array([])
    xs = x[i]
    d = np.diff(xs)
    k = np.nonzero(((d[:-1] > 0.0) & (d[1:] <= 0.0)) | ((d[:-1] < 0.0) & (d[1:] >= 0.0)))[0] + 1
    times: list[float] = []
    values: list[float] = []
    for j in k:
        y0, y1, y2 = xs[j - 1], xs[j], xs[j + 1]
        if abs(y1) <= floor:
            continue
        den = y0 - 2.0 * y1 + y2
        s = 0.5 * (y0 - y2) / den if den != 0.0 else 0.0
        tj = t[i[j]] + s * (t[i[j] + 1] - t[i[j]])
        vj = y1 - 0.25 * (y0 - y2) * s
        if values and math.copysign(1.0, vj) == math.copysign(1.0, values[-1]):
            if abs(vj) > abs(values[-1]):
                times[-1], values[-1] = tj, vj
            continue
        times.append(tj)
        values.append(vj)
    return np.array(times), np.array(values)


def log_decrement(values: np.ndarray) -> Optional[float]:
    """Logarithmic decrement per full cycle from successive opposite-sign extrema (None with
    fewer than two)."""
    if len(values) < 2:
        return None
    return 2.0 * math.log(abs(values[0] / values[-1])) / (len(values) - 1)


def damping_ratio_of(decrement: Optional[float]) -> Optional[float]:
    """zeta = D / sqrt(4 pi^2 + D^2) from the logarithmic decrement D per cycle."""
    return None if decrement is None else decrement / math.sqrt(4.0 * math.pi ** 2
                                                                + decrement ** 2)


def _overshoot(times, values, reference: float, after: float) -> float:
    opposite = [v for tt, v in zip(times, values) if tt > after and v * reference < 0.0]
    return float(-opposite[0] / reference) if opposite else 0.0


def _crossing_after(t, x, t0) -> Optional[float]:
    i = np.nonzero(t >= t0)[0]
    if i.size < 2:
        return None
    s = np.sign(x[i[0]])
    j = np.nonzero(np.sign(x[i]) != s)[0]
    if s == 0.0 or j.size == 0:
        return None
    k = i[j[0]]
    return float(t[k - 1] + (t[k] - t[k - 1]) * x[k - 1] / (x[k - 1] - x[k]))


def free_oscillation(series: Series, t_release: float, residual_time: float = 3.0,
                     peak_floor: float = 1e-3, pulse: bool = False) -> dict[str, Any]:
    """The free-control KPIs of a series released at t_release (see the module docstring);
    extrema below peak_floor times the reference yaw rate are ignored."""
    t = np.asarray(series.t, dtype=float)
    r = np.asarray(series.yaw_rate, dtype=float)
    sw = np.asarray(series.steering_wheel_angle, dtype=float)
    if not t[0] <= t_release < t[-1]:
        raise ValueError(f'release instant {t_release:g} s is outside the series '
                         f'({t[0]:g}..{t[-1]:g} s)')
    if t[-1] < t_release + residual_time:
        raise ValueError(f'the series ends {t[-1] - t_release:.3f} s after the release, before '
                         f'residual_time = {residual_time:g} s')
    if pulse:
        i_ref = int(np.argmax(np.abs(r)))
        r_ref, t_ref = float(r[i_ref]), float(t[i_ref])
        j_ref = int(np.argmax(np.abs(sw)))
        sw_ref, t_sw_ref = float(sw[j_ref]), float(t[j_ref])
    else:
        r_ref, t_ref = float(np.interp(t_release, t, r)), t_release
        sw_ref, t_sw_ref = float(np.interp(t_release, t, sw)), t_release
    if r_ref == 0.0:
        raise ValueError('the yaw rate is zero at the reference instant: nothing to release')
    tr, vr = extrema(t, r, max(t_ref, t_release), peak_floor * abs(r_ref))
    tw, vw = extrema(t, sw, max(t_sw_ref, t_release), peak_floor * abs(sw_ref))
    # damping and frequency from the free oscillation: the extrema from the first opposite one
    first = np.nonzero(vr * r_ref < 0.0)[0]
    osc_t, osc_v = (tr[first[0]:], vr[first[0]:]) if first.size else (tr[:0], vr[:0])
    decrement = log_decrement(osc_v)
    frequency = None
    if len(osc_t) >= 2:
        frequency = 1.0 / (2.0 * float(np.mean(np.diff(osc_t))))
    centre = None if pulse else _crossing_after(t, sw, t_release)
    return {
        'yaw_rate_overshoot': _overshoot(tr, vr, r_ref, t_ref),
        'yaw_rate_log_decrement': decrement,
        'damping_ratio': damping_ratio_of(decrement),
        'yaw_rate_frequency': frequency,
        'residual_yaw_rate': float(abs(np.interp(t_release + residual_time, t, r))),
        'time_to_centre': None if centre is None else centre - t_release,
        'steering_wheel_angle_overshoot': _overshoot(tw, vw, sw_ref, t_sw_ref)
        if sw_ref != 0.0 else 0.0,
        'yaw_rate_at_release': r_ref if not pulse else float(np.interp(t_release, t, r)),
    }


# ----------------------------------------------------------------------------------------------
# procedures
# ----------------------------------------------------------------------------------------------

def _hold(params: Params, direction: str, o: dict):
    """The curvature-holding driver for the steady circle at o['lateral_acceleration']."""
    sign = drivers.direction_sign(direction)
    kappa = sign * o['lateral_acceleration'] / o['speed'] ** 2
    return drivers.CurvatureHold(lambda t: kappa, lambda t: o['speed'], params.steering.ratio,
                                 params.wheelbase, o['integral_gain'])


def held_circle(run: drivers.Run, o: dict, t_hold: float, where: dict) -> int:
    """The index of the sample at t_hold (the end of the steady circle), after checking the
    circle was held: NoAnswer with the model's verdict where the model flags the run (above
    the critical speed, diverged, flutter), NoAnswer('target_not_reached') where at t_hold
    the path curvature yaw_rate / v is more than curvature_tolerance off the circle's or the
    driver sat at the steering lock (the car cannot corner at that lateral acceleration at
    that speed: the message gives the most it reached)."""
    verdict = validity.model_verdict(run.status)
    if verdict is not None:
        raise NoAnswer(*verdict, where)
    i = int(np.searchsorted(run.t, t_hold - 1e-9))
    i = min(i, len(run.t) - 1)
    v = run.signal('speed')[i]
    kappa = o['lateral_acceleration'] / o['speed'] ** 2
    off = abs(abs(run.signal('yaw_rate')[i]) / v - kappa) / kappa if v > 0.0 else math.inf
    locked = run.saturated_time()
    if off > o['curvature_tolerance'] or locked > 0.0:
        most = float(np.max(np.abs(run.signal('lateral_acceleration')[:i + 1])))
        raise NoAnswer(validity.TARGET_NOT_REACHED,
                       f"the car cannot hold the circle of ay = {o['lateral_acceleration']:g} "
                       f"m/s^2 at {o['speed'] * 3.6:.4g} km/h: after {t_hold:g} s its path "
                       f'curvature is {100.0 * off:.3g} % off the circle\'s (tolerance '
                       f"{100.0 * o['curvature_tolerance']:g} %)"
                       + (f', the driver at the steering lock for {locked:.3g} s' if locked
                          else '') + f'; |ay| reaches at most {most:.3g} m/s^2', where)
    return i


def simulate_release(params: Params, direction: str, **overrides) -> list[TestRun]:
    name = 'iso17288-release'
    o = drivers.options(name, DEFAULTS[name], overrides)
    t_r = o['hold_time']
    driver = drivers.Released(_hold(params, direction, o), t_r)
    run = drivers.simulate(params, driver, t_r + o['release_time'], o['speed'])
    held_circle(run, o, t_r, {'speed': o['speed'],
                              'lateral_acceleration': o['lateral_acceleration']})
    series = run.series()
    kp = free_oscillation(series, t_r, o['residual_time'], o['peak_floor'])
    kp['lateral_acceleration_at_release'] = float(np.interp(
        t_r, series.t, series.signal('lateral_acceleration')))
    return [TestRun(name, '', direction, {'speed': o['speed'],
                                          'lateral_acceleration': o['lateral_acceleration']},
                    kp, series, {'release_time': t_r, 'status': run.status,
                                 'evaluation': _evaluation(o, t_r), **run.recording()})]


def _evaluation(o: dict, t_release: float) -> dict:
    """The options that evaluate a recording of the run to its KPIs (the release instant)."""
    return {**{k: o[k] for k in EVALUATION}, 'release_time_instant': t_release}


def pulse_amplitude(params: Params, o: dict) -> float:
    """The steady steering-wheel angle of the circle at o['lateral_acceleration'] (rad), the
    curvature-holding driver's after hold_time (held_circle: it must have held the circle)."""
    run = drivers.simulate(params, _hold(params, 'left', o), o['hold_time'], o['speed'],
                           log_rate_hz=100.0)
    held_circle(run, o, o['hold_time'], {'speed': o['speed']})
    return float(run.signal('steering_wheel_angle')[-1])


def simulate_pulse(params: Params, direction: str, **overrides) -> list[TestRun]:
    name = 'iso17288-pulse'
    o = drivers.options(name, DEFAULTS[name], overrides)
    sign = drivers.direction_sign(direction)
    A = o['amplitude'] if o['amplitude'] is not None else pulse_amplitude(params, o)
    h = 1.0 / params.simulation.physics_rate_hz
    n_lead, n_pulse = int(round(o['lead_time'] / h)), int(round(o['pulse_width'] / h))
    n = n_lead + n_pulse + int(round(o['release_time'] / h))
    tau = (np.arange(n) + 1 - n_lead) * h              # each step's command: its end's angle
    on = (tau > 0.0) & (tau < o['pulse_width'])
    sw = np.where(on, sign * abs(A) * np.sin(math.pi * tau / o['pulse_width']), 0.0)
    run = drivers.run_profile(params, sw, np.full(n, o['speed']), torque_from=n_lead + n_pulse)
    verdict = validity.model_verdict(run.status)
    if verdict is not None:           # no free oscillation to measure on such a car
        raise NoAnswer(*verdict, {'speed': o['speed'], 'amplitude': sign * abs(A)})
    series = run.series()
    t_r = (n_lead + n_pulse) * h
    kp = free_oscillation(series, t_r, o['residual_time'], o['peak_floor'], pulse=True)
    return [TestRun(name, '', direction, {'speed': o['speed'], 'amplitude': sign * abs(A),
                                          'pulse_width': o['pulse_width']},
                    kp, series, {'release_time': t_r, 'status': run.status,
                                 'evaluation': _evaluation(o, t_r), **run.recording()})]


def release_instant(series: Series, release_torque: float) -> Optional[float]:
    """The instant the wheel was let go: the sample after the last one with |MH| above
    release_torque (N m) (its output is the last of the held wheel), if the driver torque
    stays below it from there to the end."""
    if series.steering_wheel_torque is None:
        return None
    held = np.nonzero(np.abs(series.steering_wheel_torque) > release_torque)[0]
    if held.size == 0 or held[-1] + 1 >= len(series.t):
        return None
    return float(series.t[held[-1]])


def _evaluator(test: str):
    def evaluate(series: Series, **overrides) -> dict[str, Any]:
        o = drivers.options(test, EVALUATION, overrides)
        missing = series.missing(SIGNALS)
        if missing:
            raise ValueError(f"{test}: missing signal(s) {', '.join(missing)}")
        t_r = o['release_time_instant']
        if t_r is None:
            t_r = release_instant(series, o['release_torque'])
        if t_r is None:
            raise ValueError(f'{test}: no release found: give the option release_time_instant '
                             '(s, the log time at which the wheel was let go) or a '
                             'steering_wheel_torque signal that falls to 0')
        return free_oscillation(series, t_r, o['residual_time'], o['peak_floor'],
                                pulse=test == 'iso17288-pulse')
    return evaluate


TESTS = (
    StandardTest('iso17288-release', STANDARDS['iso17288-release'],
                 'free-steer behaviour: steering release from steady cornering', SIGNALS,
                 DEFAULTS['iso17288-release'], simulate_release, _evaluator('iso17288-release')),
    StandardTest('iso17288-pulse', STANDARDS['iso17288-pulse'],
                 'free-steer behaviour: steering pulse, then hands off', SIGNALS,
                 DEFAULTS['iso17288-pulse'], simulate_pulse, _evaluator('iso17288-pulse')),
)
