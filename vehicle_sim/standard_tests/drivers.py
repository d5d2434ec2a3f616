"""Closed-loop offline simulation and the drivers of the closed-loop standard tests.

The loop is deterministic and has no wall clock: a driver acts at a fixed control rate (default
100 Hz); between two of its decisions the model runs in one `model.run` call (RK4 at
simulation.physics_rate_hz). The driver sees only the model's outputs (model.OUTPUT_NAMES: what
a real car's sensors give: speed, yaw rate, sideslip, position, yaw angle, steering-wheel angle)
and the few car data a test driver is told (steering ratio, wheelbase), never tyre internals, so
the drivers work unchanged on any tyre model.

Commands: a steering-wheel angle is ramped linearly over the control period from the previous
command to the new one (first-order hold, as a steering robot moves), so the wheel rate is the
driver's and not a 100 Hz staircase; a driver torque (free control: 0 N m) and the speed command
are held over the period. A command with speed None releases the throttle: the car coasts (no
drive force; model.U_COAST, the node's coast_cmd) and the speed command is kept for later. Signs
ISO 8855 (left positive), SI units.

Drivers (callables `driver(t, y) -> Command | None`, None ends the run):
* CurvatureHold  holds a path curvature (ISO 4138 constant radius, steady cornering before a
                 release) with a CurvatureLoop: feed-forward iS l kappa plus an integral of the
                 curvature error, so in steady state yaw_rate/speed equals the target exactly.
* PathFollower   preview (pure-pursuit) path follower on a polyline, a CurvatureLoop inside
                 (aware of the steering lock and of the front axle's grip, with anti-windup),
                 with a speed law: hold the entry speed (ISO 3888-1) or coast after the entry
                 (ISO 3888-2; the law returns None: throttle released).
* Released       another driver until a release instant, then hands off (torque mode, 0 N m).
Open-loop profiles (known in advance) run through `run_profile`, one `model.run` call.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from .. import input_limits, model
from ..params import Params
from .catalogue import Series
from .simulate import direction_sign, options, series_from_outputs  # noqa: F401 (the modules')
from .validity import INPUT_LIMITED, NoAnswer

CONTROL_RATE_HZ = 100.0      # driver decisions per second (a steering robot's loop rate)
MIN_CURVATURE_SPEED = 1.0    # m/s: below this the measured curvature yaw_rate/speed is not used


@dataclass(frozen=True)
class Command:
    """One driver decision: angle mode unless steering_wheel_torque is given (torque mode)."""
    speed: Optional[float]                         # m/s, speed command; None = coast
    steering_wheel_angle: float = 0.0              # rad
    steering_wheel_torque: Optional[float] = None  # N m; 0.0 = hands off (free control)

    @property
    def coast(self) -> bool:
        """Throttle released: no drive force, the car slows by its tyres, rolling resistance
        and drag (5.11), and never speeds up."""
        return self.speed is None


Driver = Callable[[float, np.ndarray], Optional[Command]]


@dataclass
class Run:
    """A simulated run: outputs Y (rows: samples, columns: model.OUTPUT_NAMES) at times t;
    with what replays it: the model inputs applied at every physics step (U, one row per step
    from t = 0, as model.run takes them), the state it started from and the car."""
    t: np.ndarray
    Y: np.ndarray
    U: np.ndarray
    initial_state: np.ndarray
    params: Params
    # physics steps at which the driver asked for more than a limit (input_limits), per command
    saturated: dict = field(default_factory=dict)

    def saturated_time(self, name: str = 'steering_wheel_angle_cmd') -> float:
        """Seconds the driver's command was held at its limit (the steering lock by default)."""
        return self.saturated.get(name, 0) / self.params.simulation.physics_rate_hz

    def recording(self) -> dict:
        """The TestRun.extra entries that keep the run as a bag (vehicle_sim_test run records
        them through Session: vehicle_sim.ros.offline.record_inputs): 'input_table', 'initial_state',
        'params' (the car, simulation.initial_speed the run's start speed, so a node started
        from the bag's parameters to replay its commands starts at that speed)."""
        speed = float(self.initial_state[model.X_SPEED])
        return {'input_table': self.U, 'initial_state': self.initial_state,
                'params': self.params.replace(**{'simulation.initial_speed': speed})}

    def signal(self, name: str) -> np.ndarray:
        return self.Y[:, model.OUTPUT_NAMES.index(name)]

    def series(self) -> Series:
        """The catalogue's time series (the signals a KPI reads)."""
        return series_from_outputs(self.t, self.Y)

    @property
    def status(self) -> int:
        """The model status bits, or-ed over the run (model.STATUS_*)."""
        return int(np.bitwise_or.reduce(self.Y[:, model.Y_STATUS].astype(np.int64)))


def _steps_per(rate_hz: float, p: Params, what: str) -> int:
    ratio = p.simulation.physics_rate_hz / rate_hz
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * ratio:
        raise ValueError(f'{what} = {rate_hz:g} Hz must divide simulation.physics_rate_hz = '
                         f'{p.simulation.physics_rate_hz:g} Hz')
    return n


def _start(p: Params, speed: float, state: Optional[np.ndarray]):
    P = model.pack(p)
    x = model.initial_state(p, speed) if state is None else np.array(state, dtype=float)
    u = model.inputs(speed=speed)
    y0 = np.empty(model.NY)
    model.outputs(x, u, P, y0)
    return P, x, u, y0


def simulate(p: Params, driver: Driver, duration: float, speed: float, *,
             control_rate_hz: float = CONTROL_RATE_HZ, log_rate_hz: Optional[float] = None,
             state: Optional[np.ndarray] = None) -> Run:
    """Run `driver` in closed loop on the car for up to `duration` s, starting straight at
    `speed` (m/s; or from `state`). Outputs are logged at log_rate_hz (default: every physics
    step), the first row at t = 0 before any input. The driver ends the run early by returning
    None. Deterministic: the same inputs give the same run bit for bit."""
    h = 1.0 / p.simulation.physics_rate_hz
    n_tick = _steps_per(control_rate_hz, p, 'control_rate_hz')
    dec = 1 if log_rate_hz is None else _steps_per(log_rate_hz, p, 'log_rate_hz')
    if n_tick % dec:
        raise ValueError(f'log_rate_hz = {log_rate_hz:g} Hz must be a multiple of '
                         f'control_rate_hz = {control_rate_hz:g} Hz')
    P, x, u, y = _start(p, speed, state)
    x0 = x.copy()
    n_ticks = int(math.ceil(duration * control_rate_hz - 1e-9))
    per_tick = n_tick // dec
    Y = np.empty((1 + n_ticks * per_tick, model.NY))
    Y[0] = y
    U = np.tile(u, (n_tick, 1))
    applied = []                         # every tick's inputs, kept to replay the run
    ramp = np.arange(1, n_tick + 1) / n_tick
    angle = float(y[model.Y_SW_ANGLE])
    rows = 1
    saturated = {'steering_wheel_angle_cmd': 0, 'steering_wheel_torque_cmd': 0}
    for i in range(n_ticks):
        cmd = driver(i * n_tick * h, y)
        if cmd is None:
            break
        if cmd.steering_wheel_torque is not None:
            torque, note = input_limits.saturate(p, 'steering_wheel_torque_cmd',
                                                 cmd.steering_wheel_torque)
            if note is not None:
                saturated['steering_wheel_torque_cmd'] += n_tick
            U[:, model.U_MODE] = model.MODE_TORQUE
            U[:, model.U_SW_TORQUE] = torque
            # the angle input holds its last value (unused in torque mode; the Session of a
            # replay holds it too, so the recorded inputs are these)
            U[:, model.U_SW_ANGLE] = U[-1, model.U_SW_ANGLE]
        else:
            if U[0, model.U_MODE] == model.MODE_TORQUE:
                angle = float(y[model.Y_SW_ANGLE])       # take the wheel where it is
            # a driver at the steering lock is held there (the Session's limit, so the kept
            # bag replays the same inputs)
            target, note = input_limits.saturate(p, 'steering_wheel_angle_cmd',
                                                 cmd.steering_wheel_angle)
            if note is not None:
                saturated['steering_wheel_angle_cmd'] += n_tick
            U[:, model.U_MODE] = model.MODE_ANGLE
            U[:, model.U_SW_ANGLE] = angle + (target - angle) * ramp
            angle = target
        if cmd.coast:
            U[:, model.U_COAST] = 1.0        # U_SPEED holds the last speed command
        else:
            U[:, model.U_SPEED] = cmd.speed
            U[:, model.U_COAST] = 0.0
        model.run(x, U, P, h, n_tick, Y[rows:rows + per_tick], dec)
        applied.append(U.copy())
        rows += per_tick
        y = Y[rows - 1]
    t = np.arange(rows) * (dec * h)
    table = np.concatenate(applied) if applied else np.empty((0, model.NU))
    return Run(t, Y[:rows].copy(), table, x0, p, {k: v for k, v in saturated.items() if v})


def run_profile(p: Params, steering_wheel_angle: np.ndarray, speed: np.ndarray, *,
                torque_from: Optional[int] = None, coast_from: Optional[int] = None,
                state: Optional[np.ndarray] = None) -> Run:
    """An open-loop run: one steering-wheel angle and speed command per physics step (arrays of
    n steps), in one model.run call. From step `torque_from` on the wheel is released (torque
    mode, 0 N m), from step `coast_from` on the throttle (U_COAST: the car coasts, the speed
    commands from there on are not used). Starts straight at speed[0] (or from `state`); rows at
    every step, t = 0 first.
    A profile past the steering lock raises NoAnswer('input_limited'): the test's input cannot
    be driven on this car.
    """
    n = len(steering_wheel_angle)
    h = 1.0 / p.simulation.physics_rate_hz
    P, x, u, y0 = _start(p, float(speed[0]), state)
    x0 = x.copy()
    U = np.tile(u, (n, 1))
    U[:, model.U_SW_ANGLE] = steering_wheel_angle
    U[:, model.U_SPEED] = speed
    if coast_from is not None:
        U[coast_from:, model.U_COAST] = 1.0
    if torque_from is not None:
        U[torque_from:, model.U_MODE] = model.MODE_TORQUE
        U[torque_from:, model.U_SW_TORQUE] = 0.0
        # the angle input holds the last commanded one (unused in torque mode), as in a replay
        U[torque_from:, model.U_SW_ANGLE] = U[torque_from - 1, model.U_SW_ANGLE] \
            if torque_from > 0 else 0.0
    U, saturated = input_limits.limit_table(p, U)
    if saturated:
        raise NoAnswer(INPUT_LIMITED, 'the prescribed input exceeds the car\'s limits: '
                       + input_limits.describe(saturated, p, p.simulation.physics_rate_hz),
                       {'speed': float(speed[0])})
    Y = np.empty((n + 1, model.NY))
    Y[0] = y0
    model.run(x, U, P, h, n, Y[1:], 1)
    return Run(np.arange(n + 1) * h, Y, U, x0, p)


# ----------------------------------------------------------------------------------------------
# drivers
# ----------------------------------------------------------------------------------------------

class CurvatureLoop:
    """Holds a path curvature kappa (1/m, + = left) with the steering-wheel angle:

    delta_H = clip(iS l kappa + I, low, high),  dI/dt = k_I iS l (kappa - yaw_rate / v):
    the kinematic (Ackermann) angle as feed-forward and an integral of the curvature error,
    which supplies the car's self-steer (understeer or oversteer) whatever the tyres; in steady
    state yaw_rate / v = kappa exactly. k_I (1/s) sets how fast it converges (a time constant
    of (l + K v^2) / (k_I l) for a car of stability factor K).

    Limits (`low`, `high`), as a test driver knows them:
    * lock: the steering lock (steering.max_wheel_angle, rad at the wheel): no command beyond.
    * grip (when cg_to_front_axle and max_front_slip are given): the front wheels are not
      steered more than max_front_slip (rad) beyond the direction the front axle moves,
      beta + lF yaw_rate / v (sideslip and yaw rate are measured, lF is a car datum), i.e.
      |delta_H / iS - beta - lF r / v| <= max_front_slip. Road-car tyres give their most side
      force at 3-8 deg of slip (Pacejka, Tyre and Vehicle Dynamics, ch. 1); steering further
      only loses grip, so a test driver at the limit does not (a linear tyre reaches 0.1 rad
      only far beyond any road car's grip: 22 kN on a 220 kN/rad front axle, 2.6 g for the
      Table 5.2 car). delta_H / iS stands for the road-wheel angle (no compliance).
    Anti-windup: while the command is held at a limit the integral does not integrate an error
    that pushes it further into that limit (conditional integration), and an integral that by
    itself holds the command beyond the limit is pulled back to it (back-calculation), so the
    driver leaves the limit as soon as the path asks for less, without unwinding seconds of
    accumulated error. `held` counts the decisions at each limit ('lock', 'grip')."""

    def __init__(self, steering_ratio: float, wheelbase: float, integral_gain: float = 2.0,
                 lock: float = math.inf, cg_to_front_axle: Optional[float] = None,
                 max_front_slip: Optional[float] = None):
        if not lock > 0.0:
            raise ValueError(f'lock = {lock!r} rad must be > 0 (steering.max_wheel_angle)')
        if max_front_slip is not None and not max_front_slip > 0.0:
            raise ValueError(f'max_front_slip = {max_front_slip!r} rad must be > 0')
        self.ratio = steering_ratio
        self.gain = steering_ratio * wheelbase
        self.integral_gain = integral_gain
        self.lock = lock
        self.front = cg_to_front_axle
        self.max_front_slip = max_front_slip
        self.integral = 0.0
        self.held = {'lock': 0, 'grip': 0}
        self._t: Optional[float] = None

    def limits(self, y: np.ndarray) -> tuple[float, float, str, str]:
        """(low, high, what sets low, what sets high): the command's range now."""
        low, high, why_low, why_high = -self.lock, self.lock, 'lock', 'lock'
        v = y[model.Y_SPEED]
        if self.max_front_slip is not None and self.front is not None \
                and v > MIN_CURVATURE_SPEED:
            course = self.ratio * (y[model.Y_SIDESLIP] + self.front * y[model.Y_YAW_RATE] / v)
            g_low = course - self.ratio * self.max_front_slip
            g_high = course + self.ratio * self.max_front_slip
            # within the lock (a spinning car's course may point beyond it)
            if g_low > low:
                low, why_low = min(g_low, self.lock), 'grip'
            if g_high < high:
                high, why_high = max(g_high, -self.lock), 'grip'
        return low, high, why_low, why_high

    def steering_wheel_angle(self, t: float, y: np.ndarray, kappa: float) -> float:
        """The angle (rad) that holds curvature kappa within the limits; advances the integral
        to time t."""
        dt = 0.0 if self._t is None else t - self._t
        self._t = t
        v = y[model.Y_SPEED]
        ff = self.gain * kappa
        low, high, why_low, why_high = self.limits(y)
        if v > MIN_CURVATURE_SPEED:
            step = dt * self.integral_gain * self.gain * (kappa - y[model.Y_YAW_RATE] / v)
            wanted = ff + self.integral
            # conditional integration: not further into a limit the command is held at
            if not ((wanted >= high and step > 0.0) or (wanted <= low and step < 0.0)):
                self.integral += step
        wanted = ff + self.integral
        if wanted >= high:                   # held at the limit (asked for it or more)
            self.held[why_high] += 1
            if self.integral > 0.0:          # back-calculation, never past zero
                self.integral = max(high - ff, 0.0) if high > 0.0 else self.integral
        elif wanted <= low:
            self.held[why_low] += 1
            if self.integral < 0.0:
                self.integral = min(low - ff, 0.0) if low < 0.0 else self.integral
        return float(min(max(wanted, low), high))


class CurvatureHold:
    """Holds the path curvature kappa(t) (1/m) at the speed speed(t) (m/s): CurvatureLoop."""

    def __init__(self, curvature: Callable[[float], float], speed: Callable[[float], float],
                 steering_ratio: float, wheelbase: float, integral_gain: float = 2.0,
                 lock: float = math.inf):
        self.curvature, self.speed = curvature, speed
        self.loop = CurvatureLoop(steering_ratio, wheelbase, integral_gain, lock)

    def __call__(self, t: float, y: np.ndarray) -> Command:
        return Command(speed=self.speed(t),
                       steering_wheel_angle=self.loop.steering_wheel_angle(t, y,
                                                                           self.curvature(t)))


class Polyline:
    """A path through points (N x 2, m, earth-fixed), parametrised by arc length s."""

    def __init__(self, points: np.ndarray):
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise ValueError('path: points must be an (N >= 2) x 2 array of x, y in m')
        seg = np.hypot(*np.diff(pts, axis=0).T)
        if np.any(seg <= 0.0):
            raise ValueError('path: consecutive points must differ')
        self.points = pts
        self.s = np.concatenate(([0.0], np.cumsum(seg)))
        self.length = float(self.s[-1])
        self._i = 0

    def point(self, s: float) -> tuple[float, float]:
        """The point at arc length s; beyond the ends the path continues straight."""
        i = int(np.clip(np.searchsorted(self.s, s) - 1, 0, len(self.s) - 2))
        p0, p1 = self.points[i], self.points[i + 1]
        f = (s - self.s[i]) / (self.s[i + 1] - self.s[i])
        return float(p0[0] + f * (p1[0] - p0[0])), float(p0[1] + f * (p1[1] - p0[1]))

    def project(self, x: float, y: float) -> float:
        """Arc length of the point of the path nearest (x, y), searched forward from the last
        projection (a driver's progress along the path is monotonic)."""
        lo = max(self._i - 2, 0)
        hi = min(self._i + 50, len(self.points) - 1)
        p0, d = self.points[lo:hi], np.diff(self.points[lo:hi + 1], axis=0)
        f = np.clip(((x - p0[:, 0]) * d[:, 0] + (y - p0[:, 1]) * d[:, 1])
                    / np.einsum('ij,ij->i', d, d), 0.0, 1.0)
        dist = np.hypot(p0[:, 0] + f * d[:, 0] - x, p0[:, 1] + f * d[:, 1] - y)
        k = int(np.argmin(dist))
        self._i = lo + k
        s = self.s[self._i] + f[k] * (self.s[self._i + 1] - self.s[self._i])
        if k == len(dist) - 1 and f[k] >= 1.0:        # beyond the last point: straight on
            s += float(np.dot([x, y] - self.points[-1], d[-1]) / np.linalg.norm(d[-1]))
        return float(s)


class PathFollower:
    """Preview path follower: aims at the path point `preview` m ahead (pure pursuit in the
    direction of travel, yaw + sideslip), whose circle through the car has curvature
    kappa = 2 y_local / d^2, and holds that curvature with a CurvatureLoop. The preview
    distance is preview_time * v, at least min_preview. speed(t, y) is the speed law.
    Tuning (ISO 3888): preview_time 0.3 s keeps the loop stable with the simple and complex
    steering at 80 km/h (0.2 s does not), longer previews cut the lanes' corners; min_preview
    3 m (about a wheelbase) keeps the target ahead of the front axle at low speed; k_I 2 1/s
    settles the self-steer in about (l + K v^2) / (2 l) s, fast against a 1-2 s lane change and
    slow against the car's yaw response. lock = steering.max_wheel_angle and, for the grip
    limit, cg_to_front_axle and max_front_slip go to the loop (CurvatureLoop)."""

    def __init__(self, path: Polyline, speed: Callable[[float, np.ndarray], Optional[float]],
                 steering_ratio: float, wheelbase: float, preview_time: float = 0.3,
                 min_preview: float = 3.0, integral_gain: float = 2.0, lock: float = math.inf,
                 cg_to_front_axle: Optional[float] = None,
                 max_front_slip: Optional[float] = None):
        self.loop = CurvatureLoop(steering_ratio, wheelbase, integral_gain, lock,
                                  cg_to_front_axle, max_front_slip)
        self.path, self.speed_law = path, speed
        self.preview_time, self.min_preview = preview_time, min_preview

    def __call__(self, t: float, y: np.ndarray) -> Command:
        px, py = float(y[model.Y_POS_X]), float(y[model.Y_POS_Y])
        v = float(y[model.Y_SPEED])
        s = self.path.project(px, py)
        tx, ty = self.path.point(s + max(self.min_preview, self.preview_time * v))
        course = float(y[model.Y_YAW] + y[model.Y_SIDESLIP])
        dx, dy = tx - px, ty - py
        lateral = -math.sin(course) * dx + math.cos(course) * dy
        kappa = 2.0 * lateral / (dx * dx + dy * dy)
        return Command(speed=self.speed_law(t, y),
                       steering_wheel_angle=self.loop.steering_wheel_angle(t, y, kappa))


def hold_speed(speed: float) -> Callable[[float, np.ndarray], float]:
    """Speed law: hold `speed` (m/s) throughout (ISO 3888-1)."""
    return lambda t, y: speed


def coast_after(speed: float, x_release: float) -> Callable[[float, np.ndarray], Optional[float]]:
    """Speed law: hold `speed` until the CG passes x = x_release (m), then release the throttle
    for good (None: the car coasts, slowed by its tyre forces' longitudinal components, rolling
    resistance and drag; vehicle.rolling_resistance, drag_area)."""
    released = [False]

    def law(t: float, y: np.ndarray) -> Optional[float]:
        released[0] = released[0] or y[model.Y_POS_X] >= x_release
        return None if released[0] else speed
    return law


class Released:
    """`driver` until t_release (s), then hands off: torque mode with 0 N m (free control),
    with the driver's last speed command (or still coasting)."""

    def __init__(self, driver: Driver, t_release: float):
        self.driver, self.t_release = driver, t_release
        self.speed: Optional[float] = 0.0     # the last speed command (None: coasting)

    def __call__(self, t: float, y: np.ndarray) -> Optional[Command]:
        if t < self.t_release - 1e-9:
            cmd = self.driver(t, y)
            if cmd is not None:
                self.speed = cmd.speed
            return cmd
        return Command(speed=self.speed, steering_wheel_torque=0.0)

