"""ISO 3888-1:2018 double lane change and ISO 3888-2:2011 obstacle avoidance (closed loop).

Track (MANEUVERS_AND_KPIS.md section 6; w = vehicle.width, x along the track from the entry
gate, y to the left, lanes given for a left lane change, mirrored for the right one):

  ISO 3888-1   lane 1  x   0..15   width 1.1 w + 0.25   centred on y = 0
               lane 3  x  45..70   width 1.2 w + 0.25   near boundary `side_lane_offset`
                                                        (3.5 m) beside the entry centreline
               lane 5  x  95..125  width 1.3 w + 0.25   right boundary on lane 1's (sections 5
                                                        and 6 have the same lane: one lane here)
  ISO 3888-2   lane 1  x   0..12   width 1.1 w + 0.25   centred on y = 0
               lane 3  x 25.5..36.5 width w + 1         `side_lane_gap` (1 m) between lane 1's
                                                        left and lane 3's right boundary
               lane 5  x  49..61   width max(1.3 w + 0.25, 3 m), right boundary on lane 1's
Cones stand on the lane boundaries (the track limits touch the cone bases), at both ends of
every lane and at most `cone_spacing` apart.

Driver: the preview path follower of drivers.py on a reference path through the lanes: the path
of least squared curvature (second differences of y(x)) that keeps the CG inside every lane
shrunk by w/2 plus a margin (`path_margin`, at most a third of the lane's free width). It uses
the lanes' width like a test driver does; a path through the lane centres would need twice the
lateral acceleration in ISO 3888-2. The driver knows the steering lock (steering.max_wheel_angle)
and keeps the front wheels within `max_front_slip` (0.10 rad, 5.7 deg) of the front axle's
course, with anti-windup on both (drivers.CurvatureLoop). Speed: ISO 3888-1 holds the entry
speed; ISO 3888-2 enters at the test speed and releases the throttle at the entry gate: it
coasts (no drive force; it slows by its tyres' longitudinal force components, rolling
resistance and drag).

Status of the run at the test speed (status_of): a pass with the driver at the lock is
`input_limited` (no KPI: they would come from a saturated driver); a fail is `failed gate`
whatever limit the driver sat at (the car could not follow with full grip or full lock: a
result), and the message says how long it sat at the lock and at its grip limit.

Pass/fail: at every sample the body (a w x vehicle.length rectangle centred on the wheelbase
midpoint, turned by the yaw angle) must keep every body corner inside the lane of any lane
section it is over, and no cone may lie inside the body (which catches an edge crossing a lane
end). KPIs: passed; lane_1_passed, lane_3_passed, lane_5_passed; minimum_clearance (m, the
smallest distance of a body corner inside a lane to that lane's boundary, negative = outside);
max_entry_speed (m/s, the highest entry speed passed cleanly (never at the lock): a grid
`search_step` apart over `search_speeds` brackets it, bisection narrows the bracket to
`search_resolution`; null with a note in the message when the lowest speed fails, the highest
passes or pass/fail is not monotone on the grid); peak |dH|, |dH rate|, |MH|,
|ay|, |yaw rate|, |beta|; entry and exit speed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Optional

import numpy as np

from .. import model
from ..constants import KMH
from ..params import SPECS, Params
from . import drivers
from .catalogue import Series, StandardTest, TestRun
from .validity import INPUT_LIMITED, OK

STANDARDS = {'iso3888-1': 'ISO 3888-1:2018', 'iso3888-2': 'ISO 3888-2:2011'}
SIGNALS = ('steering_wheel_angle', 'yaw_rate', 'lateral_acceleration', 'speed', 'x', 'y')


@dataclass(frozen=True)
class Lane:
    """One lane section of the track: x_start..x_end (m), y_low..y_high (m)."""
    name: str
    x_start: float
    x_end: float
    y_low: float
    y_high: float


def lanes(test: str, vehicle_width: float, side_lane_offset: float = 3.5,
          side_lane_gap: float = 1.0, direction: str = 'left') -> list[Lane]:
    """The lane sections of ISO 3888-1 or -2 for a car of the given width (m)."""
    w = vehicle_width
    if not 0.0 < w < 10.0:
        raise ValueError(f'vehicle width {w!r} m must be in (0, 10) m')
    if test == 'iso3888-1':
        wa, wb, wc = 1.1 * w + 0.25, 1.2 * w + 0.25, 1.3 * w + 0.25
        b_centre = side_lane_offset + wb / 2.0
        spans = ((0.0, 15.0), (45.0, 70.0), (95.0, 125.0))
    elif test == 'iso3888-2':
        wa, wb, wc = 1.1 * w + 0.25, w + 1.0, max(1.3 * w + 0.25, 3.0)
        b_centre = wa / 2.0 + side_lane_gap + wb / 2.0
        spans = ((0.0, 12.0), (25.5, 36.5), (49.0, 61.0))
    else:
        raise ValueError(f"unknown lane-change test {test!r} (iso3888-1 or iso3888-2)")
    c_centre = (wc - wa) / 2.0              # right boundary on the entry lane's
    out = []
    for name, (x0, x1), centre, width in zip(('lane_1', 'lane_3', 'lane_5'), spans,
                                             (0.0, b_centre, c_centre), (wa, wb, wc)):
        lo, hi = centre - width / 2.0, centre + width / 2.0
        if direction == 'right':
            lo, hi = -hi, -lo
        out.append(Lane(name, x0, x1, lo, hi))
    return out


def cones(track: list[Lane], cone_spacing: float = 3.0) -> np.ndarray:
    """Cone positions (M x 2, m) on both boundaries of every lane, ends included."""
    pts = []
    for lane in track:
        n = max(2, int(math.ceil((lane.x_end - lane.x_start) / cone_spacing - 1e-9)) + 1)
        for x in np.linspace(lane.x_start, lane.x_end, n):
            pts += [(x, lane.y_low), (x, lane.y_high)]
    return np.array(pts)


def reference_path(track, vehicle_width: float, front: float, rear: float,
                   path_margin: float = 0.15, approach: float = 30.0, run_out: float = 30.0,
                   dx: float = 1.0) -> np.ndarray:
    """The CG path (N x 2, m, one point every dx) of least squared curvature that keeps the
    body outline inside the lanes with a margin (path_margin, at most a third of a lane's free
    width): straight on y = 0 up to x = -approach/2, free after the last lane, to
    last lane + run_out. The body (ends `front` ahead of and `rear` behind the CG) is turned by
    the path's slope; each CG position over a lane constrains the body's two extreme points
    over it (corners, or where a side crosses the lane's end), linear in y. With the curvatures
    k = y''(x) as unknowns the squared-curvature objective is |k|^2, a least-distance problem,
    solved exactly by non-negative least squares (Lawson and Hanson, ch. 23)."""
    return _reference_path(tuple(track), vehicle_width, front, rear, path_margin, approach,
                           run_out, dx).copy()


@lru_cache(maxsize=64)
def _reference_path(track, w, front, rear, margin, approach, run_out, dx):
    from scipy.optimize import nnls

    x = np.arange(-approach / 2.0, track[-1].x_end + run_out + dx / 2, dx)
    n = x.size
    # y = S k: y_0 = y_1 = 0 (straight), y_{i+2} = 2 y_{i+1} - y_i + dx^2 k_i
    S = np.zeros((n, n - 2))
    for j in range(n - 2):
        S[j + 2:, j] = dx * dx * np.arange(1, n - j - 1)
    rows, low, high = [], [], []
    for lane in track:
        free = (lane.y_high - lane.y_low) - w
        if free <= 0.0:
            raise ValueError(f'{lane.name}: the car ({w:g} m) is wider than the lane')
        m = min(margin, free / 3.0)
        for i in range(1, n - 1):
            a, b = max(-rear, lane.x_start - x[i]), min(front, lane.x_end - x[i])
            for xi in sorted({a, b}) if a <= b else ():
                # body point xi ahead of the CG: y_i + xi * slope_i, slope by central difference
                row = np.zeros(n)
                row[i], row[i + 1], row[i - 1] = 1.0, xi / (2 * dx), -xi / (2 * dx)
                rows.append(row)
                low.append(lane.y_low + w / 2 + m)
                high.append(lane.y_high - w / 2 - m)
    A = np.array(rows) @ S
    G = np.vstack((A, -A))
    h = np.concatenate((low, -np.asarray(high)))
    # least distance: min |k| s.t. G k >= h  <=>  NNLS min |E u - f|, E = [G^T; h^T], f = e_n
    E = np.vstack((G.T, h[None, :]))
    f = np.zeros(E.shape[0])
    f[-1] = 1.0
    u, _ = nnls(E, f, maxiter=50 * E.shape[1])
    r = E @ u - f
    if abs(r[-1]) < 1e-12:
        raise ValueError('no path fits the lanes (path_margin too large for the car?)')
    k = -r[:-1] / r[-1]
    y = S @ k
    path = np.column_stack((np.concatenate(([-approach], x)), np.concatenate(([0.0], y))))
    return path


def cone_layout(test_name: str, vehicle_width: float, direction: str = 'left',
                vehicle_length: float = SPECS['vehicle.length'].default,
                **options) -> tuple[np.ndarray, np.ndarray]:
    """(reference centre path N x 2, cones M x 2), x/y in m, for 'iso3888-1' or 'iso3888-2'.

    The path is the CG path this module's driver follows (see reference_path), for a body of
    vehicle_length centred on the CG; options: side_lane_offset, side_lane_gap, cone_spacing,
    path_margin, approach. x = 0 is the entry gate; the path starts `approach` m before it."""
    o = {'side_lane_offset': 3.5, 'side_lane_gap': 1.0, 'cone_spacing': 3.0,
         'path_margin': 0.15, 'approach': 30.0, **options}
    track = lanes(test_name, vehicle_width, o['side_lane_offset'], o['side_lane_gap'],
                  direction)
    half = vehicle_length / 2.0
    return (reference_path(track, vehicle_width, half, half, o['path_margin'], o['approach']),
            cones(track, o['cone_spacing']))


# ----------------------------------------------------------------------------------------------
# gate check and KPIs
# ----------------------------------------------------------------------------------------------

def body_ends(cg_to_front_axle: float, cg_to_rear_axle: float, vehicle_length: float
              ) -> tuple[float, float]:
    """(front, rear): how far the body reaches ahead of and behind the CG (m), the body centred
    on the wheelbase midpoint (equal overhangs)."""
    overhang = (vehicle_length - cg_to_front_axle - cg_to_rear_axle) / 2.0
    return cg_to_front_axle + overhang, cg_to_rear_axle + overhang


def body_corners(x, y, yaw, front: float, rear: float, width: float) -> np.ndarray:
    """Body corners (n x 4 x 2): front left, front right, rear right, rear left; front and rear
    are the distances of the body's ends ahead of and behind the CG (m)."""
    local = np.array([(front, width / 2), (front, -width / 2), (-rear, -width / 2),
                      (-rear, width / 2)])
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    cx = np.asarray(x)[:, None] + c * local[:, 0] - s * local[:, 1]
    cy = np.asarray(y)[:, None] + s * local[:, 0] + c * local[:, 1]
    return np.stack((cx, cy), axis=-1)


def gate_check(x, y, yaw, track: list[Lane], cone_positions: np.ndarray, front: float,
               rear: float, width: float) -> dict[str, Any]:
    """Pass/fail of a CG path (x, y, yaw: arrays, m and rad) against the lanes and cones:
    per lane, every body corner over it inside it and none of its cones inside the body."""
    x, y, yaw = (np.asarray(a, dtype=float) for a in (x, y, yaw))
    corners = body_corners(x, y, yaw, front, rear, width)
    out: dict[str, Any] = {}
    clearance = math.inf
    for lane in track:
        cx, cy = corners[..., 0], corners[..., 1]
        over = (cx >= lane.x_start) & (cx <= lane.x_end)
        margin = np.minimum(cy - lane.y_low, lane.y_high - cy)[over]
        lane_min = float(margin.min()) if margin.size else math.inf
        # cones of this lane inside the body rectangle (body frame test)
        own = cone_positions[(cone_positions[:, 0] >= lane.x_start - 1e-9)
                             & (cone_positions[:, 0] <= lane.x_end + 1e-9)]
        dx = own[None, :, 0] - x[:, None]
        dy = own[None, :, 1] - y[:, None]
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        hit = bool(np.any((lx < front) & (lx > -rear) & (np.abs(ly) < width / 2)))
        # a lane the body never reached is not passed (a run or record that ends early)
        out[f'{lane.name}_passed'] = bool(margin.size and lane_min >= 0.0 and not hit)
        clearance = min(clearance, lane_min)
    out['passed'] = all(out[f'{lane.name}_passed'] for lane in track)
    out['minimum_clearance'] = clearance if math.isfinite(clearance) else None
    return out


def _peak(a) -> Optional[float]:
    return None if a is None else float(np.max(np.abs(a)))


def _direction(series: Series) -> str:
    """The side the car swerves to first: where its lateral position goes furthest."""
    y = series.signal('y')
    return 'left' if np.max(y) >= -np.min(y) else 'right'


def evaluate(series: Series, test: str, vehicle_width: float, vehicle_length: float,
             cg_to_front_axle: float, cg_to_rear_axle: float, yaw=None,
             side_lane_offset: float = 3.5,
             side_lane_gap: float = 1.0, cone_spacing: float = 3.0,
             direction: Optional[str] = None) -> dict[str, Any]:
    """KPIs of one lane-change run. The yaw angle comes from `yaw` if given, else from the
    integral of the yaw rate (started at 0: the car enters straight along x). Body: width and
    length (m), centred on the wheelbase midpoint; the CG lies cg_to_front_axle behind the
    front axle."""
    missing = series.missing(SIGNALS)
    if missing:
        raise ValueError(f"{test}: missing signal(s) {', '.join(missing)}")
    t = np.asarray(series.t, dtype=float)
    if yaw is None:
        r = np.asarray(series.signal('yaw_rate'), dtype=float)
        yaw = np.concatenate(([0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(t))))
    if direction is None:
        direction = _direction(series)
    track = lanes(test, vehicle_width, side_lane_offset, side_lane_gap, direction)
    front, rear = body_ends(cg_to_front_axle, cg_to_rear_axle, vehicle_length)
    x, y = series.signal('x'), series.signal('y')
    on = (x >= -front) & (x <= track[-1].x_end + rear)
    if not np.any(on):
        raise ValueError(f'{test}: the car never reaches the track (x = 0..'
                         f'{track[-1].x_end:g} m)')
    kp = gate_check(x[on], y[on], np.asarray(yaw)[on], track,
                    cones(track, cone_spacing), front, rear, vehicle_width)
    sw = np.asarray(series.steering_wheel_angle, dtype=float)
    rate = np.gradient(sw, t)
    v = np.asarray(series.speed, dtype=float)
    kp.update({
        'steering_wheel_angle_peak': _peak(sw[on]),
        'steering_wheel_rate_peak': _peak(rate[on]),
        'steering_wheel_torque_peak': None if series.steering_wheel_torque is None
        else _peak(np.asarray(series.steering_wheel_torque)[on]),
        'lateral_acceleration_peak': _peak(np.asarray(series.lateral_acceleration)[on]),
        'yaw_rate_peak': _peak(np.asarray(series.yaw_rate)[on]),
        'sideslip_angle_peak': None if series.sideslip_angle is None
        else _peak(np.asarray(series.sideslip_angle)[on]),
        'entry_speed': float(np.interp(0.0, x, v)),
        'exit_speed': float(np.interp(track[-1].x_end, x, v)),
    })
    return kp


# ----------------------------------------------------------------------------------------------
# procedure
# ----------------------------------------------------------------------------------------------

COMMON = {'vehicle_width': None, 'vehicle_length': None, 'side_lane_offset': 3.5,
          'side_lane_gap': 1.0, 'cone_spacing': 3.0, 'path_margin': 0.15, 'approach': 30.0,
          'preview_time': 0.3, 'min_preview': 3.0, 'integral_gain': 2.0,
          'control_rate_hz': 100.0, 'max_front_slip': 0.10,
          'search_speeds': (40.0 * KMH, 160.0 * KMH), 'search_step': 10.0 * KMH, 'search_resolution': 0.1 * KMH}
DEFAULTS = {'iso3888-1': {**COMMON, 'speed': 80.0 * KMH},
            'iso3888-2': {**COMMON, 'speed': 60.0 * KMH}}
EVALUATION_KEYS = ('vehicle_width', 'vehicle_length', 'side_lane_offset', 'side_lane_gap',
                   'cone_spacing')


def _options(test: str, params: Optional[Params], overrides: dict) -> dict:
    o = drivers.options(test, DEFAULTS[test], overrides)
    if params is not None:
        if o['vehicle_width'] is None:
            o['vehicle_width'] = params.vehicle.width
        if o['vehicle_length'] is None:
            o['vehicle_length'] = params.vehicle.length
        if o['vehicle_length'] < params.wheelbase:
            raise ValueError(f"{test}: vehicle length {o['vehicle_length']:g} m is shorter than "
                             f'the wheelbase {params.wheelbase:g} m (vehicle.length)')
    return o


def drive(params: Params, test: str, direction: str, speed: float, o: dict,
          with_held: bool = False):
    """One run through the track at entry speed `speed` (m/s): (run, the path followed), and
    with_held: the driver's decisions at each of its limits (CurvatureLoop.held) too."""
    track = lanes(test, o['vehicle_width'], o['side_lane_offset'], o['side_lane_gap'],
                  direction)
    front, rear = body_ends(params.vehicle.cg_to_front_axle, params.vehicle.cg_to_rear_axle,
                            o['vehicle_length'])
    path = drivers.Polyline(reference_path(track, o['vehicle_width'], front, rear,
                                           o['path_margin'], o['approach']))
    if test == 'iso3888-2':
        law = drivers.coast_after(speed, 0.0)
    else:
        law = drivers.hold_speed(speed)
    follower = drivers.PathFollower(path, law, params.steering.ratio, params.wheelbase,
                                    o['preview_time'], o['min_preview'], o['integral_gain'],
                                    params.steering.max_wheel_angle,
                                    params.vehicle.cg_to_front_axle, o['max_front_slip'])
    x_end = track[-1].x_end + params.vehicle.length

    def driver(t, y):
        return None if y[model.Y_POS_X] >= x_end else follower(t, y)
    state = model.initial_state(params, speed)
    state[model.X_POS_X] = -o['approach']
    duration = (o['approach'] + x_end) / max(speed * 0.5, 1.0)
    run = drivers.simulate(params, driver, duration, speed, state=state,
                           control_rate_hz=o['control_rate_hz'])
    return (run, path.points, dict(follower.loop.held)) if with_held else (run, path.points)


def _evaluate_run(run: drivers.Run, test: str, params: Params, direction: str,
                  o: dict) -> dict[str, Any]:
    return evaluate(run.series(), test, yaw=run.signal('yaw'),
                    cg_to_front_axle=params.vehicle.cg_to_front_axle,
                    cg_to_rear_axle=params.vehicle.cg_to_rear_axle, direction=direction,
                    **{k: o[k] for k in EVALUATION_KEYS})


def time_at_lock(run: drivers.Run) -> float:
    """Seconds the driver held the steering wheel at the lock (steering.max_wheel_angle): the
    angle-mode steps whose applied command is at the lock, whether the driver asked for more
    (drivers.simulate clipped it: Run.saturated_time) or its loop stopped there itself."""
    p = run.params
    lock = p.steering.max_wheel_angle
    U = run.U
    at = (U[:, model.U_MODE] == model.MODE_ANGLE) & (np.abs(U[:, model.U_SW_ANGLE]) >= lock)
    return max(int(np.count_nonzero(at)) / p.simulation.physics_rate_hz, run.saturated_time())


@dataclass
class Outcome:
    """One run's verdict as the search and the status see it: the KPIs, seconds at the lock and
    at the driver's grip limit."""
    kpis: dict
    lock_time: float
    grip_time: float

    @property
    def clean_pass(self) -> bool:
        """Passed with the driver never at the lock (a pass the search counts)."""
        return bool(self.kpis['passed']) and self.lock_time == 0.0


def outcome(params: Params, test: str, direction: str, speed: float, o: dict
            ) -> tuple[Outcome, drivers.Run, np.ndarray]:
    run, path, held = drive(params, test, direction, speed, o, with_held=True)
    kp = _evaluate_run(run, test, params, direction, o)
    return (Outcome(kp, time_at_lock(run), held['grip'] / o['control_rate_hz']), run, path)


def max_entry_speed(params: Params, test: str, direction: str, o: dict
                    ) -> tuple[Optional[float], str]:
    """(the highest entry speed (m/s) that passes, None where there is no edge to give; a
    one-line note, '' when the edge stands).

    A grid of entry speeds o['search_step'] apart across o['search_speeds'] brackets the edge:
    the last speed that passes before the first that fails; bisection then narrows that bracket
    to o['search_resolution'] (default 0.1 km/h): the speed returned passes, the speed
    search_resolution above it fails. A pass counts only where the driver never sat at the
    lock. None with a note where the lowest speed fails, where the highest passes (the edge lies
    outside the range), or where pass/fail is not monotone in speed on the grid (a speed passes
    above one that fails: no single edge to report)."""
    lo, hi = o['search_speeds']
    if not 0.0 < lo <= hi:
        raise ValueError(f'{test}: search_speeds {lo:g}..{hi:g} m/s must be > 0 and in '
                         'increasing order')
    n = int(math.ceil((hi - lo) / o['search_step'] - 1e-9))
    grid = np.linspace(lo, hi, n + 1)
    passes = [outcome(params, test, direction, float(v), o)[0].clean_pass for v in grid]
    kmh = 3.6
    if not passes[0]:
        return None, (f'max_entry_speed: even the lowest search speed {lo * kmh:.1f} km/h does '
                      'not pass')
    if all(passes):
        return None, (f'max_entry_speed: passes up to the highest search speed {hi * kmh:.1f} '
                      'km/h: the edge lies above search_speeds')
    first_fail = passes.index(False)
    if any(passes[first_fail:]):
        again = grid[first_fail + passes[first_fail:].index(True)]
        return None, (f'max_entry_speed: pass/fail is not monotone in speed (fails at '
                      f'{grid[first_fail] * kmh:.1f} km/h, passes again at {again * kmh:.1f} '
                      'km/h): no single edge')
    a, b = float(grid[first_fail - 1]), float(grid[first_fail])
    while b - a > o['search_resolution'] * (1.0 + 1e-9):
        mid = 0.5 * (a + b)
        if outcome(params, test, direction, mid, o)[0].clean_pass:
            a = mid
        else:
            b = mid
    return a, ''


def status_of(result: Outcome, o: dict) -> tuple[str, str]:
    """(status, message) of the run at the test speed: 'ok'/'failed gate' as validity.judge
    gives them from `passed`, except that a pass with the driver at the steering lock is
    'input_limited' (its KPIs would come from a saturated driver). A fail with the driver at the
    lock or at its grip limit stays 'failed gate' (the car could not follow with full grip or
    full lock: a result) and the message says for how long."""
    notes = []
    if result.lock_time > 0.0:
        notes.append(f'driver at the steering lock for {result.lock_time:.2f} s')
    if result.grip_time > 0.0:
        notes.append(f"driver at its grip limit (front slip {o['max_front_slip']:g} rad) for "
                     f'{result.grip_time:.2f} s')
    if result.kpis['passed'] and result.lock_time > 0.0:
        return INPUT_LIMITED, ('the car made the gates only with the ' + '; '.join(notes)
                               + ': its KPIs would come from a saturated driver')
    return OK, '; '.join(notes)


def _simulator(test: str):
    def simulate(params: Params, direction: str, **overrides) -> list[TestRun]:
        drivers.direction_sign(direction)
        o = _options(test, params, overrides)
        result, run, path = outcome(params, test, direction, o['speed'], o)
        kp = dict(result.kpis)
        status, message = status_of(result, o)
        kp['max_entry_speed'], note = max_entry_speed(params, test, direction, o)
        if status == INPUT_LIMITED:
            kp = {k: None for k in kp}
        message = '; '.join(m for m in (message, note) if m)
        track = lanes(test, o['vehicle_width'], o['side_lane_offset'], o['side_lane_gap'],
                      direction)
        evaluation = {'cg_to_front_axle': params.vehicle.cg_to_front_axle,
                      'cg_to_rear_axle': params.vehicle.cg_to_rear_axle, 'direction': direction,
                      **{k: o[k] for k in EVALUATION_KEYS + LAYOUT_KEYS}}
        return [TestRun(test, '', direction, {'speed': o['speed']}, kp, run.series(),
                        {'path': path, 'cones': cones(track, o['cone_spacing']),
                         'lanes': track, 'yaw': run.signal('yaw'), 'status': run.status,
                         'evaluation': evaluation, 'lock_time': result.lock_time,
                         'grip_time': result.grip_time, **run.recording()},
                        status, message)]
    return simulate


# evaluation options: the car's outline and the track (a recording does not know them); the
# layout keys only shape the reference path a report draws (details)
LAYOUT_KEYS = ('path_margin', 'approach')
EVALUATION = {'vehicle_width': SPECS['vehicle.width'].default,
              'vehicle_length': SPECS['vehicle.length'].default, 'cg_to_front_axle': None,
              'cg_to_rear_axle': None, 'direction': None, 'side_lane_offset': 3.5,
              'side_lane_gap': 1.0, 'cone_spacing': 3.0, 'path_margin': 0.15, 'approach': 30.0}


def _evaluation_options(test: str, overrides: dict) -> dict:
    o = drivers.options(test, EVALUATION, overrides)
    if o['cg_to_front_axle'] is None or o['cg_to_rear_axle'] is None:
        raise ValueError(f'{test}: evaluation needs the options cg_to_front_axle and '
                         'cg_to_rear_axle (m; the body is centred on the wheelbase)')
    return o


def _evaluator(test: str):
    def evaluate_series(series: Series, **overrides) -> dict[str, Any]:
        o = _evaluation_options(test, overrides)
        return evaluate(series, test, **{k: v for k, v in o.items() if k not in LAYOUT_KEYS})
    return evaluate_series


def _details(test: str):
    def details(series: Series, **overrides) -> tuple[dict[str, Any], dict[str, Any]]:
        """The KPIs and the layout a report draws with the path driven: the cones and the
        reference path of the lane change the recording went through."""
        o = _evaluation_options(test, overrides)
        kp = evaluate(series, test, **{k: v for k, v in o.items() if k not in LAYOUT_KEYS})
        direction = o['direction']
        if direction is None:
            direction = _direction(series)
        track = lanes(test, o['vehicle_width'], o['side_lane_offset'], o['side_lane_gap'],
                      direction)
        front, rear = body_ends(o['cg_to_front_axle'], o['cg_to_rear_axle'],
                                o['vehicle_length'])
        path = reference_path(track, o['vehicle_width'], front, rear, o['path_margin'],
                              o['approach'])
        return kp, {'path': path, 'cones': cones(track, o['cone_spacing'])}
    return details


TESTS = tuple(
    StandardTest(name, STANDARDS[name], title, SIGNALS, DEFAULTS[name], _simulator(name),
                 _evaluator(name), _details(name))
    for name, title in (('iso3888-1', 'severe lane change: double lane change (speed held)'),
                        ('iso3888-2', 'severe lane change: obstacle avoidance (coasting)')))
