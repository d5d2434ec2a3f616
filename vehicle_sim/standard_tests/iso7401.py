"""ISO 7401:2011 lateral transient response, open-loop test methods: inputs, procedures, KPIs.

Clauses: 10 step input, 11 one-period sinusoidal input, 12 random input, 13 pulse input,
14 continuous sinusoidal input; plus the swept sine that tools use in place of 14. Sources and
how sure they are: shared/reference/MANEUVERS_AND_KPIS.md section 3; the choices where they are
unsure are in docs/standard_tests.md, each one an option below.

Common to every test here: constant speed `speed` (default 80 km/h, ISO 7401's standard speed
as most sources give it; one says 100 km/h), steering-wheel angle input whose size is chosen so
that the steady-state lateral acceleration of the same angle held would be
`lateral_acceleration` (default 4 m/s², the reference level), found on the car itself
(simulate.amplitude_for_lateral_acceleration); `amplitude` (rad) overrides it. Left turns have
positive angles; right turns are the same input mirrored.

KPIs (SI; rad, s, 1/s, m/s² per rad; gains are response / steering-wheel angle):
step:   yaw_rate_gain, lateral_acceleration_gain (steady); yaw_rate_response_time,
        lateral_acceleration_response_time (from the instant δH reaches 50 % of its final value
        to the instant the response first reaches 90 % of its steady value);
        *_peak_response_time (same origin to the first maximum above the steady value; None
        without overshoot); *_overshoot ((peak - steady) / steady, 0 without): kpis.step_kpis,
        the package's one definition of the step measures; steering_wheel_rise_time (δH 10 %
        -> 90 %); sideslip_angle_steady (rad).
frequency tests (continuous sine, random, pulse, swept sine), for yaw_rate and
lateral_acceleration: *_gain_0hz, *_resonance_frequency (Hz, None without a resonance),
        *_resonance_peak_ratio, *_gain_1hz, *_phase_1hz (rad, lag negative), *_time_delay_1hz
        (s, -phase / (2 pi f)); random: *_coherence_min over the evaluated band.
one-period sine: *_time_lag (s, response peak - δH peak, first half wave), *_time_lag_2
        (second half wave), *_peak_gain (response peak / δH peak).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..constants import KMH
from ..maneuvers import Pulse, RandomSteer, Sine, Step, Sweep
from ..params import Params
from . import kpis
from .catalogue import Series, StandardTest, TestRun
from .simulate import (OpenLoop, amplitude_for_lateral_acceleration, direction_sign, options,
                       simulate)

STANDARD = 'ISO 7401:2011'
SIGNALS = ('steering_wheel_angle', 'yaw_rate', 'lateral_acceleration')
RESPONSES = ('yaw_rate', 'lateral_acceleration')
COMMON = {'speed': 80.0 * KMH,              # m/s
          'lateral_acceleration': 4.0,      # m/s², steady level the input size is chosen for
          'amplitude': None,                # rad, overrides the automatic choice
          'start_time': 1.0}                # s of straight running before the input


# ----------------------------------------------------------------------------------------------
# input profiles (vectorised: t array in s -> steering-wheel angle in rad)
# ----------------------------------------------------------------------------------------------

# clause 10 step, clause 11 one-period sine: vehicle_sim.maneuvers.Step and Sine (the sines of
# clause 14 run one after the other: SteppedSineInput below)


@dataclass(frozen=True)
class SteppedSineInput:
    """Clause 14: continuous sines at discrete frequencies, one after the other, each whole
    periods (so the angle is continuous): `settle` s (rounded up to whole periods, at least one)
    to reach the periodic steady state, then `cycles` measured periods."""
    amplitude: float
    frequencies: tuple
    start_time: float
    settle: float
    cycles: int

    def blocks(self) -> list[tuple[float, float, float, float]]:
        """(frequency, block start, measured start, block end) in s from the input start."""
        out, t0 = [], 0.0
        for f in self.frequencies:
            n_settle = max(1, math.ceil(self.settle * f - 1e-9))
            out.append((f, t0, t0 + n_settle / f, t0 + (n_settle + self.cycles) / f))
            t0 = out[-1][3]
        return out

    @property
    def length(self) -> float:
        return self.blocks()[-1][3]

    def __call__(self, t):
        tau = np.asarray(t) - self.start_time
        out = np.zeros_like(tau, dtype=float)
        for f, a, _, b in self.blocks():
            on = (tau >= a) & (tau < b)
            out[on] = self.amplitude * np.sin(2.0 * math.pi * f * (tau[on] - a))
        return out


# clause 12 random input, clause 13 pulse input and the swept sine: vehicle_sim.maneuvers
# RandomSteer, Pulse and Sweep, which `vehicle_sim_maneuver random_steer / pulse_steer /
# sweep_steer` also send live


# ----------------------------------------------------------------------------------------------
# shared procedure
# ----------------------------------------------------------------------------------------------

def _amplitude(params: Params, o: dict) -> float:
    if o['amplitude'] is not None:
        return float(o['amplitude'])
    return amplitude_for_lateral_acceleration(params, o['speed'], o['lateral_acceleration'])


FREQUENCY_DOMAIN_DECIMATION = 5     # outputs at 200 Hz (1 kHz physics) where only <= 3 Hz matter


def _run(name: str, params: Params, direction: str, o: dict, profile, duration: float,
         evaluate, ident: dict, decimation: int = 1) -> list[TestRun]:
    run = OpenLoop(o['speed'], duration, profile, decimation=decimation)
    series = simulate(params, run)
    kp, extra = evaluate(series, _extra=True, **_evaluation_options(name, o))
    extra.update(open_loop=run)
    return [TestRun(name, '', direction, {'speed': o['speed'], **ident}, kp, series, extra)]


def _evaluation_options(name: str, o: dict) -> dict:
    keys = EVALUATION_OPTIONS[name]
    return {k: o[k] for k in keys}


def _sign(series: Series) -> float:
    """+1 if the steering input starts to the left, -1 to the right."""
    d = series.signal('steering_wheel_angle')
    big = np.nonzero(np.abs(d) > 0.05 * np.max(np.abs(d)))[0]
    if len(big) == 0:
        raise kpis.KpiError('the steering-wheel angle never moves')
    return math.copysign(1.0, d[big[0]])


def _start(series: Series) -> float:
    """Instant the steering input begins (first sample above 0.1 % of its largest value)."""
    d = np.abs(series.signal('steering_wheel_angle'))
    return float(series.t[np.nonzero(d > 1e-3 * d.max())[0][0]])


def _frequency_kpis(f, responses: dict, band, phase_frequency: float = 1.0) -> dict:
    out = {}
    sel = (f >= band[0]) & (f <= band[1])
    if sel.sum() < 2:
        raise kpis.KpiError(f'fewer than two frequency-response points in {band[0]:g}..'
                            f'{band[1]:g} Hz')
    for name, H in responses.items():
        out.update(kpis.frequency_kpis(f[sel], H[sel], name, phase_frequency))
    return out


# ----------------------------------------------------------------------------------------------
# clause 10: step input
# ----------------------------------------------------------------------------------------------

STEP_DEFAULTS = {**COMMON, 'rise_time': 0.1, 'duration': 8.0, 'steady_window': 1.0}


def evaluate_step(series: Series, steady_window: float = 1.0, _extra: bool = False):
    """Step KPIs; the record must end in steady state (its last `steady_window` s)."""
    t, d = series.t, series.signal('steering_wheel_angle')
    out: dict[str, Any] = {}
    final = kpis.steady_value(t, d, steady_window)
    t10 = kpis.crossing_time(t, d, 0.1 * final)
    t90 = kpis.crossing_time(t, d, 0.9 * final)
    out['steering_wheel_angle_amplitude'] = abs(final)
    out['steering_wheel_rise_time'] = None if t10 is None or t90 is None else t90 - t10
    for name in RESPONSES:
        k = kpis.step_kpis(t, d, getattr(series, name), steady_window)
        out[f'{name}_gain'] = k.gain
        out[f'{name}_steady'] = k.steady
        out[f'{name}_response_time'] = k.response_time
        out[f'{name}_peak_response_time'] = k.peak_response_time
        out[f'{name}_overshoot'] = k.overshoot
    if series.sideslip_angle is not None:
        out['sideslip_angle_steady'] = kpis.steady_value(t, series.sideslip_angle, steady_window)
    return (out, {}) if _extra else out


def simulate_step(params: Params, direction: str, **overrides) -> list[TestRun]:
    o = options('iso7401-step', STEP_DEFAULTS, overrides)
    a = direction_sign(direction) * _amplitude(params, o)
    profile = Step(a, o['rise_time'], o['start_time'])
    return _run('iso7401-step', params, direction, o, profile, o['duration'], evaluate_step,
                {'amplitude': abs(a), 'rise_time': o['rise_time']})


# ----------------------------------------------------------------------------------------------
# clause 11: one-period sinusoidal input
# ----------------------------------------------------------------------------------------------

SINE_DEFAULTS = {**COMMON, 'frequency': 0.5, 'duration': 8.0}


def evaluate_sine(series: Series, _extra: bool = False):
    """One-period sine KPIs: time lags and peak gains of the two half waves."""
    t, d = series.t, series.signal('steering_wheel_angle')
    s = _sign(series)
    t1, d1 = kpis.peak(t, d, sign=s)
    t2, d2 = kpis.peak(t, d, after=t1, sign=-s)
    out: dict[str, Any] = {'steering_wheel_angle_amplitude': abs(d1)}
    for name in RESPONSES:
        y = getattr(series, name)
        ty1, y1 = kpis.peak(t, y, after=t1 - 0.5 * (t2 - t1), sign=s)
        ty2, y2 = kpis.peak(t, y, after=ty1, sign=-s)
        out[f'{name}_time_lag'] = ty1 - t1
        out[f'{name}_time_lag_2'] = ty2 - t2
        out[f'{name}_peak_gain'] = y1 / d1
        out[f'{name}_peak_ratio'] = abs(y2 / y1)
    return (out, {}) if _extra else out


def simulate_sine(params: Params, direction: str, **overrides) -> list[TestRun]:
    o = options('iso7401-sine', SINE_DEFAULTS, overrides)
    a = direction_sign(direction) * _amplitude(params, o)
    profile = Sine(a, o['frequency'], o['start_time'], 1.0)
    return _run('iso7401-sine', params, direction, o, profile, o['duration'], evaluate_sine,
                {'amplitude': abs(a), 'frequency': o['frequency']})


# ----------------------------------------------------------------------------------------------
# clause 14: continuous sinusoidal input at discrete frequencies
# ----------------------------------------------------------------------------------------------

CONTINUOUS_DEFAULTS = {**COMMON,
                       'frequencies': (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2, 1.5,
                                       2.0),
                       'settle_time': 2.0, 'cycles': 3, 'tail': 1.0}


def evaluate_continuous_sine(series: Series, frequencies=CONTINUOUS_DEFAULTS['frequencies'],
                             settle_time: float = 2.0, cycles: float = 3, _extra: bool = False):
    """Gain and phase at each frequency by a least-squares sine fit over its measured periods
    (the schedule of SteppedSineInput from the instant the input starts), then the
    characteristic values."""
    schedule = SteppedSineInput(1.0, tuple(frequencies), _start(series), settle_time, int(cycles))
    t = series.t
    f = np.array([b[0] for b in schedule.blocks()])
    responses = {name: np.empty(len(f), complex) for name in RESPONSES}
    for i, (fi, _a, m, b) in enumerate(schedule.blocks()):
        sel = (t >= schedule.start_time + m) & (t < schedule.start_time + b)
        if sel.sum() < 8:
            raise kpis.KpiError(f'the record has no measured periods at {fi:g} Hz')
        for name in RESPONSES:
            responses[name][i] = kpis.sine_response(t[sel],
                                                    series.signal('steering_wheel_angle')[sel],
                                                    series.signal(name)[sel], fi)
    out = _frequency_kpis(f, responses, (f[0], f[-1]))
    return (out, {'bode': {'f': f, **responses}}) if _extra else out


def simulate_continuous_sine(params: Params, direction: str, **overrides) -> list[TestRun]:
    o = options('iso7401-continuous-sine', CONTINUOUS_DEFAULTS, overrides)
    a = direction_sign(direction) * _amplitude(params, o)
    profile = SteppedSineInput(a, o['frequencies'], o['start_time'], o['settle_time'],
                               int(o['cycles']))
    return _run('iso7401-continuous-sine', params, direction, o, profile,
                o['start_time'] + profile.length + o['tail'], evaluate_continuous_sine,
                {'amplitude': abs(a), 'frequencies': list(o['frequencies'])},
                FREQUENCY_DOMAIN_DECIMATION)


# ----------------------------------------------------------------------------------------------
# clause 12: random input
# ----------------------------------------------------------------------------------------------

RANDOM_DEFAULTS = {**COMMON, 'rms_fraction': 0.3, 'cutoff': 3.0, 'length': 480.0, 'seed': 7401,
                   'segment_time': 40.96, 'band': (0.1, 2.5), 'tail': 5.0}


def evaluate_random(series: Series, segment_time: float = 40.96, band=(0.1, 2.5),
                    _extra: bool = False):
    """Frequency response by the cross spectrum (kpis.cross_spectrum_response), characteristic
    values over the points of `band` whose coherence is at least kpis.COHERENCE_MIN."""
    out, bode = {}, {}
    for name in RESPONSES:
        f, H, coh = kpis.cross_spectrum_response(series.t, series.steering_wheel_angle,
                                                 getattr(series, name), segment_time)
        ok = (coh >= kpis.COHERENCE_MIN) & (f >= band[0]) & (f <= band[1])
        out.update(_frequency_kpis(f[ok], {name: H[ok]}, band))
        out[f'{name}_coherence_min'] = float(np.min(coh[(f >= band[0]) & (f <= band[1])]))
        bode['f'], bode[name], bode[f'{name}_coherence'] = f[ok], H[ok], coh[ok]
    return (out, {'bode': bode}) if _extra else out


def simulate_random(params: Params, direction: str, **overrides) -> list[TestRun]:
    o = options('iso7401-random', RANDOM_DEFAULTS, overrides)
    a = _amplitude(params, o)
    profile = RandomSteer(direction_sign(direction) * a * o['rms_fraction'], o['cutoff'],
                          o['length'], o['start_time'], int(o['seed']))
    return _run('iso7401-random', params, direction, o, profile,
                o['start_time'] + o['length'] + o['tail'], evaluate_random,
                {'rms': a * o['rms_fraction'], 'seed': int(o['seed']), 'cutoff': o['cutoff']},
                FREQUENCY_DOMAIN_DECIMATION)


# ----------------------------------------------------------------------------------------------
# clause 13: pulse input
# ----------------------------------------------------------------------------------------------

PULSE_DEFAULTS = {**COMMON, 'width': 0.4, 'duration': 15.0, 'band': (0.1, 2.5)}


def evaluate_pulse(series: Series, band=(0.1, 2.5), _extra: bool = False):
    """H(f) = Y(f)/X(f) of the whole record (kpis.transient_response); it must end at rest."""
    responses = {}
    for name in RESPONSES:
        f, responses[name] = kpis.transient_response(series.t, series.steering_wheel_angle,
                                                     getattr(series, name))
    out = _frequency_kpis(f, responses, band)
    sel = (f >= band[0]) & (f <= band[1])
    bode = {'f': f[sel], **{k: v[sel] for k, v in responses.items()}}
    return (out, {'bode': bode}) if _extra else out


def simulate_pulse(params: Params, direction: str, **overrides) -> list[TestRun]:
    o = options('iso7401-pulse', PULSE_DEFAULTS, overrides)
    a = direction_sign(direction) * _amplitude(params, o)
    profile = Pulse(a, o['width'], o['start_time'])
    return _run('iso7401-pulse', params, direction, o, profile, o['duration'], evaluate_pulse,
                {'amplitude': abs(a), 'width': o['width']})


# ----------------------------------------------------------------------------------------------
# swept sine
# ----------------------------------------------------------------------------------------------

SWEPT_DEFAULTS = {**COMMON, 'start_frequency': 0.1, 'end_frequency': 3.0, 'sweep_time': 40.0,
                  'tail': 10.0, 'band': (0.1, 2.5)}


def simulate_swept_sine(params: Params, direction: str, **overrides) -> list[TestRun]:
    o = options('iso7401-swept-sine', SWEPT_DEFAULTS, overrides)
    a = direction_sign(direction) * _amplitude(params, o)
    profile = Sweep(a, o['start_frequency'], o['end_frequency'], o['sweep_time'],
                    o['start_time'])
    return _run('iso7401-swept-sine', params, direction, o, profile,
                o['start_time'] + profile.length + o['tail'], evaluate_pulse,
                {'amplitude': abs(a), 'start_frequency': o['start_frequency'],
                 'end_frequency': o['end_frequency']}, FREQUENCY_DOMAIN_DECIMATION)


EVALUATION_OPTIONS = {'iso7401-step': ('steady_window',), 'iso7401-sine': (),
                      'iso7401-continuous-sine': ('frequencies', 'settle_time', 'cycles'),
                      'iso7401-random': ('segment_time', 'band'), 'iso7401-pulse': ('band',),
                      'iso7401-swept-sine': ('band',)}


def _evaluator(name: str, function):
    table: dict[str, dict[str, Any]] = {
        'iso7401-step': STEP_DEFAULTS, 'iso7401-sine': SINE_DEFAULTS,
        'iso7401-continuous-sine': CONTINUOUS_DEFAULTS, 'iso7401-random': RANDOM_DEFAULTS,
        'iso7401-pulse': PULSE_DEFAULTS, 'iso7401-swept-sine': SWEPT_DEFAULTS}
    defaults = table[name]

    def evaluate(series: Series, _extra: bool = False, **overrides):
        o = options(name, defaults, overrides)
        return function(series, _extra=_extra, **_evaluation_options(name, o))
    evaluate.__doc__ = function.__doc__
    return evaluate


def _details(evaluate):
    def details(series: Series, **overrides):
        return evaluate(series, _extra=True, **overrides)
    return details


TESTS = tuple(StandardTest(name, STANDARD, title, SIGNALS, defaults, sim,
                           _evaluator(name, ev), _details(_evaluator(name, ev)))
              for name, title, defaults, sim, ev in (
    ('iso7401-step', 'step input (clause 10)', STEP_DEFAULTS, simulate_step, evaluate_step),
    ('iso7401-sine', 'one-period sinusoidal input (clause 11)', SINE_DEFAULTS, simulate_sine,
     evaluate_sine),
    ('iso7401-continuous-sine', 'continuous sinusoidal input at discrete frequencies '
     '(clause 14)', CONTINUOUS_DEFAULTS, simulate_continuous_sine, evaluate_continuous_sine),
    ('iso7401-random', 'band-limited random input (clause 12)', RANDOM_DEFAULTS,
     simulate_random, evaluate_random),
    ('iso7401-pulse', 'pulse input (clause 13)', PULSE_DEFAULTS, simulate_pulse, evaluate_pulse),
    ('iso7401-swept-sine', 'swept sine (frequency response)', SWEPT_DEFAULTS,
     simulate_swept_sine, evaluate_pulse)))
