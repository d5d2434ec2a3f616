"""The tests a study runs on its cars, one batch of (car, speed) rows at a time.

- `characteristics`: the closed forms and the simulated ideal step of vehicle_sim.analysis, per
  car and speed; KPI keys are those of `vehicle_sim_characteristics --json`.  One car at a time.
- `step_steer`: the step steer of vehicle_sim.maneuvers (ISO 7401 step input: a fast ramp to
  `amplitude`), simulated at the car's own steering level for all rows of a batch together in
  `model.run_batch`; the step-response measures of kpis.step_response_measures on the yaw
  rate sampled at `sample_rate_hz`, and the final outputs as steady values and gains.
- any name in `vehicle_sim.standard_tests.TESTS`: `StandardTest.simulate(params, direction,
  speed=..., **options)`, one car at a time; one row per returned TestRun.

`run_rows(batch)` is what a worker executes (a local process or a Dask worker); it is a pure
function of the batch, so a study's table is the same wherever its batches ran.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .. import params as params_mod
from .spec import StudyError

STEP_STEER_DEFAULTS = {
    'amplitude': 0.1,                    # rad, steering-wheel angle, + = left
    'rate': math.radians(500.0),         # rad/s, ramp rate (ISO 7401: "as fast as possible")
    'start_time': 0.5,                   # s
    'duration': 5.0,                     # s simulated from t = 0
    'sample_rate_hz': 100.0,             # Hz, rate of the yaw-rate series the KPIs are read from
}
STEP_STEER_KPIS = ('response_time_63', 'response_time_90', 'peak_time', 'overshoot',
                   'yaw_rate_steady', 'sideslip_angle_steady', 'lateral_acceleration_steady',
                   'steering_wheel_torque_steady', 'yaw_gain', 'lateral_acceleration_gain',
                   'sideslip_gain', 'steering_torque_gain')
DIRECTIONS = ('left', 'right', 'both')


def _standard_tests() -> Mapping[str, Any]:
    from ..standard_tests import TESTS
    return TESTS


def test_names() -> list[str]:
    return ['characteristics', 'step_steer'] + sorted(_standard_tests())


def is_batchable(name: str) -> bool:
    """True for tests whose rows run together in model.run_batch (others run one car at a time)."""
    return name == 'step_steer'


def runs_per_speed(name: str) -> bool:
    """False for a standard test without a speed option: one run per car."""
    if name in ('characteristics', 'step_steer'):
        return True
    return 'speed' in _standard_tests()[name].defaults


def check_test(where: str, name: str, options: Mapping[str, Any]) -> dict:
    """The checked options of a `tests:` entry (StudyError naming the entry otherwise)."""
    if name == 'characteristics':
        if options:
            raise StudyError(f"{where}: unknown option '{sorted(options)[0]}' (characteristics "
                             'takes none)')
        return {}
    defaults: dict[str, Any]
    if name == 'step_steer':
        defaults = STEP_STEER_DEFAULTS
    elif name in _standard_tests():
        defaults = dict(_standard_tests()[name].defaults)
        if 'speed' in options:
            raise StudyError(f"{where}: option 'speed' comes from speeds_kmh:")
        defaults.pop('speed', None)
        defaults['direction'] = 'left'
    else:
        raise StudyError(f"{where}: unknown test (one of {', '.join(test_names())})")
    out = {}
    for key, value in options.items():
        if key not in defaults:
            raise StudyError(f"{where}: unknown option '{key}' (options: "
                             f"{', '.join(sorted(defaults))})")
        default = defaults[key]
        if key == 'direction':
            if value not in DIRECTIONS:
                raise StudyError(f"{where}: direction {value!r} is not one of "
                                 f"{', '.join(DIRECTIONS)}")
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise StudyError(f"{where}: option '{key}' must be true or false, got {value!r}")
        elif isinstance(default, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise StudyError(f"{where}: option '{key}' must be a finite number, "
                                 f'got {value!r}')
            value = float(value)
        out[key] = value
    if name == 'step_steer':
        o = {**STEP_STEER_DEFAULTS, **out}
        for key in ('rate', 'duration', 'sample_rate_hz'):
            if o[key] <= 0.0:
                raise StudyError(f"{where}: option '{key}' must be > 0, got {o[key]:g}")
        if o['amplitude'] == 0.0:
            raise StudyError(f"{where}: option 'amplitude' must not be 0")
        if not 0.0 <= o['start_time'] < o['duration']:
            raise StudyError(f"{where}: option 'start_time' must be in [0, duration)")
    return out


# ----------------------------------------------------------------------------------------------
# one batch
# ----------------------------------------------------------------------------------------------

def _number(value):
    """A KPI value for the table: float, bool or None (NaN and inf are None: undefined)."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, (int, float, np.floating, np.integer)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    return None


def _car_params(batch: Mapping[str, Any]):
    """Params (or the ParameterError's message) per row; a car's rows share one object. The
    base is checked once per batch, each car's varied values alone, then the relations between
    all (params.from_checked): the same Params and messages as from_flat of the merged dict."""
    base, columns = batch['base'], batch['columns']
    try:
        base_values = params_mod.checked_values(base, source='base')
    except params_mod.ParameterError as exc:
        return [str(exc)] * len(batch['car'])
    out: list[params_mod.Params | str] = []
    cache: dict[Any, params_mod.Params | str] = {}
    for i, car in enumerate(batch['car']):
        if car not in cache:
            source = f'car {car}'
            values = dict(base_values)
            try:
                for name, col in columns.items():
                    value = col[i]
                    value = params_mod.check_value(
                        name, value if isinstance(value, str) else float(value), source)
                    values[name] = tuple(value) if isinstance(value, list) else value
                cache[car] = params_mod.from_checked(values, source)
            except params_mod.ParameterError as exc:
                cache[car] = str(exc)
        out.append(cache[car])
    return out


def run_rows(batch: Mapping[str, Any]) -> dict[str, list]:
    """Run one batch: {'test': name, 'options': {...}, 'base': flat, 'car': [...], 'speed': [...]
    (m/s), 'columns': {param: values per row}} -> result columns {'row': ..., 'status': ...,
    'message': ..., KPI: ...}; 'row' indexes the batch's rows (a standard test may give several
    result rows per input row)."""
    name, options = batch['test'], batch['options']
    cars = _car_params(batch)
    if name == 'characteristics':
        results = [_characteristics(p, v) for p, v in zip(cars, batch['speed'])]
    elif name == 'step_steer':
        results = _step_steer(cars, batch['speed'], {**STEP_STEER_DEFAULTS, **options})
    else:
        results = []
        for i, (p, v) in enumerate(zip(cars, batch['speed'])):
            results.append(_standard(name, options, p, v))
    out: dict[str, list] = {'row': [], 'status': [], 'message': []}
    for i, runs in enumerate(results):
        for run in runs:
            n = len(out['row'])
            for key, value in run.items():
                if key not in out:
                    out[key] = [None] * n
                out[key].append(value)
            out['row'].append(i)
            for col in out.values():
                if len(col) == n:
                    col.append(None)
    return out


def _invalid(p) -> list[dict] | None:
    return [{'status': 'invalid', 'message': p}] if isinstance(p, str) else None


def _characteristics(p, speed: float) -> list[dict]:
    from .. import analysis
    bad = _invalid(p)
    if bad:
        return bad
    try:
        kpis = analysis.characteristics(p, speed)
    except Exception as exc:      # noqa: BLE001  (a row's failure must not end the study)
        return [{'status': 'failed', 'message': f'{type(exc).__name__}: {exc}'}]
    kpis.pop('speed')
    status, message = 'ok', ''
    if not kpis['stable']:
        status, message = 'unstable', unstable_message(kpis, speed)
    return [{'status': status, 'message': message, **{k: _number(v) for k, v in kpis.items()}}]


def unstable_message(kpis: Mapping[str, Any], speed: float) -> str:
    """Why a car is unstable at `speed` (m/s), with numbers: above its critical speed
    (oversteer, 1 + K v^2 <= 0, 5.42), or a yaw mode that is not damped at all."""
    vcrit = kpis.get('critical_speed')
    if vcrit is not None and speed >= vcrit:
        return (f'{speed * 3.6:.1f} km/h is above the critical speed {vcrit * 3.6:.1f} km/h '
                f"(oversteer: stability factor K = {kpis['stability_factor']:.3e} s^2/m^2, "
                '1 + K v^2 <= 0): no steady state')
    damping = kpis.get('damping_ratio')
    shown = '' if damping is None else f' (yaw damping ratio D = {damping:.3g})'
    return f'the yaw motion is not stable at {speed * 3.6:.1f} km/h{shown}'


def _standard(name: str, options: Mapping[str, Any], p, speed: float) -> list[dict]:
    bad = _invalid(p)
    if bad:
        return bad
    test = _standard_tests()[name]
    opts = dict(options)
    direction = opts.pop('direction', 'left')
    if 'speed' in test.defaults:
        opts['speed'] = speed
    rows = []
    for d in (('left', 'right') if direction == 'both' else (direction,)):
        try:
            runs = test.simulate(p, d, **opts)
        except Exception as exc:      # noqa: BLE001
            rows.append({'status': 'failed', 'message': f'{type(exc).__name__}: {exc}',
                         'direction': d})
            continue
        for run in runs:
            kpis = {k: _number(v) for k, v in run.kpis.items()}
            row = {'status': run.status, 'message': run.message, 'direction': run.direction}
            row.update({k: _number(v) if not isinstance(v, str) else v
                        for k, v in run.run.items() if k != 'speed'})
            row['run_speed'] = _number(run.run.get('speed'))
            row.update(kpis)
            rows.append(row)
    return rows


def step_steer_profile(options: Mapping[str, float]):
    """The steering-wheel angle profile t -> rad of vehicle_sim.maneuvers' step_steer."""
    from .. import maneuvers
    return maneuvers.build('step_steer', {'amplitude': options['amplitude'],
                                          'rate': options['rate'],
                                          'start_time': options['start_time'],
                                          'speed': 1.0, 'duration': options['duration']}).profile


def step_steer_schedule(options: Mapping[str, float], h: float):
    """(n_steps, decimation, commands): the run's steps, the steps per sample and the command
    u_k = profile(k h) of every step k (held over the step, as the node holds a command)."""
    decimation = max(1, int(round(1.0 / (h * options['sample_rate_hz']))))
    n_steps = int(math.ceil(options['duration'] / h / decimation - 1e-9)) * decimation
    profile = step_steer_profile(options)
    commands = np.array([profile(k * h) for k in range(n_steps)])
    return n_steps, decimation, commands


# the outputs the step steer records at every sample (states: run_batch_outputs copies them)
STEP_STEER_SERIES = ('steering_wheel_angle', 'yaw_rate')


def _step_steer(cars, speeds, options) -> list[list[dict]]:
    """All rows of the batch in one model.run_batch_outputs call per physics rate: the
    steering-wheel angle command per step shared by all cars, outputs every d steps."""
    from .. import model
    from .. import input_limits
    results: list[list[dict] | None] = [_invalid(p) for p in cars]
    groups: dict[float, list[int]] = {}
    peak = abs(float(options['amplitude']))        # the step holds its amplitude
    for i, p in enumerate(cars):
        if results[i] is not None:
            continue
        limit = input_limits.saturation_limit(p, 'steering_wheel_angle_cmd')
        if limit is not None and peak > limit[0]:
            # the session would hold the wheel at the lock: the row is another run than asked
            results[i] = [{'status': 'input_limited',
                           'message': f'the step of {peak:g} rad exceeds the steering lock '
                                      f'{limit[0]:g} rad ({limit[2]})'}]
            continue
        groups.setdefault(1.0 / p.simulation.physics_rate_hz, []).append(i)
    outputs = np.array([model.OUTPUT_NAMES.index(n) for n in STEP_STEER_SERIES], np.int64)
    for h, rows in groups.items():
        n_steps, d, commands = step_steer_schedule(options, h)
        P = np.array([model.pack(cars[i]) for i in rows])
        X = np.array([model.initial_state(cars[i], speeds[i]) for i in rows])
        U = np.array([model.inputs(mode=model.MODE_ANGLE, speed=speeds[i]) for i in rows])
        n_samples = n_steps // d + 1
        Y = np.empty((len(rows), n_samples - 1, len(outputs)))
        sw = np.empty((len(rows), n_samples))
        yaw = np.empty((len(rows), n_samples))
        sw[:, 0], yaw[:, 0] = X[:, model.X_SW_ANGLE], X[:, model.X_YAW_RATE]
        model.run_batch_outputs(X, U, P, h, n_steps, Y, d, outputs,
                                np.ascontiguousarray(commands.reshape(-1, 1)),
                                np.array([model.U_SW_ANGLE], np.int64))
        sw[:, 1:], yaw[:, 1:] = Y[:, :, 0], Y[:, :, 1]
        # the outputs at the end of the run, under the last command
        U[:, model.U_SW_ANGLE] = commands[-1]
        y_end = np.empty((len(rows), model.NY))
        for j in range(len(rows)):
            model.outputs(X[j], U[j], P[j], y_end[j])
        t = np.arange(n_samples) * (d * h)
        linear = [cars[i].tyres.model == 'linear' for i in rows]
        for i, row in zip(rows, step_steer_rows(t, sw, yaw, y_end, options['amplitude'],
                                                linear)):
            results[i] = [row]
    done = [r for r in results if r is not None]
    assert len(done) == len(results), 'every row is invalid, input-limited or simulated'
    return done


def step_steer_rows(t, sw, yaw, y_end, amplitude: float, linear_tyres=None) -> list[dict]:
    """The step steer's rows, one per car: step-response measures of the sampled series t (n),
    sw = δH and yaw = ψ̇ (N, n), and the outputs y_end (N, model.NY) at the end of the run as
    steady values and gains per rad of δH (linear_tyres: per car, whether 'beyond the linear
    range' is worth a note; default all). Over all cars at once
    (kpis.step_response_measures_batch: equal to the single kpis.step_response_measures, the
    one definition of the measures, bit for bit)."""
    from .. import model
    from ..standard_tests import kpis, validity
    rt63, rt90, peak, overshoot, _ = kpis.step_response_measures_batch(t, sw, yaw)
    status = y_end[:, model.Y_STATUS].astype(np.int64)
    yaw_ss, beta_ss = y_end[:, model.Y_YAW_RATE], y_end[:, model.Y_SIDESLIP]
    ay_ss, torque_ss = y_end[:, model.Y_LAT_ACC], y_end[:, model.Y_SW_TORQUE]
    columns = (rt63, rt90, peak, overshoot, yaw_ss, beta_ss, ay_ss, torque_ss,
               yaw_ss / amplitude, ay_ss / amplitude, beta_ss / amplitude, torque_ss / amplitude)
    # in the order of STEP_STEER_KPIS; NaN and inf are None (undefined), as _number makes them
    lists = [[v if math.isfinite(v) else None for v in col.tolist()] for col in columns]
    rows = []
    for j, values in enumerate(zip(*lists)):
        linear = True if linear_tyres is None else linear_tyres[j]
        verdict, message = validity.model_status(int(status[j]), linear)
        row = {'status': verdict, 'message': message}
        if verdict == validity.OK:     # a row without an answer carries no KPI
            row.update(zip(STEP_STEER_KPIS, values))
        rows.append(row)
    return rows
