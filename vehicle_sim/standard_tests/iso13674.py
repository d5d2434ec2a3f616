"""ISO 13674-1:2023 on-centre handling, weave test: input, procedure, KPIs.

Procedure (Norman, SAE 840069, as ISO 13674-1 takes it over; shared/reference/MANEUVERS_AND_KPIS.md
section 4.1): straight running at `speed` (100 km/h), sinusoidal steering-wheel angle at
`frequency` (0.2 Hz) whose amplitude gives a peak lateral acceleration of `lateral_acceleration`
(2 m/s² ≈ 0.2 g) in the measured periods (found on the car by search.converge on whole weave
runs: `weave_amplitude`; a car that cannot reach it is target_not_reached, one above its
critical speed unstable); `settle_cycles` (1) periods to settle, then `cycles` (2) measured
periods.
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

from ..constants import G, KMH
from ..maneuvers import Sine
from ..params import Params
from . import kpis, search, validity
from .catalogue import Series, StandardTest, TestRun
from .simulate import OpenLoop, direction_sign, options, simulate
from .validity import NoAnswer

STANDARD = 'ISO 13674-1:2023'
SIGNALS = ('steering_wheel_angle', 'steering_wheel_torque', 'yaw_rate', 'lateral_acceleration')
DEFAULTS = {'speed': 100.0 * KMH, 'frequency': 0.2, 'lateral_acceleration': 2.0,
            'amplitude': None, 'settle_cycles': 1, 'cycles': 2, 'start_time': 1.0,
            'fit_half_width': 0.03 * G}
EVALUATION = ('frequency', 'settle_cycles', 'cycles', 'fit_half_width')


def measured(series: Series, frequency: float, settle_cycles: float, cycles: float
             ) -> np.ndarray:
    """Mask of the measured periods: from the input's start + settle_cycles periods on."""
    d = np.abs(series.signal('steering_wheel_angle'))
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
    d, mh = series.signal('steering_wheel_angle')[sel], series.signal('steering_wheel_torque')[sel]
    ay, r = series.signal('lateral_acceleration')[sel], series.signal('yaw_rate')[sel]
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


def _profile(o: dict, amplitude: float) -> tuple[Sine, float]:
    n = o['settle_cycles'] + o['cycles']
    profile = Sine(amplitude, o['frequency'], o['start_time'], n)
    return profile, o['start_time'] + n / o['frequency'] + 0.5


def _peak_lateral_acceleration(series: Series, o: dict) -> float:
    sel = measured(series, o['frequency'], o['settle_cycles'], o['cycles'])
    return float(np.max(np.abs(series.signal('lateral_acceleration')[sel])))


PROBE = 0.01      # rad: the small weave whose peak gives the linear first guess


def _weave(params: Params, o: dict, amplitude: float) -> tuple[OpenLoop, Series]:
    """The weave run of steering-wheel amplitude `amplitude` (rad, signed)."""
    profile, duration = _profile(o, amplitude)
    run = OpenLoop(o['speed'], duration, profile)
    return run, simulate(params, run)


def _no_verdict(series: Series, where: dict) -> None:
    """NoAnswer where the model flags the run (above the critical speed, diverged): such a
    car has no periodic steady state to measure a loop on."""
    verdict = validity.model_verdict(validity.series_bits(series))
    if verdict is not None:
        raise NoAnswer(*verdict, where)


def weave_amplitude(params: Params, o: dict, sign: float) -> float:
    """The steering-wheel amplitude (rad, > 0, within the steering lock) whose weave has the
    peak |ay| of the measured periods (the KPI lateral_acceleration_amplitude, the standard's
    "peak lateral acceleration") equal to o['lateral_acceleration'], to 1e-9 (0.5 % at most):
    search.converge on whole weave runs in the requested direction, the first guess from a
    small probe weave (so a linear car meets the target on its first run). Not a steady
    state's gain: at 0.2 Hz the yaw and sideslip lag and the peak differs from it (a few
    per cent on the simple steering level). A car that cannot reach the target raises
    NoAnswer('target_not_reached') with the largest peak it reaches; one the model flags,
    NoAnswer with the model's verdict."""
    where = {'speed': o['speed'], 'frequency': o['frequency']}
    target = o['lateral_acceleration']
    _, series = _weave(params, o, sign * PROBE)
    _no_verdict(series, where)
    gain = _peak_lateral_acceleration(series, o) / PROBE

    def measure(a: float) -> tuple[float, bool]:
        _, series = _weave(params, o, sign * a)
        peak = _peak_lateral_acceleration(series, o)
        valid = validity.model_verdict(validity.series_bits(series)) is None
        return peak, valid and math.isfinite(peak)

    return search.converge(measure, target, target / gain if gain > 0.0 else PROBE,
                           params.steering.max_wheel_angle,
                           f"the weave's peak lateral acceleration at {o['frequency']:g} Hz",
                           f"at {o['speed'] * 3.6:.4g} km/h", where)


def simulate_weave(params: Params, direction: str, **overrides) -> list[TestRun]:
    o = options('iso13674-weave', DEFAULTS, overrides)
    sign = direction_sign(direction)
    a = o['amplitude']
    a = float(a) if a is not None else weave_amplitude(params, o, sign)
    run, series = _weave(params, o, sign * a)
    ident = {'speed': o['speed'], 'frequency': o['frequency'], 'amplitude': abs(a),
             'lateral_acceleration': o['lateral_acceleration']}
    _no_verdict(series, ident)
    kp, extra = evaluate_weave(series, _extra=True, **{k: o[k] for k in EVALUATION})
    extra.update(open_loop=run)
    return [TestRun('iso13674-weave', '', direction, ident, kp, series, extra)]


def _evaluate(series: Series, _extra: bool = False, **overrides):
    o = options('iso13674-weave', DEFAULTS, overrides)
    return evaluate_weave(series, _extra=_extra, **{k: o[k] for k in EVALUATION})


def _details(series: Series, **overrides):
    return _evaluate(series, _extra=True, **overrides)


TESTS = (StandardTest('iso13674-weave', STANDARD, 'on-centre handling, weave test', SIGNALS,
                      DEFAULTS, simulate_weave, _evaluate, _details),)
