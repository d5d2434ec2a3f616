"""The study file: schema, parsing and one-line errors that name the offending entry.

A study is a YAML mapping (docs/sweep.md has the full reference)::

    base: config/default.yaml          # params file(s), merged in order (relative to the study)
    set: {steering.model: complex}     # fixed overrides of the base (optional)
    vary:                              # the varied parameters, each by its dotted name
      vehicle.mass: {values: [1500.0, 1700.0, 1900.0]}                 # grid axis
      tyres.cornering_stiffness_rear: {range: [180000.0, 260000.0], count: 3}   # grid axis
      vehicle.yaw_inertia: {distribution: normal, mean: 2600.0, std: 100.0}  # random
    cars: [{name: baseline}, {name: heavy, vehicle.mass: 1900.0}]   # explicit cars (optional)
    samples: 1000                      # random draws (needed with distributions)
    seed: 1
    sampling: random                   # or latin_hypercube (the distributions' strata)
    derived:                           # evaluated in order, per car
      vehicle.cg_to_rear_axle: 2.8 - vehicle.cg_to_front_axle
    speeds_kmh: [60.0, 100.0]
    tests: [characteristics, step_steer, {name: step_steer, amplitude: 0.05}]
    batch_size: 512                    # (car, speed) rows per batch (optional)

`parse_study` checks everything that can be checked without simulating: unknown keys, unknown or
non-model parameters, empty ranges and lists, bad distributions, expressions (syntax, names,
allowed operations), tests and their options.  Each problem is a `StudyError` whose message is
one line: `FILE: ENTRY: problem`.
"""
from __future__ import annotations

import math
import os
from typing import Any, Mapping

import yaml

from .. import params as params_mod
from ..constants import KMH
from .expressions import compile_expression
from .procedures import check_test
from .spec import (DISTRIBUTIONS, MAX_CARS, SAMPLINGS, TOP_KEYS, Distribution, Grid, Study,
                   StudyError, TestSpec)

def load_study(path: str) -> Study:
    """Read and check a study file; StudyError (one line) if anything is wrong."""
    try:
        with open(path, encoding='utf-8') as fh:
            text = fh.read()
    except OSError as exc:
        raise StudyError(f'{path}: cannot read study file: {exc.strerror}') from None
    except UnicodeDecodeError:
        raise StudyError(f'{path}: study file is not UTF-8 text') from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise StudyError(f'{path}: not valid YAML{where}: '
                         f"{getattr(exc, 'problem', None) or 'invalid YAML'}") from None
    return parse_study(doc, path)


def _number(where: str, value, *, positive=False, integer=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudyError(f'{where} must be a finite number, got {value!r}')
    if integer and float(value) != int(value):
        raise StudyError(f'{where} must be a whole number, got {value!r}')
    if positive and value <= 0:
        raise StudyError(f'{where} must be > 0, got {value!r}')
    return int(value) if integer else float(value)


def _whole(where: str, value, *, positive=False) -> int:
    """_number for a whole number (a count, a seed), as an int."""
    return int(_number(where, value, positive=positive, integer=True))


def _parameter(where: str, name) -> params_mod.Spec:
    """The spec of a model parameter that a study may vary; StudyError naming it otherwise."""
    if not isinstance(name, str) or name not in params_mod.SPECS:
        close = [k for k in params_mod.SPECS
                 if isinstance(name, str) and k.split('.')[-1] == name.split('.')[-1]]
        hint = f" (did you mean '{close[0]}'?)" if close else ''
        raise StudyError(f"{where}: unknown parameter {name!r}{hint}")
    spec = params_mod.SPECS[name]
    if name.split('.')[0] not in params_mod.MODEL_GROUPS:
        raise StudyError(f"{where}: '{name}' is a node setting, not a model parameter")
    if spec.kind not in (float, str):
        raise StudyError(f"{where}: '{name}' is a {spec.kind.__name__} parameter; a study varies "
                         'numbers and choices')
    return spec


def _value(where: str, spec: params_mod.Spec, value):
    if spec.kind is str:
        if value not in spec.choices:
            raise StudyError(f"{where}: {value!r} is not one of {', '.join(spec.choices)}")
        return value
    return _number(where, value)


def _vary_entry(src: str, name, body):
    where = f"{src}: vary '{name}'"
    spec = _parameter(f'{src}: vary', name)
    if not isinstance(body, Mapping):
        raise StudyError(f'{where}: expected a mapping like {{values: [...]}}, '
                         '{range: [lo, hi], count: n} or {distribution: normal, mean: .., '
                         f'std: ..}}, got {body!r}')
    kinds = [k for k in ('values', 'range', 'distribution') if k in body]
    if len(kinds) != 1:
        raise StudyError(f'{where}: give exactly one of values, range, distribution')
    kind = kinds[0]
    if kind == 'distribution' and body['distribution'] not in DISTRIBUTIONS:
        raise StudyError(f"{where}: distribution {body['distribution']!r} is not one of "
                         f"{', '.join(DISTRIBUTIONS)}")
    allowed = {'values': {'values'}, 'range': {'range', 'count'},
               'distribution': {'distribution', *DISTRIBUTIONS.get(str(body.get('distribution')),
                                                                   ())}}
    extra = sorted(set(body) - allowed[kind], key=str)
    if extra:
        raise StudyError(f"{where}: unknown key {extra[0]!r} for a {kind} entry")
    if kind == 'values':
        values = body['values']
        if not isinstance(values, (list, tuple)) or not values:
            raise StudyError(f'{where}: values must be a non-empty list, got {values!r}')
        return Grid(name, tuple(_value(f'{where}: values[{i}]', spec, v)
                                for i, v in enumerate(values)))
    if spec.kind is str:
        raise StudyError(f"{where}: '{name}' is a choice; vary it with values: [...]")
    if kind == 'range':
        rng = body['range']
        if not isinstance(rng, (list, tuple)) or len(rng) != 2:
            raise StudyError(f'{where}: range must be [low, high], got {rng!r}')
        lo, hi = (_number(f'{where}: range', v) for v in rng)
        if 'count' not in body:
            raise StudyError(f'{where}: range needs count (number of grid points)')
        count = _whole(f'{where}: count', body['count'], positive=True)
        if hi < lo or (hi == lo and count > 1):
            raise StudyError(f'{where}: empty range [{lo:g}, {hi:g}] (need low < high, or '
                             'low = high with count 1)')
        if count == 1:
            return Grid(name, (lo,))
        return Grid(name, tuple(lo + (hi - lo) * i / (count - 1) for i in range(count)))
    dist = body['distribution']
    args = {}
    for arg in DISTRIBUTIONS[dist]:
        if arg not in body:
            raise StudyError(f'{where}: a {dist} distribution needs {arg}')
        args[arg] = _number(f'{where}: {arg}', body[arg])
    if 'std' in args and args['std'] <= 0.0:
        raise StudyError(f"{where}: std must be > 0, got {args['std']:g}")
    if 'low' in args and not args['low'] < args['high']:
        raise StudyError(f"{where}: empty interval [{args['low']:g}, {args['high']:g}] "
                         '(need low < high)')
    return Distribution(name, dist, args)


def _tests(src: str, entries) -> tuple[TestSpec, ...]:
    if entries is None:
        entries = ['characteristics']
    if not isinstance(entries, (list, tuple)) or not entries:
        raise StudyError(f'{src}: tests must be a non-empty list of test names, got {entries!r}')
    out = []
    for i, entry in enumerate(entries):
        where = f'{src}: tests[{i}]'
        if isinstance(entry, str):
            name, options = entry, {}
        elif isinstance(entry, Mapping) and isinstance(entry.get('name'), str):
            name, options = entry['name'], {k: v for k, v in entry.items() if k != 'name'}
        else:
            raise StudyError(f'{where}: expected a test name or {{name: TEST, option: value}}, '
                             f'got {entry!r}')
        out.append(TestSpec(name, check_test(f"{where} '{name}'", name, options)))
    labels = [t.label for t in out]
    for label in labels:
        if labels.count(label) > 1:
            raise StudyError(f"{src}: tests: '{label}' is listed twice")
    return tuple(out)


def _base_files(src: str, base, study_dir: str) -> tuple[str, ...]:
    if base is None:
        raise StudyError(f'{src}: base: missing (the params file(s) of the car to vary)')
    files = [base] if isinstance(base, str) else base
    if not isinstance(files, (list, tuple)) or not files or \
            not all(isinstance(f, str) for f in files):
        raise StudyError(f'{src}: base must be a params file or a list of them, got {base!r}')
    out = []
    for f in files:
        candidates = [f] if os.path.isabs(f) else [os.path.join(study_dir, f), f]
        found = next((c for c in candidates if os.path.isfile(c)), None)
        if found is None:
            raise StudyError(f'{src}: base: params file {f!r} not found (looked in '
                             f"{', '.join(repr(c) for c in candidates)})")
        out.append(os.path.normpath(found))
    return tuple(out)


def parse_study(doc: Any, path: str = '') -> Study:
    """A checked Study from a parsed YAML document; relative base files are looked up beside
    `path` first, then in the working directory."""
    src = path or 'study'
    if not isinstance(doc, Mapping):
        raise StudyError(f'{src}: expected a mapping with base:, vary:, speeds_kmh:, tests:')
    unknown = sorted((k for k in doc if k not in TOP_KEYS), key=str)
    if unknown:
        raise StudyError(f"{src}: unknown entry {unknown[0]!r} (entries: {', '.join(TOP_KEYS)})")
    study_dir = os.path.dirname(os.path.abspath(path)) if path else os.getcwd()
    base_files = _base_files(src, doc.get('base'), study_dir)
    base: dict = {}
    try:
        for f in base_files:
            base.update(params_mod.flat_from_yaml_text(params_mod.read_params_file(f), f))
    except params_mod.ParameterError as exc:
        raise StudyError(f'{src}: base: {exc}') from None
    fixed = doc.get('set') or {}
    if not isinstance(fixed, Mapping):
        raise StudyError(f'{src}: set must be a mapping of parameter: value, got {fixed!r}')
    for name, value in fixed.items():
        spec = _parameter(f'{src}: set', name)
        base[name] = _value(f"{src}: set '{name}'", spec, value)
    try:
        checked = params_mod.from_flat(base, source=f'{src}: base')
    except params_mod.ParameterError as exc:
        raise StudyError(str(exc)) from None
    base = {k: v for k, v in checked.to_flat().items() if k.split('.')[0] in
            params_mod.MODEL_GROUPS}

    vary = doc.get('vary') or {}
    if not isinstance(vary, Mapping):
        raise StudyError(f'{src}: vary must be a mapping of parameter: {{...}}, got {vary!r}')
    entries = [_vary_entry(src, name, body) for name, body in vary.items()]
    dists = [e for e in entries if isinstance(e, Distribution)]

    cars_doc = doc.get('cars') or []
    if not isinstance(cars_doc, (list, tuple)):
        raise StudyError(f'{src}: cars must be a list of {{name: .., parameter: value}}')
    cars = []
    for i, car in enumerate(cars_doc):
        where = f'{src}: cars[{i}]'
        if not isinstance(car, Mapping):
            raise StudyError(f'{where}: expected a mapping of parameter: value, got {car!r}')
        out = {'name': str(car.get('name', f'car {i + 1}'))}
        for name, value in car.items():
            if name == 'name':
                continue
            if name in vary:
                raise StudyError(f"{where}: '{name}' is also in vary:")
            out[name] = _value(f"{where} '{name}'", _parameter(where, name), value)
        cars.append(out)

    sampling = doc.get('sampling', 'random')
    if sampling not in SAMPLINGS:
        raise StudyError(f"{src}: sampling {sampling!r} is not one of {', '.join(SAMPLINGS)}")
    samples = doc.get('samples')
    if dists and samples is None:
        raise StudyError(f"{src}: samples: missing (vary '{dists[0].name}' is a distribution)")
    if samples is not None:
        if not dists:
            raise StudyError(f'{src}: samples: given, but no vary entry is a distribution')
        samples = _whole(f'{src}: samples', samples, positive=True)
    seed = doc.get('seed')
    if seed is not None:
        seed = _whole(f'{src}: seed', seed)
        if seed < 0:
            raise StudyError(f'{src}: seed must be >= 0, got {seed}')
    elif dists:
        raise StudyError(f'{src}: seed: missing (random designs need a seed to be repeatable)')

    derived_doc = doc.get('derived') or {}
    if not isinstance(derived_doc, Mapping):
        raise StudyError(f'{src}: derived must be a mapping of parameter: expression')
    known = set(base)
    derived = []
    for name, expr in derived_doc.items():
        where = f"{src}: derived '{name}'"
        spec = _parameter(f'{src}: derived', name)
        if spec.kind is not float:
            raise StudyError(f"{where}: '{name}' is a choice; derive numbers only")
        if name in vary or any(name in c for c in cars):
            raise StudyError(f"{where}: '{name}' is also varied")
        if isinstance(expr, bool) or not isinstance(expr, (str, int, float)):
            raise StudyError(f'{where}: expected an expression, got {expr!r}')
        compile_expression(where, str(expr), known)
        derived.append((name, str(expr)))

    speeds_doc = doc.get('speeds_kmh')
    if not isinstance(speeds_doc, (list, tuple)) or not speeds_doc:
        raise StudyError(f'{src}: speeds_kmh must be a non-empty list of speeds in km/h, '
                         f'got {speeds_doc!r}')
    speeds = tuple(_number(f'{src}: speeds_kmh[{i}]', v, positive=True) * KMH
                   for i, v in enumerate(speeds_doc))
    if len(set(speeds)) != len(speeds):
        raise StudyError(f'{src}: speeds_kmh: a speed is listed twice')
    tests = _tests(src, doc.get('tests'))
    batch_size = doc.get('batch_size')
    if batch_size is not None:
        batch_size = _whole(f'{src}: batch_size', batch_size, positive=True)
    study = Study(path, base_files, base, tuple(entries), tuple(cars), int(samples or 1), seed,
                  sampling, tuple(derived), speeds, tests, batch_size)
    if study.n_cars > MAX_CARS:
        raise StudyError(f'{src}: vary: {study.n_cars} cars, at most {MAX_CARS}')
    return study
