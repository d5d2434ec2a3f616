"""Records made by the project for the identification tests: open-loop runs of a known car
through vehicle_sim's own Session into bags (simulate.OpenLoop through
ros.offline.record_inputs, as vehicle_sim_test run keeps its runs), and noisy CSV copies.

The steering profiles are given at 100 Hz, the rate a steering robot or a logger has, and
interpolated linearly in between: the wheel reaches each profile value at the end of its
physics step (the command of step k is profile((k+1) h)), so the recorded angle samples are the
profile's own values and a replay that interpolates them rebuilds every step's command.
"""
from __future__ import annotations

import csv
import math

import numpy as np

from vehicle_sim.ros.offline import record_inputs
from vehicle_sim.standard_tests import simulate
from vehicle_sim.standard_tests.evaluate import read

RATE = 100.0                 # Hz, the profiles' and the records' sample rate
KMH = 1.0 / 3.6


def knots(duration: float) -> np.ndarray:
    return np.arange(int(round(duration * RATE)) + 1) / RATE


def step(duration: float, amplitude: float, at: float = 1.0, rise: float = 0.15) -> np.ndarray:
    """A step steer: straight to `at`, then a ramp of `rise` s to `amplitude` (rad), held."""
    t = knots(duration)
    return amplitude * np.clip((t - at) / rise, 0.0, 1.0)


def random_steer(duration: float, amplitude: float, seed: int, at: float = 1.0) -> np.ndarray:
    """Band-limited random steer: white noise smoothed over 0.3 s, scaled to `amplitude` RMS,
    faded in over 1 s from `at`."""
    t = knots(duration)
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(len(t))
    kernel = np.hanning(31)
    v = np.convolve(w, kernel / kernel.sum(), mode='same')
    v *= amplitude / np.sqrt(np.mean(v ** 2))
    return v * np.clip(t - at, 0.0, 1.0)


def sweep(duration: float, amplitude: float, f0: float = 0.2, f1: float = 2.5,
          at: float = 1.0) -> np.ndarray:
    """A linear swept sine from f0 to f1 Hz after `at` s of straight running."""
    t = knots(duration)
    tau = np.clip(t - at, 0.0, None)
    span = duration - at
    phase = 2.0 * math.pi * (f0 * tau + 0.5 * (f1 - f0) / span * tau ** 2)
    return amplitude * np.sin(phase) * (t >= at)


def record(params, run: simulate.OpenLoop, bag: str) -> None:
    """The open-loop run through vehicle_sim's Session into the new bag `bag` (as
    vehicle_sim_test run keeps its runs)."""
    p = simulate.run_params(params, run)
    record_inputs(p, simulate.applied_inputs(p, run), str(bag))


def write_bag(params, speed: float, profile: np.ndarray, bag: str) -> None:
    """The run of `profile` (rad at 100 Hz) at constant `speed` (m/s) into the bag `bag`."""
    t = knots((len(profile) - 1) / RATE)
    h = 1.0 / params.simulation.physics_rate_hz
    record(params, simulate.OpenLoop(speed, float(t[-1]),
                                     lambda s: np.interp(s + h, t, profile)), bag)


def noisy_csv(bag: str, path: str, seed: int, noise: dict, offsets: dict | None = None) -> None:
    """The bag's signals as a CSV, with white noise of the given sigmas (SI) and constant
    offsets added to the named signals."""
    names = ('steering_wheel_angle', 'steering_wheel_torque', 'yaw_rate',
             'lateral_acceleration', 'sideslip_angle', 'speed')
    s = read(str(bag), names)
    rng = np.random.default_rng(seed)
    columns = {n: np.array(getattr(s, n), float) for n in names}
    for n, sigma in noise.items():
        columns[n] = columns[n] + sigma * rng.standard_normal(len(s.t))
    for n, value in (offsets or {}).items():
        columns[n] = columns[n] + value
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(('t',) + names)
        for i in range(len(s.t)):
            w.writerow([repr(float(s.t[i]))] + [repr(float(columns[n][i])) for n in names])
