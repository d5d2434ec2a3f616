"""Steering manoeuvres: pure functions of time -> command, and a registry of named manoeuvres.

A manoeuvre drives the car at a constant speed (m/s) with a steering profile in one of two
modes: ``angle`` (steering-wheel angle, rad, positive left, ISO 8855) or ``torque`` (driver
torque on the steering wheel, N m, positive left). Every profile is a small frozen dataclass
called with the time t (s) since the manoeuvre started; before a profile's start_time it
commands 0. Any manoeuvre can end in free control: from ``release_time`` on it commands torque
mode with 0 N m (the driver lets go, Fig. 5.17).

The registry ``MANEUVERS`` maps a name (``step_steer``, ...) to a ``ManeuverType`` with typed,
documented options; ``ManeuverType.build(options)`` checks them and returns a ``Maneuver``.
The standard tests (vehicle_sim/standard_tests/) build their open-loop inputs from these
profiles where they exist; the CLI (vehicle_sim/ros/maneuver.py) and docs/maneuvers.md follow the
registry.

``Runner`` is the time-stepping shared by the live publisher and offline runs: it holds the
profile at t = 0 until the car has reached the manoeuvre speed, then plays it in the
simulator's time. No ROS in here.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Callable, Mapping, Optional, Protocol

import numpy as np

from .errors import InvalidInput

ANGLE = 'angle'
TORQUE = 'torque'
MODES = (ANGLE, TORQUE)
COMMAND_UNITS = {ANGLE: 'rad', TORQUE: 'N m'}
SETTLE_TIME = 3.0        # s of steady command after a profile ends, in the default duration
OPEN_ENDED_DURATION = 10.0   # s, default duration of a profile that never becomes constant
SPEED_TOLERANCE = 0.01   # m/s: the profile starts once |v - speed| is below this


class ManeuverError(InvalidInput):
    """An invalid manoeuvre option; the message is one line naming the option."""


@dataclass(frozen=True)
class Hold:
    """A constant command from t = 0."""
    value: float

    def __call__(self, t: float) -> float:
        return self.value

    @property
    def constant_after(self) -> float:
        return 0.0


@dataclass(frozen=True)
class Ramp:
    """0 until start_time, then rate*(t - start_time), limited to +-limit (inf: no limit).
    Called with a time or a numpy array of times.

    With a fast rate this is the ISO 7401 step input ("a fast steering-wheel angle ramp");
    `Step` is that input given by its rise time, as the standard gives it.
    """
    start_time: float
    rate: float
    limit: float = math.inf

    def __call__(self, t):
        if np.ndim(t) == 0:
            if t < self.start_time:
                return 0.0
            return max(-self.limit, min(self.limit, self.rate * (t - self.start_time)))
        tau = np.asarray(t, dtype=float) - self.start_time
        return np.where(tau < 0.0, 0.0, np.clip(self.rate * tau, -self.limit, self.limit))

    @property
    def constant_after(self) -> float:
        return self.start_time + self.limit / abs(self.rate)


@dataclass(frozen=True)
class Step:
    """The ISO 7401 step input (clause 10) by its rise time: a ramp from 0 to `amplitude` from
    start_time whose 10 % -> 90 % part takes `rise_time` (the whole ramp rise_time / 0.8), then
    held. A Ramp of rate amplitude / (rise_time / 0.8) to the limit |amplitude|, scaled from the
    amplitude down (amplitude * fraction of the ramp done) so the held value is the amplitude
    exactly. Called with a time or a numpy array of times."""
    amplitude: float
    rise_time: float
    start_time: float

    def __call__(self, t):
        ramp = self.rise_time / 0.8
        value = self.amplitude * np.clip((np.asarray(t, dtype=float) - self.start_time) / ramp,
                                         0.0, 1.0)
        return float(value) if np.ndim(value) == 0 else value

    @property
    def constant_after(self) -> float:
        return self.start_time + self.rise_time / 0.8


@dataclass(frozen=True)
class Sine:
    """amplitude*sin(2 pi f (t - start_time)) for `cycles` periods from start_time, else 0.

    cycles is a whole number of half periods (so the command ends at 0) or inf (continuous).
    Called with a time or a numpy array of times (the ISO 7401 sine input, clause 11).
    """
    amplitude: float
    frequency: float
    start_time: float
    cycles: float = 1.0

    def __call__(self, t):
        if np.ndim(t) == 0:
            tau = t - self.start_time
            if tau < 0.0 or tau >= self.cycles / self.frequency:
                return 0.0
            return self.amplitude * math.sin(2.0 * math.pi * self.frequency * tau)
        tau = np.asarray(t, dtype=float) - self.start_time
        on = (tau >= 0.0) & (tau < self.cycles / self.frequency)
        return np.where(on, self.amplitude * np.sin(2.0 * math.pi * self.frequency * tau), 0.0)

    @property
    def constant_after(self) -> float:
        return self.start_time + self.cycles / self.frequency


@dataclass(frozen=True)
class Sweep:
    """Linear chirp from start_frequency to end_frequency over sweep_time, from start_time.

    Phase phi(tau) = 2 pi (f0 tau + (f1 - f0) tau^2 / (2 T)). The chirp runs on past T to its
    next zero crossing (phi a multiple of pi), so the command ends at 0 without a jump.
    Called with a time or a numpy array of times (the ISO 7401 swept-sine input).
    """
    amplitude: float
    start_frequency: float
    end_frequency: float
    sweep_time: float
    start_time: float

    def _cycles(self, tau):
        """phi(tau) / (2 pi)."""
        return (self.start_frequency * tau
                + (self.end_frequency - self.start_frequency) * tau * tau / (2 * self.sweep_time))

    @property
    def length(self) -> float:
        """tau of the first zero crossing at or after sweep_time: how long the input lasts."""
        half_cycles = math.ceil(2.0 * self._cycles(self.sweep_time) - 1e-9)
        # smallest positive root of a tau^2 + b tau + c = 0, in the form that also holds at a = 0
        a = (self.end_frequency - self.start_frequency) / (2 * self.sweep_time)
        b, c = self.start_frequency, -half_cycles / 2.0
        return -2.0 * c / (b + math.sqrt(b * b - 4.0 * a * c))

    def __call__(self, t):
        if np.ndim(t) == 0:
            tau = t - self.start_time
            if tau < 0.0 or tau >= self.length:
                return 0.0
            return self.amplitude * math.sin(2.0 * math.pi * self._cycles(tau))
        tau = np.asarray(t, dtype=float) - self.start_time
        on = (tau >= 0.0) & (tau < self.length)
        return np.where(on, self.amplitude * np.sin(2.0 * math.pi * self._cycles(tau)), 0.0)

    @property
    def constant_after(self) -> float:
        return self.start_time + self.length


@dataclass(frozen=True)
class Pulse:
    """A triangular pulse of peak `amplitude`, `width` s wide from start_time, else 0 (the
    ISO 7401 pulse input). Called with a time or a numpy array of times."""
    amplitude: float
    width: float
    start_time: float

    def __call__(self, t):
        tau = (np.asarray(t, dtype=float) - self.start_time) / (0.5 * self.width)
        value = self.amplitude * np.clip(1.0 - np.abs(tau - 1.0), 0.0, None)
        return float(value) if np.ndim(value) == 0 else value

    @property
    def constant_after(self) -> float:
        return self.start_time + self.width


RANDOM_SAMPLE_RATE = 1000.0   # Hz: the random profile's own sample grid (interpolated between)


@dataclass(frozen=True)
class RandomSteer:
    """Band-limited Gaussian random command, seeded (the ISO 7401 random input): white noise on
    a 1 kHz grid from numpy's PCG64 with `seed`, cut off above `cutoff` Hz in the frequency
    domain, scaled to `rms`, faded in and out over `fade` s (raised cosine), `length` s from
    start_time, linear between grid points. The same seed gives the same command everywhere."""
    rms: float
    cutoff: float
    length: float
    start_time: float
    seed: int
    fade: float = 1.0

    @functools.cached_property
    def _samples(self) -> np.ndarray:
        n = int(round(self.length * RANDOM_SAMPLE_RATE))
        white = np.random.default_rng(int(self.seed)).standard_normal(n)
        spectrum = np.fft.rfft(white)
        spectrum[np.fft.rfftfreq(n, 1.0 / RANDOM_SAMPLE_RATE) > self.cutoff] = 0.0
        x = np.fft.irfft(spectrum, n)
        x *= self.rms / np.std(x)
        ramp = np.clip(np.arange(n) / (self.fade * RANDOM_SAMPLE_RATE), 0.0, 1.0)
        return x * 0.5 * (1.0 - np.cos(math.pi * np.minimum(ramp, ramp[::-1])))

    def __call__(self, t):
        x = self._samples
        tau = np.asarray(t, dtype=float) - self.start_time
        end = (len(x) - 1) / RANDOM_SAMPLE_RATE
        value = np.where((tau >= 0.0) & (tau <= end),
                         np.interp(tau * RANDOM_SAMPLE_RATE, np.arange(len(x)), x), 0.0)
        return float(value) if np.ndim(value) == 0 else value

    @property
    def constant_after(self) -> float:
        return self.start_time + self.length


class Profile(Protocol):
    """What a manoeuvre plays: the command at t (s), and from when it no longer changes."""

    def __call__(self, t: float) -> float: ...

    @property
    def constant_after(self) -> float: ...


@dataclass(frozen=True)
class Command:
    """What to send at one instant: speed (m/s) and the steering command in its mode."""
    speed: float
    mode: str
    value: float     # rad (angle mode) or N m (torque mode)


@dataclass(frozen=True)
class Maneuver:
    """A named steering profile in one mode, driven at a constant speed for `duration` s."""
    name: str
    mode: str
    profile: Profile
    speed: float
    duration: float
    release_time: float = math.inf

    def command(self, t: float) -> Command:
        if t >= self.release_time:
            return Command(self.speed, TORQUE, 0.0)
        return Command(self.speed, self.mode, self.profile(t))

    @property
    def constant_after(self) -> float:
        """Time from which the command no longer changes (the release is its last change)."""
        if math.isfinite(self.release_time):
            return self.release_time
        return self.profile.constant_after


@dataclass(frozen=True)
class Option:
    """A manoeuvre option. unit 'command' means rad (angle mode) or N m (torque mode)."""
    name: str
    unit: str
    doc: str
    default: object = None     # a value, or a dict {mode: value} for mode-dependent ones
    required: bool = False
    positive: bool = False     # must be > 0
    allow_inf: bool = False

    def default_for(self, mode: str):
        return self.default[mode] if isinstance(self.default, dict) else self.default

    def unit_for(self, mode: str) -> str:
        return self.unit.replace('command', COMMAND_UNITS[mode])


COMMON_OPTIONS = (
    Option('mode', '-', 'angle: steering-wheel angle commands; torque: driver torque commands',
           ANGLE),
    Option('speed', 'm/s', 'speed the manoeuvre is driven at (speed_cmd)', required=True),
    Option('duration', 's', 'manoeuvre length from the start of the profile; default: until the '
           f'command is constant, plus {SETTLE_TIME:g} s', positive=True),
    Option('release_time', 's', 'from this time on: torque mode, 0 N m (free control); '
           'inf = never', math.inf, allow_inf=True),
)
START_TIME = Option('start_time', 's', 'time of the profile start', 1.0)
AMPLITUDE = Option('amplitude', 'command', 'amplitude (the steady value for step and hold)',
                   required=True)
STEP_RATE = Option('rate', 'command/s', 'ramp rate of the step (angle: 500 deg/s, torque: '
                   '100 N m/s)', {ANGLE: math.radians(500.0), TORQUE: 100.0}, positive=True)


@dataclass(frozen=True)
class ManeuverType:
    """A named manoeuvre: its options and how they make a profile."""
    name: str
    standard: str
    doc: str
    options: tuple
    make_profile: Callable[[Mapping[str, float]], Profile]
    modes: tuple = MODES
    release_time: float = math.inf         # default of the common option release_time

    @property
    def all_options(self) -> tuple:
        return COMMON_OPTIONS + self.options

    def default(self, option: Option, mode: str):
        """The option's default for this manoeuvre in this mode (None: required or computed)."""
        return self.release_time if option.name == 'release_time' else option.default_for(mode)

    def build(self, given: Mapping[str, object]) -> Maneuver:
        """Check the given options (SI units; None or missing = default) -> Maneuver."""
        unknown = set(given) - {o.name for o in self.all_options}
        if unknown:
            raise ManeuverError(f"{self.name}: unknown option '{sorted(unknown)[0]}'")
        mode = str(given.get('mode') or self.modes[0])
        if mode not in self.modes:
            raise ManeuverError(f"{self.name}: option 'mode' = {mode!r} is not one of "
                                f"{', '.join(self.modes)}")
        values = {}
        for option in self.all_options[1:]:
            value = given.get(option.name)
            if value is None:
                value = self.default(option, mode)
            if value is None and option.required:
                raise ManeuverError(f"{self.name}: option '{option.name}' "
                                    f"[{option.unit_for(mode)}] is required")
            if value is not None:
                values[option.name] = _check(self.name, option, value, mode)
        maneuver = Maneuver(self.name, mode, self.make_profile(values), values['speed'],
                            math.inf, values['release_time'])
        duration = values.get('duration')
        if duration is None:
            end = maneuver.constant_after
            duration = end + SETTLE_TIME if math.isfinite(end) else OPEN_ENDED_DURATION
        return dataclasses.replace(maneuver, duration=duration)


def _check(maneuver: str, option: Option, value, mode: str) -> float:
    where = f"{maneuver}: option '{option.name}'"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ManeuverError(f'{where} must be a number [{option.unit_for(mode)}], got {value!r}')
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not option.allow_inf):
        raise ManeuverError(f'{where} must be finite, got {value!r}')
    if option.positive and value <= 0.0:
        raise ManeuverError(f'{where} = {value:g} {option.unit_for(mode)} must be > 0')
    if option.name in ('speed', 'start_time', 'release_time') and value < 0.0:
        raise ManeuverError(f'{where} = {value:g} {option.unit_for(mode)} must be >= 0')
    return value


def _step(o):
    rate = math.copysign(o['rate'], o['amplitude'])
    return Ramp(o['start_time'], rate, abs(o['amplitude']))


def _ramp(o):
    if o['rate'] == 0.0:
        raise ManeuverError("ramp_steer: option 'rate' must not be 0")
    return Ramp(o['start_time'], o['rate'], o['limit'])


def _sine(o):
    if math.isfinite(o['cycles']) and (2 * o['cycles']) % 1.0 != 0.0:
        raise ManeuverError(f"sine_steer: option 'cycles' = {o['cycles']:g} must be a whole "
                            'number of half periods (0.5, 1, 1.5, ...) or inf')
    return Sine(o['amplitude'], o['frequency'], o['start_time'], o['cycles'])


def _sweep(o):
    return Sweep(o['amplitude'], o['start_frequency'], o['end_frequency'], o['sweep_time'],
                 o['start_time'])


MANEUVERS: dict[str, ManeuverType] = {m.name: m for m in (
    ManeuverType(
        'step_steer', 'ISO 7401 step input',
        'fast ramp from 0 to the steady value `amplitude` at `rate`, starting at `start_time`',
        (AMPLITUDE, STEP_RATE, START_TIME), _step),
    ManeuverType(
        'ramp_steer', 'ISO 4138 (steady-state circular driving, slowly increasing steer)',
        'from `start_time` the command grows at `rate` (signed) up to +-`limit`',
        (Option('rate', 'command/s', 'ramp rate, signed (left positive)', required=True),
         START_TIME,
         Option('limit', 'command', 'largest |command|; inf = no limit', math.inf,
                positive=True, allow_inf=True)),
        _ramp),
    ManeuverType(
        'sine_steer', 'ISO 7401 sinusoidal input (one period) and continuous sine',
        '`amplitude` sin(2 pi `frequency` t) for `cycles` periods from `start_time`',
        (AMPLITUDE, Option('frequency', 'Hz', 'sine frequency', 0.5, positive=True),
         Option('cycles', '-', 'number of periods, a multiple of 0.5, or inf (continuous)', 1.0,
                positive=True, allow_inf=True), START_TIME), _sine),
    ManeuverType(
        'sweep_steer', 'ISO 7401 frequency response (swept sine)',
        'linear chirp of `amplitude` from `start_frequency` to `end_frequency` over `sweep_time`, '
        'ending at its next zero crossing',
        (AMPLITUDE,
         Option('start_frequency', 'Hz', 'frequency at the sweep start', 0.1, positive=True),
         Option('end_frequency', 'Hz', 'frequency at sweep_time', 4.0, positive=True),
         Option('sweep_time', 's', 'sweep length', 20.0, positive=True), START_TIME), _sweep),
    ManeuverType(
        'pulse_steer', 'ISO 7401 pulse input',
        'triangular pulse of peak `amplitude`, `width` wide, from `start_time`',
        (AMPLITUDE, Option('width', 's', 'pulse width (base of the triangle)', 0.4,
                           positive=True), START_TIME),
        lambda o: Pulse(o['amplitude'], o['width'], o['start_time'])),
    ManeuverType(
        'random_steer', 'ISO 7401 random input',
        'band-limited Gaussian random command of rms `rms`, cut off above `cutoff`, `length` '
        'long, seeded by `seed`, faded in and out over 1 s',
        (Option('rms', 'command', 'rms of the command', required=True, positive=True),
         Option('cutoff', 'Hz', 'highest frequency in the command', 3.0, positive=True),
         Option('length', 's', 'length of the random command', 60.0, positive=True),
         Option('seed', '-', 'random seed (a whole number)', 7401.0), START_TIME),
        lambda o: RandomSteer(o['rms'], o['cutoff'], o['length'], o['start_time'],
                              int(o['seed']))),
    ManeuverType(
        'hold', 'constant command (e.g. for ISO 4138 constant steering-wheel angle)',
        'the command `amplitude` from t = 0', (AMPLITUDE,), lambda o: Hold(o['amplitude'])),
    ManeuverType(
        'release', 'free control (Fig. 5.17: the wheel let go after steady cornering)',
        'step steer to `amplitude`, then from `release_time` torque mode with 0 N m',
        (AMPLITUDE, STEP_RATE, START_TIME), _step, modes=(ANGLE,), release_time=4.0),
)}


def build(name: str, options: Mapping[str, object]) -> Maneuver:
    """The manoeuvre `name` with the given options (SI units)."""
    if name not in MANEUVERS:
        raise ManeuverError(f"unknown manoeuvre '{name}' (one of {', '.join(MANEUVERS)})")
    return MANEUVERS[name].build(options)


class Runner:
    """Plays a Maneuver in the simulator's time.

    Call ``command(now, speed, steering_wheel)`` at every publish tick with the simulation time
    (s), the car's speed (m/s) and the simulator's latest (steering-wheel angle rad, torque N m).
    Until the speed is within SPEED_TOLERANCE of the manoeuvre speed the profile is held at
    t = 0; then it plays. The steady tail after the last change (duration - constant_after) is
    counted from when the simulator's outputs show the final command (a live simulator applies
    commands a little late); after it ``command`` returns None.
    """

    def __init__(self, maneuver: Maneuver):
        self.maneuver = maneuver
        self.start: Optional[float] = None
        self.applied: Optional[float] = None   # time the final command was seen applied

    def command(self, now: float, speed: float,
                steering_wheel: tuple[Optional[float], Optional[float]]) -> Optional[Command]:
        m = self.maneuver
        if self.start is None:
            if abs(speed - m.speed) > SPEED_TOLERANCE:
                return m.command(0.0)
            self.start = now
        t = now - self.start
        if self.applied is None and t >= m.constant_after and self._shows_final(steering_wheel):
            self.applied = now
        if t <= m.duration + 1e-9:
            return m.command(t)
        tail = m.duration - m.constant_after
        if tail <= 0.0 or (self.applied is not None and now - self.applied >= tail - 1e-9):
            return None
        return m.command(m.duration)

    def _shows_final(self, steering_wheel) -> bool:
        final = self.maneuver.command(self.maneuver.duration)
        value = steering_wheel[0 if final.mode == ANGLE else 1]
        return value is not None and abs(value - final.value) <= 1e-9 * max(1.0, abs(final.value))
