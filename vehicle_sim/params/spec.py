"""The parameter table's entry type and the helpers that build its rows (params/__init__.py
holds the table, SCHEMA; the tyre and longitudinal rows are in their own modules)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..constants import MAX_DEAD_TIME_STEPS
from ..errors import InvalidInput

INF = math.inf
MAX_CURVE_POINTS = 8  # boost-curve table size


class ParameterError(InvalidInput):
    """A parameter file or value is invalid. The message is one line naming the key."""


@dataclass(frozen=True)
class Spec:
    name: str
    kind: type          # float, int, bool, str, list (list of floats) or tuple (of strings)
    default: Any        # None: required
    unit: str
    symbol: str
    equation: str
    doc: str
    low: float = -INF   # inclusive unless low_open
    high: float = INF
    low_open: bool = False
    choices: tuple = ()


def _f(name, default, unit, symbol, equation, doc, low=-INF, high=INF, low_open=False):
    return Spec(name, float, default, unit, symbol, equation, doc, low, high, low_open)


def _torque_actuator(prefix: str, what: str, symbol: str, max_torque: float) -> list[Spec]:
    """The four parameters of a torque actuator (vehicle_sim.steering.eps.actuator_update)."""
    return [
        _f(f'{prefix}_max_torque', max_torque, 'N m', f'T_{symbol},max', 'Sect. 5.3',
           f'{what} torque limit; larger commands saturate at it', 0.0, 1e4, True),
        _f(f'{prefix}_max_torque_rate', 0.0, 'N m/s', f'dT_{symbol},max', 'Sect. 5.3',
           f'{what} torque rate limit; 0 = no limit', 0.0, 1e7),
        _f(f'{prefix}_bandwidth', 0.0, 'Hz', f'f_{symbol}', 'Sect. 5.3',
           f'{what} current-loop bandwidth as a first-order lag, time constant 1/(2 pi f); '
           '0 = no lag', 0.0, 1e5),
        _f(f'{prefix}_dead_time_steps', 0.0, 'steps', f'n_{symbol}', 'Sect. 5.3',
           f'{what} dead time in whole physics steps (0..16)', 0.0, MAX_DEAD_TIME_STEPS),
    ]


