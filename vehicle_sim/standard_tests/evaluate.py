"""Recorded runs -> Series: vehicle_sim bags, foreign ROS 2 MCAP bags and CSV files.

A mapping names where each signal (catalogue.SIGNALS) is: `SIGNAL=TOPIC[:FIELD.PATH]`, the
field path inside the message as the bag reader flattens it (`angular_velocity.z`,
`twist.twist.linear.x`; default `data`, the field of std_msgs/Float64; `A+B` is the norm
sqrt(A² + B²) of two fields, e.g. a speed from velocity components). Unmapped signals come
from vehicle_sim's own topics (DEFAULT_MAP). Time is the log time, in s from the first message of
the signals used. All signals are put on the time base of the first one the test needs
(linear interpolation; a vehicle_sim bag stamps them all alike, so nothing moves there).

CSV: a header row; the time column is `t`, `time` or `timestamp` (s), or named by `--map
time=COLUMN`; `SIGNAL=COLUMN` maps a column (default: the signal's own name). Values in SI units.

A vehicle_sim bag also holds the model's status bits (/status, std_msgs/UInt32, model.STATUS_*):
they go into Series.status (held from one message to the next, never interpolated: they are
bits), so that a recorded run is judged as a simulated one (validity.judge: diverged, unstable);
a source without /status leaves it None and is judged from its KPIs only.

Units are SI and signs ISO 8855 in the source; a foreign car logging degrees or another sign
convention must be converted first (a scale option is left for later).
"""
from __future__ import annotations

import csv
import dataclasses
import os
from typing import Iterable, Mapping, Optional

import numpy as np

from ..errors import InvalidInput
from .catalogue import SIGNALS, Series

DEFAULT_MAP = {
    'steering_wheel_angle': '/steering_wheel_angle:data',
    'steering_wheel_torque': '/steering_wheel_torque:data',
    'yaw_rate': '/yaw_rate:data',
    'lateral_acceleration': '/lateral_acceleration:data',
    'sideslip_angle': '/sideslip_angle:data',
    # vehicle_sim's odom twist is in the body frame: (v cos beta, v sin beta); speed is its norm
    'speed': '/odom:twist.twist.linear.x+twist.twist.linear.y',
    'x': '/odom:pose.pose.position.x',
    'y': '/odom:pose.pose.position.y',
}
TIME_COLUMNS = ('t', 'time', 'timestamp')
STATUS_TOPIC = '/status'         # vehicle_sim's model.STATUS_* bits, std_msgs/UInt32 `data`


class SourceError(InvalidInput):
    """A recorded source cannot give the requested signals; one line naming what is missing."""


def parse_map(items: Iterable[str]) -> dict[str, str]:
    """`SIGNAL=TOPIC[:FIELD.PATH]` items -> {signal: 'TOPIC:FIELD'}; unknown signals are errors."""
    out = {}
    for item in items:
        name, sep, where = item.partition('=')
        name = name.strip()
        if not sep or not where:
            raise SourceError(f"--map {item!r}: expected SIGNAL=TOPIC[:FIELD.PATH]")
        if name not in SIGNALS and name != 'time':
            raise SourceError(f"--map {item!r}: unknown signal '{name}' "
                              f"(one of {', '.join(SIGNALS)})")
        out[name] = where
    return out


def _split(where: str) -> tuple[str, str]:
    topic, _, fld = where.partition(':')
    return topic, fld or 'data'


def read(path: str, signals: Iterable[str], mapping: Optional[Mapping[str, str]] = None
         ) -> Series:
    """The recorded source at `path` (bag directory, .mcap or .csv) as a Series holding at least
    `signals` (others where available). A missing signal raises a one-line SourceError naming
    every missing one and where it was looked for."""
    signals = list(signals)
    mapping = dict(mapping or {})
    if not os.path.exists(path):
        raise SourceError(f'{path}: no such file or directory')
    if path.lower().endswith('.csv'):
        return _read_csv(path, signals, mapping)
    return _read_bag(path, signals, mapping)


def _read_bag(path: str, signals: list[str], mapping: dict) -> Series:
    from ..bags.reader import BagError, BagReader

    from ..bags.check import recovered_losses
    from ..bags.recover import span_text

    wanted = {s: mapping.get(s, DEFAULT_MAP[s]) for s in SIGNALS}
    try:
        with BagReader(path) as bag:
            topics = {_split(w)[0] for w in wanted.values()} | {STATUS_TOPIC}
            tables = bag.tables(sorted(t for t in topics if t in bag.topics))
            losses = recovered_losses(bag)
    except BagError as exc:
        raise SourceError(str(exc)) from None
    last = max((int(t.times[-1]) for t in tables.values() if len(t.times)), default=-1)
    for a, b, fname in losses:
        if a <= last:   # samples on both sides: the KPIs would run across interpolated data
            raise SourceError(f'{path}: recover lost the data of {span_text(a, b)} in {fname}; '
                              'KPIs across it would come from interpolation over the hole')
    columns: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    missing = []
    for s, where in wanted.items():
        topic, fld = _split(where)
        table = tables.get(topic)
        parts = fld.split('+')
        if table is None or not len(table.times) or any(p not in table.columns for p in parts):
            if s in signals:
                missing.append(f'{s} ({topic}:{fld})')
            continue
        values = [np.asarray(table.columns[p], float) for p in parts]
        value = values[0] if len(values) == 1 else np.sqrt(sum(v * v for v in values))
        columns[s] = (table.times.astype(np.int64), value)
    if missing:
        raise SourceError(f"{path}: missing signals: {', '.join(missing)} "
                          '(map them with --map SIGNAL=TOPIC[:FIELD.PATH])')
    series = _resample(columns, signals, 1e-9)
    table = tables.get(STATUS_TOPIC)
    if table is None or not len(table.times) or 'data' not in table.columns:
        return series
    t0 = min(int(ts[0]) for ts, _ in columns.values())
    return dataclasses.replace(series, status=hold_bits(
        series.t, (table.times.astype(np.int64) - t0).astype(float) * 1e-9,
        np.asarray(table.columns['data']).astype(np.int64)))


def hold_bits(t: np.ndarray, ts: np.ndarray, bits: np.ndarray) -> np.ndarray:
    """Status bits on the time base t: at each instant the last message at or before it (the
    first message before the first one); bits are or-ed flags, an interpolation would invent
    others."""
    k = np.clip(np.searchsorted(ts, t, side='right') - 1, 0, len(ts) - 1)
    return bits[k]


def linear_tyres(path: str) -> Optional[bool]:
    """Whether the car of a vehicle_sim bag ran on linear tyres (its "vehicle_sim" metadata
    record's params), None for a CSV or a foreign bag: the note 'beyond the linear range'
    concerns linear tyres only."""
    if path.lower().endswith('.csv'):
        return None
    from ..bags.reader import BagError, BagReader
    from ..params import ParameterError, flat_from_yaml_text
    try:
        with BagReader(path) as bag:
            heads = bag.metadata_named('vehicle_sim')
    except BagError:
        return None
    if not heads or 'params_yaml' not in heads[0]:
        return None
    try:
        flat = flat_from_yaml_text(heads[0]['params_yaml'], source=path)
    except ParameterError:
        return None
    return flat.get('tyres.model', 'linear') == 'linear'


def _read_csv(path: str, signals: list[str], mapping: dict) -> Series:
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    if not rows:
        raise SourceError(f'{path}: empty CSV file')
    header = [h.strip() for h in rows[0]]
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float)
    except ValueError as exc:
        raise SourceError(f'{path}: not a numeric CSV table ({exc})') from None
    time_col = mapping.get('time') or next((c for c in TIME_COLUMNS if c in header), None)
    if time_col is None or time_col not in header:
        raise SourceError(f"{path}: no time column (t, time or timestamp; or --map time=COLUMN)")
    t = data[:, header.index(time_col)]
    columns, missing = {}, []
    for s in SIGNALS:
        col = _split(mapping[s])[0] if s in mapping else s
        if col in header:
            columns[s] = (t, data[:, header.index(col)])
        elif s in signals:
            missing.append(f'{s} (column {col})')
    if missing:
        raise SourceError(f"{path}: missing signals: {', '.join(missing)} "
                          '(map them with --map SIGNAL=COLUMN)')
    return _resample(columns, signals, 1.0)


def _resample(columns: dict, signals: list[str], scale: float) -> Series:
    """Every signal on the time base of the first needed one; t from the earliest sample."""
    base = next(s for s in signals if s in columns) if signals else next(iter(columns))
    t0 = min(int(ts[0]) if ts.dtype.kind == 'i' else ts[0] for ts, _ in columns.values())
    tb = columns[base][0]
    t = (tb - t0).astype(float) * scale
    values = {}
    for s, (ts, v) in columns.items():
        if len(ts) == len(tb) and np.array_equal(ts, tb):
            values[s] = v
        else:
            values[s] = np.interp(t, (ts - t0).astype(float) * scale, v)
    return Series(t=t, **values)
