"""Generic KPI functions on plain arrays: time series in, numbers out (no ROS, numpy only).

Each function sits beside the definition it implements; the standard modules (iso7401.py,
iso13674.py, ...) compose them with their procedures. Inputs are 1-D numpy arrays of one run in
SI units, t strictly increasing (s). Instants between samples are found by linear interpolation,
extrema by a parabola through the three samples around the largest one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidInput


class KpiError(InvalidInput):
    """A KPI cannot be computed from the given series; the message is one line saying why."""


# ----------------------------------------------------------------------------------------------
# instants and levels
# ----------------------------------------------------------------------------------------------

def crossing_time(t: np.ndarray, y: np.ndarray, level: float, after: float = -math.inf
                  ) -> Optional[float]:
    """First instant at or after `after` where y reaches `level` (from either side), linearly
    interpolated between samples; None if it never does."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    s = y - level
    start = int(np.searchsorted(t, after))
    if start < len(t) and s[start] == 0.0:
        return float(t[start])
    for i in range(max(start, 1), len(t)):
        if s[i] == 0.0 or (s[i - 1] < 0.0) != (s[i] < 0.0):
            if t[i - 1] < after:
                continue
            return float(t[i - 1] + (t[i] - t[i - 1]) * s[i - 1] / (s[i - 1] - s[i]))
    return None


def steady_value(t: np.ndarray, y: np.ndarray, window: float) -> float:
    """Mean of y over the last `window` seconds of the record (the steady state of a step)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    return float(np.mean(y[t >= t[-1] - window]))


def peak(t: np.ndarray, y: np.ndarray, after: float = -math.inf, sign: float = 1.0
         ) -> tuple[float, float]:
    """(instant, value) of the first local maximum of sign*y after `after` (the first sample
    that is not below its predecessor and above its successor), refined by a parabola through
    the three samples around it; the last sample if sign*y never falls. sign = -1 finds the
    first minimum."""
    t, y = np.asarray(t, float), sign * np.asarray(y, float)
    i0 = int(np.searchsorted(t, after))
    if i0 >= len(t):
        raise KpiError(f'no samples after t = {after:g} s')
    d = np.diff(y[i0:])
    tops = np.nonzero((d[:-1] >= 0.0) & (d[1:] < 0.0))[0]     # rises (or holds), then falls
    if len(tops) == 0:
        return float(t[-1]), float(sign * y[-1])
    i = i0 + int(tops[0]) + 1
    y0, y1, y2 = y[i - 1], y[i], y[i + 1]
    denom = y0 - 2.0 * y1 + y2
    shift = 0.5 * (y0 - y2) / denom if denom < 0.0 else 0.0      # samples, |shift| <= 1/2
    h = (t[i + 1] - t[i]) if shift > 0.0 else (t[i] - t[i - 1])
    return float(t[i] + shift * h), float(sign * (y1 - 0.25 * (y0 - y2) * shift))


# ----------------------------------------------------------------------------------------------
# step response (ISO 7401 clause 10): the one definition of every step-response measure
# ----------------------------------------------------------------------------------------------
# Every step-response number of the package comes from here: the ISO 7401 step KPIs
# (step_kpis), the characteristics' simulated ideal step and the sweeps' step steer
# (step_response_measures and its batch form, through vehicle_sim.analysis), and the pytest
# kit (vehicle_sim.testing). The measures, of a response y to a steering-wheel angle step δH,
# both normalised by their steady values (so either sign of step works):
#   time_origin       t0, where δH first reaches 50 % (ISO 7401; the step instant of an ideal
#                     step)
#   response_time     ISO 7401 response time: t0 to where y first reaches 90 %
#   response_time_63  TA: from where δH reaches 63.2 % (1 - 1/e) to where y does (the chapter's
#                     response time, not ISO's: another name)
#   response_time_90  the same between the 90 % instants (not ISO's, which starts at t0)
#   peak_time         ISO 7401 peak response time: t0 to the first maximum of y above its
#                     steady value (parabola through the sample and its neighbours); None
#                     where y does not overshoot
#   overshoot         (first peak - steady) / steady; 0.0 without overshoot
# A maximum less than peak_tolerance (relative) above the steady value is no overshoot.

STEP_TIME_ORIGIN = 0.5      # ISO 7401: time origin where δH reaches 50 % of its final value
RESPONSE_FRACTION = 0.9     # ISO 7401: response time ends where the response first reaches 90 %
FRACTION_63 = 1.0 - math.exp(-1.0)   # TA: where a first-order response reaches 1 - 1/e
FRACTION_90 = RESPONSE_FRACTION


@dataclass(frozen=True)
class StepResponse:
    """The step-response measures of one response (see above), seconds and a fraction;
    yaw_rate_steady is the response's steady value used (named for the yaw rate, the
    characteristics' response; any response signal works)."""
    response_time_63: Optional[float]
    response_time_90: Optional[float]
    peak_time: Optional[float]
    overshoot: float
    yaw_rate_steady: float
    time_origin: Optional[float] = None
    response_time: Optional[float] = None


@dataclass(frozen=True)
class StepKpis:
    """ISO 7401 step-response characteristic values of one response signal."""
    time_origin: float                   # s, δH at 50 % of its final value
    response_time: Optional[float]       # s, from time_origin to the response's first 90 %
    peak_response_time: Optional[float]  # s, from time_origin to the first peak above steady
    overshoot: float                     # (peak - steady) / steady; 0 without overshoot
    steady: float                        # steady response (mean over the steady window)
    gain: float                          # steady response / final input


def reach_time(t: np.ndarray, y: np.ndarray, level: float) -> Optional[float]:
    """First instant the normalised series y reaches level from below (linear interpolation
    between samples); None if it never does."""
    above = np.nonzero(y >= level)[0]
    if above.size == 0:
        return None
    i = int(above[0])
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    return float(t[i - 1] + (t[i] - t[i - 1]) * (level - y0) / (y1 - y0))


def step_response_measures(t: ArrayLike, steering_wheel_angle: ArrayLike,
                           yaw_rate: ArrayLike, steering_wheel_angle_steady=None,
                           yaw_rate_steady=None, peak_tolerance: float = 1e-9,
                           step_time: Optional[float] = None) -> StepResponse:
    """The step-response measures (see above) of a response (`yaw_rate`, or any signal) to a
    steering-wheel angle step. t ascending (s); both series start from zero (straight running)
    and settle; their steady values default to the last samples. step_time: treat the input as
    an ideal step at this instant (every steering-wheel instant = step_time) instead of
    reading the instants off the steering-wheel series."""
    t = np.asarray(t, dtype=float)
    sw = np.asarray(steering_wheel_angle, dtype=float)
    yaw = np.asarray(yaw_rate, dtype=float)
    sw_ss = float(sw[-1] if steering_wheel_angle_steady is None else steering_wheel_angle_steady)
    yaw_ss = float(yaw[-1] if yaw_rate_steady is None else yaw_rate_steady)
    if sw_ss == 0.0 or yaw_ss == 0.0 or not (math.isfinite(sw_ss) and math.isfinite(yaw_ss)):
        return StepResponse(None, None, None, 0.0, yaw_ss)
    swn = sw / sw_ss
    yn = yaw / yaw_ss

    def sw_reach(fraction):
        return reach_time(t, swn, fraction) if step_time is None else float(step_time)

    def between(fraction, t_sw):
        t_yaw = reach_time(t, yn, fraction)
        return None if t_sw is None or t_yaw is None else t_yaw - t_sw

    t_ref = sw_reach(STEP_TIME_ORIGIN)
    peak_time, overshoot = None, 0.0
    # first local maximum that lies above the steady value
    rising = np.diff(yn) > 0.0
    candidates = np.nonzero(rising[:-1] & ~rising[1:])[0] + 1
    candidates = candidates[yn[candidates] > 1.0 + peak_tolerance]
    if candidates.size and t_ref is not None:
        i = int(candidates[0])
        y0, y1, y2 = yn[i - 1], yn[i], yn[i + 1]
        denom = y0 - 2.0 * y1 + y2
        shift = 0.5 * (y0 - y2) / denom if denom < 0.0 else 0.0     # in samples, |shift| <= 1/2
        h_left, h_right = t[i] - t[i - 1], t[i + 1] - t[i]
        t_peak = t[i] + shift * (h_right if shift > 0.0 else h_left)
        y_peak = y1 - 0.25 * (y0 - y2) * shift
        peak_time, overshoot = float(t_peak - t_ref), float(y_peak - 1.0)
    return StepResponse(between(FRACTION_63, sw_reach(FRACTION_63)),
                        between(FRACTION_90, sw_reach(FRACTION_90)), peak_time, overshoot,
                        yaw_ss, t_ref, between(RESPONSE_FRACTION, t_ref))


def reach_times(t: np.ndarray, y: np.ndarray, level: float) -> np.ndarray:
    """reach_time of every row of y (N, n) over t (n): NaN where a row never reaches level."""
    above = y >= level
    i = np.argmax(above, axis=1)
    i0 = np.maximum(i - 1, 0)
    rows = np.arange(y.shape[0])
    y0, y1 = y[rows, i0], y[rows, i]
    with np.errstate(divide='ignore', invalid='ignore'):
        value = t[i0] + (t[i] - t[i0]) * (level - y0) / (y1 - y0)
    value = np.where(i == 0, t[0], value)
    return np.where(above[rows, i], value, np.nan)


def _first_peaks(t, swn, yn, peak_tolerance, t_ref):
    """(peak time, overshoot) of step_response_measures for every row: NaN and 0.0 where a
    row has no maximum above its steady value (or no steering-wheel 50 % instant)."""
    if yn.shape[1] < 3:
        return np.full(yn.shape[0], np.nan), np.zeros(yn.shape[0])
    # first local maximum that lies above the steady value (sample i = 1 .. n-2)
    rising = np.diff(yn, axis=1) > 0.0
    candidates = rising[:, :-1] & ~rising[:, 1:] & (yn[:, 1:-1] > 1.0 + peak_tolerance)
    has_peak = candidates.any(axis=1) & (swn >= STEP_TIME_ORIGIN).any(axis=1)
    rows = np.arange(yn.shape[0])
    i = np.argmax(candidates, axis=1) + 1
    i_right = i + 1
    y0, y1, y2 = yn[rows, i - 1], yn[rows, i], yn[rows, i_right]
    denom = y0 - 2.0 * y1 + y2
    with np.errstate(divide='ignore', invalid='ignore'):
        shift = np.where(denom < 0.0, 0.5 * (y0 - y2) / denom, 0.0)
    h_left, h_right = t[i] - t[i - 1], t[i_right] - t[i]
    t_peak = t[i] + shift * np.where(shift > 0.0, h_right, h_left)
    y_peak = y1 - 0.25 * (y0 - y2) * shift
    peak_time = np.where(has_peak, t_peak - t_ref, np.nan)
    overshoot = np.where(has_peak, y_peak - 1.0, 0.0)
    return peak_time, overshoot


def step_response_measures_batch(t: ArrayLike, steering_wheel_angle: np.ndarray,
                                 yaw_rate: np.ndarray, peak_tolerance: float = 1e-9):
    """step_response_measures of many series at once (steady values the last samples).

    t (n) ascending, steering_wheel_angle and yaw_rate (N, n): one series per row. Returns the
    arrays (response_time_63, response_time_90, peak_time, overshoot, yaw_rate_steady), each of
    N, NaN where step_response_measures gives None. Every entry equals step_response_measures'
    of that row bit for bit: the same IEEE operations in the same order, element by element."""
    t = np.asarray(t, dtype=float)
    sw = np.asarray(steering_wheel_angle, dtype=float)
    yaw = np.asarray(yaw_rate, dtype=float)
    sw_ss, yaw_ss = sw[:, -1], yaw[:, -1]
    ok = (sw_ss != 0.0) & (yaw_ss != 0.0) & np.isfinite(sw_ss) & np.isfinite(yaw_ss)
    with np.errstate(divide='ignore', invalid='ignore'):
        swn = sw / sw_ss[:, None]
        yn = yaw / yaw_ss[:, None]
    t_ref = reach_times(t, swn, STEP_TIME_ORIGIN)
    rt63 = reach_times(t, yn, FRACTION_63) - reach_times(t, swn, FRACTION_63)
    rt90 = reach_times(t, yn, FRACTION_90) - reach_times(t, swn, FRACTION_90)
    peak_time, overshoot = _first_peaks(t, swn, yn, peak_tolerance, t_ref)
    nan = np.full(len(ok), np.nan)
    return (np.where(ok, rt63, nan), np.where(ok, rt90, nan), np.where(ok, peak_time, nan),
            np.where(ok, overshoot, 0.0), yaw_ss.copy())


def step_kpis(t, steering_wheel_angle, response, steady_window: float = 1.0) -> StepKpis:
    """ISO 7401 step KPIs of `response` (yaw rate, lateral acceleration, ...) to a steering-wheel
    angle step: step_response_measures with the final input and the steady response the means
    over the last `steady_window` seconds of the record (which must end in steady state)."""
    final = steady_value(t, steering_wheel_angle, steady_window)
    steady = steady_value(t, response, steady_window)
    if final == 0.0 or steady == 0.0:
        raise KpiError('step input or steady response is zero')
    m = step_response_measures(t, steering_wheel_angle, response, final, steady)
    if m.time_origin is None:
        raise KpiError('the steering-wheel angle never reaches 50 % of its final value')
    return StepKpis(m.time_origin, m.response_time, m.peak_time, m.overshoot, steady,
                    steady / final)


# ----------------------------------------------------------------------------------------------
# frequency response (ISO 7401 clauses 11-14)
# ----------------------------------------------------------------------------------------------

COHERENCE_MIN = 0.8     # points with a lower coherence are not used for characteristic values


def sine_response(t, x, y, frequency: float) -> complex:
    """Complex gain Y/X at `frequency` (Hz) from a continuous-sine record: least-squares fit of
    a cos + b sin + c to each signal over the whole record (trim it to whole steady cycles);
    gain = |Y|/|X|, phase = arg Y - arg X (lag negative)."""
    t = np.asarray(t, float)
    w = 2.0 * math.pi * frequency
    A = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    (ax, bx, _), *_ = np.linalg.lstsq(A, np.asarray(x, float), rcond=None)
    (ay, by, _), *_ = np.linalg.lstsq(A, np.asarray(y, float), rcond=None)
    # a cos + b sin = Re((a - j b) e^{jwt}): the phasor is a - j b
    return complex(ay - 1j * by) / complex(ax - 1j * bx)


def _hann(n: int) -> np.ndarray:
    return 0.5 - 0.5 * np.cos(2.0 * math.pi * np.arange(n) / n)


def cross_spectrum_response(t, x, y, segment_time: float, overlap: float = 0.75
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frequency response by the cross spectrum, H(f) = Sxy(f)/Sxx(f), and the coherence
    γ²(f) = |Sxy|²/(Sxx Syy), Welch's method: Hann-windowed segments of `segment_time` s with
    `overlap` (default 75 %: with a Hann window nearly all the independent averages a record
    holds), each detrended by its mean. t must be uniformly sampled.
    Returns (f Hz, H complex, γ²) for f > 0."""
    t, x, y = (np.asarray(a, float) for a in (t, x, y))
    dt = float(np.mean(np.diff(t)))
    n = int(round(segment_time / dt))
    if n < 8 or n > len(t):
        raise KpiError(f'segment_time = {segment_time:g} s does not fit the record '
                       f'({len(t)} samples of {dt:g} s)')
    hop = max(1, int(round(n * (1.0 - overlap))))
    win = _hann(n)
    # the averaged spectra of the segments (rfft: n // 2 + 1 bins)
    sxx, syy, sxy = np.zeros(n // 2 + 1), np.zeros(n // 2 + 1), np.zeros(n // 2 + 1, complex)
    for i in range(0, len(t) - n + 1, hop):
        X = np.fft.rfft(win * (x[i:i + n] - np.mean(x[i:i + n])))
        Y = np.fft.rfft(win * (y[i:i + n] - np.mean(y[i:i + n])))
        sxx = sxx + np.abs(X) ** 2
        syy = syy + np.abs(Y) ** 2
        sxy = sxy + np.conj(X) * Y
    f = np.fft.rfftfreq(n, dt)
    with np.errstate(invalid='ignore', divide='ignore'):
        H = sxy / sxx
        coh = np.abs(sxy) ** 2 / (sxx * syy)
    return f[1:], H[1:], coh[1:]


def transient_response(t, x, y) -> tuple[np.ndarray, np.ndarray]:
    """Frequency response of a transient record (pulse input, ISO 7401 clause 13):
    H(f) = Y(f)/X(f), the ratio of the Fourier transforms of the whole record (which must start
    and end at rest, so no window is needed). Returns (f Hz, H) for f > 0."""
    t, x, y = (np.asarray(a, float) for a in (t, x, y))
    dt = float(np.mean(np.diff(t)))
    X, Y = np.fft.rfft(x - x[0]), np.fft.rfft(y - y[0])
    f = np.fft.rfftfreq(len(t), dt)
    with np.errstate(invalid='ignore', divide='ignore'):
        return f[1:], Y[1:] / X[1:]


def at_frequency(f: np.ndarray, H: np.ndarray, frequency: float) -> complex:
    """H at `frequency`: gain and unwrapped phase interpolated linearly in f."""
    f = np.asarray(f, float)
    if not f[0] <= frequency <= f[-1]:
        raise KpiError(f'{frequency:g} Hz is outside the measured {f[0]:g}..{f[-1]:g} Hz')
    gain = np.interp(frequency, f, np.abs(H))
    phase = np.interp(frequency, f, np.unwrap(np.angle(H)))
    return complex(gain * np.exp(1j * phase))


def gain_at_zero(f: np.ndarray, H: np.ndarray, fit_below: float = 0.5) -> float:
    """Gain at 0 Hz: |H| extrapolated to f = 0 by a least-squares fit |H| = a + b f² + c f⁴ over
    the points below `fit_below` Hz (|H| of a real system is even in f, so its expansion at 0 has
    no odd terms; fewer terms where there are fewer points). With a single point, its gain."""
    f, g = np.asarray(f, float), np.abs(H)
    sel = f < fit_below
    n = int(sel.sum())
    if n == 0:
        raise KpiError(f'no frequency-response points below {fit_below:g} Hz')
    if n == 1:
        return float(g[sel][0])
    basis = np.column_stack([f[sel] ** (2 * k) for k in range(min(n, 3))])
    return float(np.linalg.lstsq(basis, g[sel], rcond=None)[0][0])


def resonance(f: np.ndarray, H: np.ndarray) -> tuple[Optional[float], Optional[float]]:
    """(resonance frequency Hz, peak gain |H|max) of the largest gain at an interior point,
    refined by a parabola; (None, None) where the gain only falls or only rises (no resonance)."""
    f, g = np.asarray(f, float), np.abs(H)
    i = int(np.argmax(g))
    if i == 0 or i == len(g) - 1:
        return None, None
    g0, g1, g2 = g[i - 1], g[i], g[i + 1]
    denom = g0 - 2.0 * g1 + g2
    shift = 0.5 * (g0 - g2) / denom if denom < 0.0 else 0.0
    h = (f[i + 1] - f[i]) if shift > 0.0 else (f[i] - f[i - 1])
    return float(f[i] + shift * h), float(g1 - 0.25 * (g0 - g2) * shift)


def equivalent_time_delay(H_at_f: complex, frequency: float) -> float:
    """Equivalent time delay τ = -∠H / (2π f), s (positive for a lag)."""
    return -float(np.angle(H_at_f)) / (2.0 * math.pi * frequency)


def frequency_kpis(f: np.ndarray, H: np.ndarray, prefix: str, phase_frequency: float = 1.0,
                   fit_below: float = 0.5) -> dict[str, Optional[float]]:
    """ISO 7401 characteristic values of one frequency response, keys prefixed by `prefix`:
    gain_0hz; resonance_frequency (Hz) and resonance_peak_ratio (|H|max/|H(0)|), None without a
    resonance; phase_1hz (rad, lag negative), gain_1hz and time_delay_1hz (s)."""
    g0 = gain_at_zero(f, H, fit_below)
    fr, gmax = resonance(f, H)
    h1 = at_frequency(f, H, phase_frequency)
    tag = f'{phase_frequency:g}hz'.replace('.', '_')
    return {f'{prefix}_gain_0hz': g0,
            f'{prefix}_resonance_frequency': fr,
            f'{prefix}_resonance_peak_ratio': None if gmax is None else gmax / g0,
            f'{prefix}_gain_{tag}': abs(h1),
            f'{prefix}_phase_{tag}': float(np.angle(h1)),
            f'{prefix}_time_delay_{tag}': equivalent_time_delay(h1, phase_frequency)}


# ----------------------------------------------------------------------------------------------
# gradients and loops (ISO 4138 cross plots, ISO 13674-1 weave)
# ----------------------------------------------------------------------------------------------

def gradient(x: np.ndarray, y: np.ndarray, x_range: Optional[Sequence[float]] = None
             ) -> tuple[float, float]:
    """Least-squares straight line y = slope x + intercept through the points with x inside
    x_range (all points if None): the "Y gradient" of a cross plot, dy/dx. Returns
    (slope, intercept)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x_range is not None:
        sel = (x >= x_range[0]) & (x <= x_range[1])
        x, y = x[sel], y[sel]
    if len(x) < 2 or np.ptp(x) == 0.0:
        raise KpiError('a gradient needs at least two points with different x')
    slope, intercept = np.polyfit(x, y, 1)
    return float(slope), float(intercept)


def branches(x: np.ndarray) -> np.ndarray:
    """+1 where x is rising, -1 where it is falling (the two branches of a loop), per sample
    (forward difference, the last sample takes its predecessor's)."""
    d = np.sign(np.diff(np.asarray(x, float)))
    return np.append(d, d[-1] if len(d) else 0.0)


def _branch_values(x, y, x0: float) -> tuple[list[float], list[float]]:
    """y interpolated at every crossing of x = x0, split by the sign of dx/dt there."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    rising: list[float] = []
    falling: list[float] = []
    s = x - x0
    for i in range(1, len(x)):
        if (s[i - 1] < 0.0 <= s[i]) or (s[i - 1] > 0.0 >= s[i]):
            if s[i] == s[i - 1]:
                continue
            w = s[i - 1] / (s[i - 1] - s[i])
            value = float(y[i - 1] + w * (y[i] - y[i - 1]))
            (rising if s[i] > s[i - 1] else falling).append(value)
    return rising, falling


def loop_width(x: np.ndarray, y: np.ndarray, x0: float = 0.0) -> float:
    """Width of the y(x) loop at x = x0: mean y where x crosses x0 rising minus mean y where it
    crosses falling, absolute value (e.g. the δH gap of the δH-ay loop at ay = 0: angle
    hysteresis; half of the MH gap at ay = 0: torque at 0 g). Needs a crossing each way."""
    rising, falling = _branch_values(x, y, x0)
    if not rising or not falling:
        raise KpiError(f'the loop does not cross x = {x0:g} both ways')
    return abs(float(np.mean(rising)) - float(np.mean(falling)))


def loop_value(x: np.ndarray, y: np.ndarray, x0: float = 0.0) -> float:
    """Mean of the two branches' y at x = x0 (the loop's centre line there)."""
    rising, falling = _branch_values(x, y, x0)
    if not rising or not falling:
        raise KpiError(f'the loop does not cross x = {x0:g} both ways')
    return 0.5 * (float(np.mean(rising)) + float(np.mean(falling)))


def branch_gradient(x: np.ndarray, y: np.ndarray, x0: float, half_width: float) -> float:
    """Loop gradient dy/dx at x = x0: straight lines fitted to the samples within x0 ± half_width
    on the rising and on the falling branch separately, the mean of their slopes (the weave's
    "torque gradient at 0 g", with half_width e.g. 0.03 g)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    b = branches(x)
    near = np.abs(x - x0) <= half_width
    slopes = []
    for side in (1.0, -1.0):
        sel = near & (b == side)
        if sel.sum() < 2:
            raise KpiError(f'fewer than two samples within {x0:g} ± {half_width:g} on a branch')
        slopes.append(gradient(x[sel], y[sel])[0])
    return 0.5 * (slopes[0] + slopes[1])


# ----------------------------------------------------------------------------------------------
# decaying oscillations (free control, ISO 17288)
# ----------------------------------------------------------------------------------------------

def log_decrement(peaks: Sequence[float]) -> float:
    """Mean logarithmic decrement Λ = ln(|x_i| / |x_i+1|) of successive peaks of one sign (or of
    successive alternate-sign peaks, then Λ is per half period)."""
    p = np.abs(np.asarray(peaks, float))
    if len(p) < 2 or np.any(p == 0.0):
        raise KpiError('a log decrement needs two non-zero peaks')
    return float(np.log(p[0] / p[-1]) / (len(p) - 1))


def damping_ratio(log_dec: float) -> float:
    """Damping ratio from the log decrement per period: ζ = Λ / sqrt(4π² + Λ²)."""
    return log_dec / math.sqrt(4.0 * math.pi ** 2 + log_dec ** 2)


# ----------------------------------------------------------------------------------------------
# simulation against measurement (ISO 19364-style tolerance band on a cross plot)
# ----------------------------------------------------------------------------------------------

def tolerance_band(x, y, x_offset: float, x_gain: float, y_offset: float, y_gain: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Boundaries of the band around a simulated cross-plot curve (x, y), ISO 19364 style: at
    each point the tolerances eps_x = x_offset + x_gain |x|, eps_y = y_offset + y_gain |y|, and
    the boundary points offset normal to the curve (with Δx, Δy to the previous point,
    d = sqrt((Δx eps_y)² + (Δy eps_x)²)): upper (x - Δy eps_x²/d, y + Δx eps_y²/d), lower
    (x + Δy eps_x²/d, y - Δx eps_y²/d), the construction of TUMFTM's VVUQ framework; the
    numbers are options (the standard's own values were not available).
    Returns (x_upper, y_upper, x_lower, y_lower)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ex, ey = x_offset + x_gain * np.abs(x), y_offset + y_gain * np.abs(y)
    dx, dy = np.gradient(x), np.gradient(y)
    d = np.sqrt((dx * ey) ** 2 + (dy * ex) ** 2)
    d[d == 0.0] = np.inf
    return (x - dy * ex ** 2 / d, y + dx * ey ** 2 / d, x + dy * ex ** 2 / d, y - dx * ey ** 2 / d)


def outside_band(x_sim, y_sim, x_meas, y_meas, x_offset: float, x_gain: float,
                 y_offset: float, y_gain: float) -> np.ndarray:
    """True for each measured point (x_meas, y_meas) outside the band: the union of the
    tolerance ellipses ((x - xs)/eps_x)² + ((y - ys)/eps_y)² <= 1 around every simulated point
    (the region the tolerance_band boundaries enclose, for a densely sampled curve)."""
    xs, ys = np.asarray(x_sim, float), np.asarray(y_sim, float)
    ex, ey = x_offset + x_gain * np.abs(xs), y_offset + y_gain * np.abs(ys)
    xm, ym = np.asarray(x_meas, float), np.asarray(y_meas, float)
    out = np.empty(len(xm), bool)
    for i in range(0, len(xm), 256):
        a = (xm[i:i + 256, None] - xs[None, :]) / ex[None, :]
        b = (ym[i:i + 256, None] - ys[None, :]) / ey[None, :]
        out[i:i + 256] = np.min(a * a + b * b, axis=1) > 1.0
    return out
