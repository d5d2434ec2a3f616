"""One measured record prepared for simulation: its inputs as the model's command table, the
record grid, and the simulation of many candidate cars over it in one batch call (no ROS).

Inputs, replayed as recorded: the steering-wheel angle (angle mode) or torque (torque mode) and
the speed. In angle mode the model's wheel reaches the commanded angle at the end of each
physics step (integrate.py), so the command of step k, [k h, (k+1) h], is the measured angle
at (k+1) h, linearly interpolated between samples: the simulated angle is then the measured one
at every sample. A torque is the command of the step that starts at its sample (the torque a
vehicle_sim bag records at a step boundary is the one the next step applies), so step k takes
the measured torque at k h. The speed follows its command by the
first-order law of 5.11, dv/dt = (v_cmd - v)/tau_v, so the command is v + tau_v dv/dt of the
measured speed (the car's speed then follows the record; tau_v the base car's).

The simulated outputs are recorded every d physics steps, d h the record's median sample
interval (d >= 1), and interpolated linearly onto the measured sample times (which fall on the
recording grid for a vehicle_sim bag: the interpolation then returns the recorded values).

The run starts from straight running at the first measured speed, or, with `settle` > 0 s,
from the state the car reaches under the first sample's inputs held for that long (a record
that starts on a steady circle). The candidates of a call run in one call of
model.run_batch_outputs, or, fewer than BATCH_FROM of them, in one model.run each (a batch
equals its single runs bit for bit, so neither the grouping nor the choice changes a result:
tested); a candidate the model flags (validity.model_verdict: diverged, above its critical
speed) is returned as rejected, never as numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .. import model
from ..errors import InvalidInput
from ..params import Params
from ..standard_tests import validity
from ..standard_tests.catalogue import Series

# the model output of each signal a fit can compare (standard_tests.catalogue.SIGNALS names)
OUTPUT_INDEX = {'yaw_rate': model.Y_YAW_RATE, 'lateral_acceleration': model.Y_LAT_ACC,
                'sideslip_angle': model.Y_SIDESLIP, 'steering_wheel_torque': model.Y_SW_TORQUE,
                'steering_wheel_angle': model.Y_SW_ANGLE, 'speed': model.Y_SPEED}
ANGLE_INPUT, TORQUE_INPUT = 'steering_wheel_angle', 'steering_wheel_torque'
MIN_SAMPLES = 10
# from this many cars one batch call costs less than a model.run per car: a block computes its
# 64 lanes whatever number is used, and costs about as much as 11-17 single runs
# (BENCHMARKS.md, Identification)
BATCH_FROM = 16


class RecordError(InvalidInput):
    """A record no fit can use (too short, time not increasing, values not finite)."""


@dataclass(frozen=True)
class InputShift:
    """Offsets and delays of the input signals (the measured value is true + offset, taken
    `delay` s late): one command table per distinct InputShift."""
    steer_offset: float = 0.0
    steer_delay: float = 0.0
    speed_offset: float = 0.0
    speed_delay: float = 0.0


@dataclass
class Simulated:
    """What one call returns per candidate: the outputs on the recording grid (rows, signals)
    or None where the candidate was rejected, and why."""
    outputs: Optional[np.ndarray]
    rejected: str = ''


class Experiment:
    """A record (`series`, from evaluate.read) on the base car `params`, driven by its
    `input_signal` and speed, compared on `outputs`."""

    def __init__(self, source: str, series: Series, params: Params, input_signal: str,
                 outputs: Sequence[str], settle: float = 0.0):
        self.source = source
        self.input_signal = input_signal
        self.outputs = tuple(outputs)
        self.mode = model.MODE_ANGLE if input_signal == ANGLE_INPUT else model.MODE_TORQUE
        t = np.asarray(series.t, float)
        if len(t) < MIN_SAMPLES:
            raise RecordError(f'{source}: {len(t)} samples, a fit needs at least {MIN_SAMPLES}')
        if np.any(np.diff(t) <= 0.0):
            raise RecordError(f'{source}: time does not increase from sample to sample')
        self.t = t - t[0]
        self.steer = np.asarray(getattr(series, input_signal), float)
        self.speed = np.asarray(series.speed, float)
        self.measured = {s: np.asarray(getattr(series, s), float) for s in self.outputs}
        for name, values in [(input_signal, self.steer), ('speed', self.speed),
                             *self.measured.items()]:
            if not np.all(np.isfinite(values)):
                raise RecordError(f'{source}: signal {name} holds values that are not finite')
        self.params = params          # the base car: its straight running starts every run
        self.h = 1.0 / params.simulation.physics_rate_hz
        self.tau_v = params.vehicle.speed_time_constant
        self.d = max(1, int(round(float(np.median(np.diff(self.t))) / self.h)))
        period = self.d * self.h
        self.rows = int(math.ceil(self.t[-1] / period - 1e-9))     # records after t = 0
        self.n = self.rows * self.d
        self.pre_rows = int(math.ceil(settle / period - 1e-9)) if settle > 0.0 else 0
        self.grid = np.arange(self.rows + 1) * period            # t of the recorded rows
        self._index = np.array([OUTPUT_INDEX[s] for s in self.outputs] + [model.Y_STATUS],
                               dtype=np.int64)
        self._tables: dict[InputShift, tuple] = {}

    # --- inputs ---
    def _shifted(self, values: np.ndarray, times: np.ndarray, offset: float, delay: float
                 ) -> np.ndarray:
        """The true signal at `times` from its measurement: measured(t + delay) - offset."""
        return np.interp(times + delay, self.t, values) - offset

    def table(self, shift: InputShift) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x0, u0, commands, commanded) of the run under `shift` (remembered per shift)."""
        if shift not in self._tables:
            if len(self._tables) > 64:
                self._tables.clear()
            k = np.arange(self.n)
            ends = (k + 1) * self.h
            # an angle is the state the step ends in; a torque sample is the command the
            # recorder saw at the step's start (the one the step then applies)
            at = ends if self.mode == model.MODE_ANGLE else k * self.h
            steer = self._shifted(self.steer, at, shift.steer_offset, shift.steer_delay)
            v = self._shifted(self.speed, ends, shift.speed_offset, shift.speed_delay)
            dv = np.interp(ends + shift.speed_delay, self.t, np.gradient(self.speed, self.t))
            speed_cmd = v + self.tau_v * dv
            pre = self.pre_rows * self.d
            commands = np.empty((pre + self.n, 2))
            commands[:pre, 0], commands[:pre, 1] = steer[0], speed_cmd[0]
            commands[pre:, 0], commands[pre:, 1] = steer, speed_cmd
            v0 = float(self._shifted(self.speed, np.zeros(1), shift.speed_offset,
                                     shift.speed_delay)[0])
            x0 = model.initial_state(self.params, v0)
            steer_index = model.U_SW_ANGLE if self.mode == model.MODE_ANGLE \
                else model.U_SW_TORQUE
            u0 = model.inputs(mode=self.mode, speed=float(speed_cmd[0]))
            u0[steer_index] = steer[0]
            commanded = np.array([steer_index, model.U_SPEED], dtype=np.int64)
            self._tables[shift] = (x0, u0, commands, commanded)
        return self._tables[shift]

    # --- simulation ---
    def simulate(self, cars: Sequence[Optional[np.ndarray]], shift: InputShift,
                 batch: Optional[bool] = None) -> list[Simulated]:
        """The outputs of every car (a packed parameter vector, or None: a rejected car) on
        the recording grid: in one batch call (`batch` True, or None and at least BATCH_FROM
        cars), else one model.run per car (False, or fewer cars: a batch block computes its
        64 lanes however few are used). Both give the same numbers bit for bit."""
        out: list[Simulated] = [Simulated(None, 'the parameters are not a valid car')
                                if P is None else Simulated(None) for P in cars]
        live = [j for j, P in enumerate(cars) if P is not None]
        if not live:
            return out
        x0, u0, commands, commanded = self.table(shift)
        n = len(live)
        X = np.tile(x0, (n, 1))
        P = np.stack([c for c in cars if c is not None])     # the cars of `live`, in order
        total = self.pre_rows + self.rows
        Y = np.empty((n, total, len(self._index)))
        if batch or (batch is None and n >= BATCH_FROM):
            model.run_batch_outputs(X, np.tile(u0, (n, 1)), P, self.h, total * self.d, Y,
                                    self.d, self._index, commands, commanded)
        else:
            U = np.tile(u0, (total * self.d, 1))
            U[:, commanded] = commands
            rows = np.empty((total, model.NY))
            for i in range(n):
                model.run(X[i], U, P[i], self.h, total * self.d, rows, self.d)
                Y[i] = rows[:, self._index]
        y0 = np.empty(model.NY)
        for i, j in enumerate(live):
            if self.pre_rows:
                first = Y[i, self.pre_rows - 1]
            else:
                model.outputs(x0, u0, P[i], y0)
                first = y0[self._index]
            rows = np.vstack([first[None, :], Y[i, self.pre_rows:]])
            bits = validity.bits_of(rows[:, -1]) | validity.bits_of(Y[i, :, -1])
            if X[i, model.X_DIVERGED] != 0.0:
                bits |= model.STATUS_DIVERGED
            verdict = validity.model_verdict(bits)
            if verdict is not None or not np.all(np.isfinite(rows[:, :-1])):
                out[j] = Simulated(None, verdict[0] if verdict else 'not finite')
            else:
                out[j] = Simulated(rows[:, :-1])
        return out

    def predict(self, rows: np.ndarray, signal: str, offset: float = 0.0, delay: float = 0.0
                ) -> np.ndarray:
        """A simulated output at the measured times as its sensor gives it: true(t - delay) +
        offset."""
        return np.interp(self.t - delay, self.grid, rows[:, self.outputs.index(signal)]) + offset

    def inputs_at_samples(self) -> dict[str, np.ndarray]:
        """The measured inputs at the samples (for the report)."""
        return {self.input_signal: self.steer, 'speed': self.speed}
