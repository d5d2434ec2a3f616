"""The catalogue's contract: the time series a KPI reads, one evaluated run, one standard test.

Every standard module (iso4138.py, iso7401.py, ...) defines its tests as `StandardTest` entries in
a module-level tuple `TESTS`; `vehicle_sim.standard_tests.TESTS` maps each name to its entry. No ROS
in here: `Series` is plain numpy, so the same KPI code evaluates a simulated run, a vehicle_sim bag
and a foreign bag or CSV alike.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Optional

import numpy as np

from ..errors import InvalidInput

# The signals a test may need (fixed names: `vehicle_sim_test evaluate --map SIGNAL=...`).
SIGNALS = ('steering_wheel_angle', 'steering_wheel_torque', 'yaw_rate', 'lateral_acceleration',
           'sideslip_angle', 'speed', 'x', 'y')
SIGNAL_UNITS = {'steering_wheel_angle': 'rad', 'steering_wheel_torque': 'N m', 'yaw_rate': 'rad/s',
                'lateral_acceleration': 'm/s^2', 'sideslip_angle': 'rad', 'speed': 'm/s',
                'x': 'm', 'y': 'm'}


@dataclass(frozen=True)
class Series:
    """One run's time series, SI units, ISO 8855 signs; t in s (log time), one sample per row.

    A source that lacks a signal leaves it None; a test names the signals it needs in
    `StandardTest.signals`, and the evaluator refuses a series without them in one line.
    """
    t: np.ndarray
    steering_wheel_angle: Optional[np.ndarray] = None    # rad, + = left
    steering_wheel_torque: Optional[np.ndarray] = None   # N m, + = turns the wheel left
    yaw_rate: Optional[np.ndarray] = None                # rad/s
    lateral_acceleration: Optional[np.ndarray] = None    # m/s^2
    sideslip_angle: Optional[np.ndarray] = None          # rad
    speed: Optional[np.ndarray] = None                   # m/s
    x: Optional[np.ndarray] = None                       # m, earth-fixed CG position
    y: Optional[np.ndarray] = None                       # m
    status: Optional[np.ndarray] = None                  # model.STATUS_* bits per sample (a
    # simulated run or a vehicle_sim bag's /status; None for a foreign recording)

    def missing(self, signals) -> list[str]:
        return [s for s in signals if getattr(self, s) is None]

    def where(self, keep: np.ndarray) -> Series:
        """The samples where `keep` (a mask over t) is true; a missing signal stays missing."""
        return Series(**{name: np.asarray(value)[keep] for name, value in vars(self).items()
                         if value is not None})

    def signal(self, name: str) -> np.ndarray:
        """The signal `name`, which the caller needs (a simulated run has every one; a KPI on a
        recording checked `missing` first): one line naming it where the series lacks it."""
        value = getattr(self, name)
        if value is None:
            raise InvalidInput(f'the series has no {name} signal')
        return value


@dataclass
class TestRun:
    """One evaluated run: what `vehicle_sim_test run/evaluate --json` prints, one object each."""
    test: str                    # a TEST name, e.g. 'iso7401-step'
    source: str                  # params file or bag path
    direction: str               # 'left' or 'right'
    run: dict[str, Any]          # the values that identify the run, always 'speed' (m/s)
    kpis: dict[str, Any]         # KPI name -> SI value, bool, or None where undefined
    series: Optional[Series] = None
    extra: dict[str, Any] = field(default_factory=dict)   # plot material (cones, cross plots...)
    status: str = 'ok'           # validity.STATUSES: did the run answer the test's question
    message: str = ''            # why not (with numbers), or what the model flagged
    # extra keys the CLI and report read: 'open_loop' (simulate.OpenLoop) or 'input_table'
    # (model inputs per physics step, with 'params': the car as the run started) to keep the
    # run as a bag; 'bode' {'f', 'yaw_rate', 'lateral_acceleration'}; 'cones', 'path' [(x, y)];
    # 'measured_mask' (the samples the cross plots show); 'measured' (True for a recorded run)

    def as_json(self) -> dict[str, Any]:
        return {'test': self.test, 'source': self.source, 'direction': self.direction,
                'run': self.run, 'status': self.status, 'message': self.message,
                'kpis': self.kpis}


@dataclass(frozen=True)
class StandardTest:
    """One test of the catalogue.

    simulate(params, direction, **overrides) -> list[TestRun]: runs the procedure offline on a car
    (deterministic) and evaluates it; `overrides` are the test's options (speed, amplitude...), every
    number of the procedure overridable, defaults in `defaults`.
    evaluate(series, **overrides) -> dict of KPIs: the same KPI code on a recorded series.
    details(series, **overrides) -> (KPIs, extra): optional; evaluate plus the plot material a
    report draws (TestRun.extra: 'bode', 'cones', ...), used when a report is drawn from bags.
    """
    name: str
    standard: str                # e.g. 'ISO 7401:2011'
    title: str
    signals: tuple[str, ...]     # the Series fields evaluate() needs
    defaults: dict[str, Any]
    simulate: Callable[..., list[TestRun]]
    evaluate: Callable[..., dict[str, Any]]
    details: Optional[Callable[..., tuple[dict[str, Any], dict[str, Any]]]] = None
