"""ISO 13674-1:2023 on-centre handling, weave test: input, procedure, KPIs.

Procedure (Norman, SAE 840069, as ISO 13674-1 takes it over; shared/reference/MANEUVERS_AND_KPIS.md
section 4.1): straight running at `speed` (100 km/h), sinusoidal steering-wheel angle at
`frequency` (0.2 Hz) whose amplitude gives a peak lateral acceleration of `lateral_acceleration`
(2 m/s² ≈ 0.2 g) in the periodic steady state (found on the car by rescaling the amplitude on
whole runs: exact for the linear levels after one rescale, a second one for friction and
nonlinear tyres); `settle_cycles` (1) periods to settle, then `cycles` (2) measured periods.
Only the measured periods are evaluated; their loops are split into the branch where the
abscissa rises and the one where it falls (kpis.branches).

KPIs (SI; the report shows N m/g, g/100deg, deg):
torque_at_0g            N m        half the width of the MH-ay loop at ay = 0 (friction and lag)
torque_gradient_0g      N m/(m/s²) dMH/day at ay = 0: lines fitted to each branch within
                                   ± fit_half_width (0.03 g), mean of the two slopes
torque_at_0_1g          N m        MH at ay = ±0.1 g (mean of the branches, mean of ± with sign)
torque_gradient_0_1g    N m/(m/s²) dMH/day at ay = ±0.1 g, as at 0 g
lateral_acceleration_at_0nm  m/s²  half the width of the ay-MH loop at MH = 0
steering_sensitivity    (m/s²)/rad day/dδH at ay = 0 (branch lines within ± fit_half_width)
angle_hysteresis        rad        width of the δH-ay loop at ay = 0
steering_stiffness      N m/rad    dMH/dδH at δH = 0 (branch lines within ± 10 % of the δH
                                   amplitude)
torque_hysteresis       N m        width of the MH-δH loop at δH = 0
torque_deadband         rad        width of the δH-MH loop at MH = 0
yaw_rate_phase          rad        phase of ψ̇ against δH at the test frequency (lag negative)
yaw_rate_time_lag       s          -yaw_rate_phase / (2 pi f)
lateral_acceleration_amplitude, steering_wheel_angle_amplitude: the test condition reached.
"""
from __future__ import annotations

import math

import numpy as np

from ..params import Params
from . import kpis
from .catalogue import Series, StandardTest, TestRun
from .iso7401 import SineInput
from .simulate import OpenLoop, direction_sign, options, simulate, steady_lateral_acceleration_gain

STANDARD = 'ISO 13674-1:2023'
G = 9.80665
SIGNALS = ('steering_wheel_angle', 'steering_wheel_torque', 'yaw_rate', 'lateral_acceleration')
DEFAULTS = {'speed': 100.0 / 3.6, 'frequency': 0.2, 'lateral_acceleration': 2.0,
            'amplitude': None, 'settle_cycles': 1, 'cycles': 2, 'start_time': 1.0,
            'fit_half_width': 0.03 * G}
EVALUATION = ('frequency', 'settle_cycles', 'cycles', 'fit_half_width')


def measured(series: Series, frequency: float, settle_cycles: float, cycles: float
             ) -> np.ndarray:
    """Mask of the measured periods: from the input's start + settle_cycles periods on."""
    d = np.abs(series.steering_wheel_angle)
    start = series.t[np.nonzero(d > 1e-3 * d.max())[0][0]]
    # the first sample above 0.1 % lies within asin(1e-3)/(2 pi f) of the sine's start
    start -= math.asin(1e-3) / (2.0 * math.pi * frequency)
    a = start + settle_cycles / frequency
    return (series.t >= a) & (series.t <= a + cycles / frequency)


def evaluate_weave(series: Series, frequency: float = 0.2, settle_cycles: float = 1,
                   cycles: float = 2, fit_half_width: float = 0.03 * G, _extra: bool = False):
    """The weave KPIs of the measured periods of a recorded or simulated run."""
    sel = measured(series, frequency, settle_cycles, cycles)
    t = series.t[sel]
    d, mh = series.steering_wheel_angle[sel], series.steering_wheel_torque[sel]
    ay, r = series.lateral_acceleration[sel], series.yaw_rate[sel]
    a01 = 0.1 * G
    out = {
        'torque_at_0g': 0.5 * kpis.loop_width(ay, mh, 0.0),
        'torque_gradient_0g': kpis.branch_gradient(ay, mh, 0.0, fit_half_width),
        'torque_at_0_1g': 0.5 * (kpis.loop_value(ay, mh, a01) - kpis.loop_value(ay, mh, -a01)),
        'torque_gradient_0_1g': 0.5 * (kpis.branch_gradient(ay, mh, a01, fit_half_width)
                                       + kpis.branch_gradient(ay, mh, -a01, fit_half_width)),
        'lateral_acceleration_at_0nm': 0.5 * kpis.loop_width(mh, ay, 0.0),
        'steering_sensitivity': 1.0 / kpis.branch_gradient(ay, d, 0.0, fit_half_width),
        'angle_hysteresis': kpis.loop_width(ay, d, 0.0),
        'steering_stiffness': kpis.branch_gradient(d, mh, 0.0, 0.1 * np.max(np.abs(d))),
        'torque_hysteresis': kpis.loop_width(d, mh, 0.0),
        'torque_deadband': kpis.loop_width(mh, d, 0.0),
    }
    H = kpis.sine_response(t, d, r, frequency)
    out['yaw_rate_phase'] = float(np.angle(H))
    out['yaw_rate_time_lag'] = -out['yaw_rate_phase'] / (2.0 * math.pi * frequency)
    out['lateral_acceleration_amplitude'] = float(np.max(np.abs(ay)))
    out['steering_wheel_angle_amplitude'] = float(np.max(np.abs(d)))
    return (out, {'measured_mask': sel}) if _extra else out


def _profile(o: dict, amplitude: float) -> tuple[SineInput, float]:
    n = o['settle_cycles'] + o['cycles']
    profile = SineInput(amplitude, o['frequency'], o['start_time'], n)
    return profile, o['start_time'] + n / o['frequency'] + 0.5


def _peak_lateral_acceleration(series: Series, o: dict) -> float:
    sel = measured(series, o['frequency'], o['settle_cycles'], o['cycles'])
    return float(np.max(np.abs(series.lateral_acceleration[sel])))


def simulate_weave(params: Params, direction: str, **overrides) -> list[TestRun]:
    o = options('iso13674-weave', DEFAULTS, overrides)
    sign = direction_sign(direction)
    if o['amplitude'] is not None:
        a = float(o['amplitude'])
        profile, duration = _profile(o, sign * a)
        run = OpenLoop(o['speed'], duration, profile)
        series = simulate(params, run)
    else:
        # rescale the amplitude until the measured peak is the target (secant on whole runs)
        target = o['lateral_acceleration']
        a = target / steady_lateral_acceleration_gain(params, o['speed'])
        tried = []
        for _ in range(3):
            profile, duration = _profile(o, sign * a)
            run = OpenLoop(o['speed'], duration, profile)
            series = simulate(params, run)
            peak = _peak_lateral_acceleration(series, o)
            tried.append((a, peak))
            if abs(peak - target) <= 1e-6 * target:
                break
            if len(tried) == 1:
                a *= target / peak
            else:
                (a0, p0), (a1, p1) = tried[-2], tried[-1]
                a = a1 + (target - p1) * (a1 - a0) / (p1 - p0) if p1 != p0 else a1
    kp, extra = evaluate_weave(series, _extra=True, **{k: o[k] for k in EVALUATION})
    extra.update(open_loop=run)
    return [TestRun('iso13674-weave', '', direction,
                    {'speed': o['speed'], 'frequency': o['frequency'], 'amplitude': abs(a),
                     'lateral_acceleration': o['lateral_acceleration']}, kp, series, extra)]


def _evaluate(series: Series, _extra: bool = False, **overrides):
    o = options('iso13674-weave', DEFAULTS, overrides)
    return evaluate_weave(series, _extra=_extra, **{k: o[k] for k in EVALUATION})


def _details(series: Series, **overrides):
    return _evaluate(series, _extra=True, **overrides)


TESTS = (StandardTest('iso13674-weave', STANDARD, 'on-centre handling, weave test', SIGNALS,
                      DEFAULTS, simulate_weave, _evaluate, _details),)
