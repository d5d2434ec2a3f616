#!/usr/bin/env python3
"""Benchmark of vehicle_sim.identify: the time of a fit, beside a plain scipy fit.

    .venv/bin/python bench/identify.py [--config config/default.yaml] [--seconds 60]
                                       [--repeats 1]

The record: --seconds of 100 Hz data (yaw rate, lateral acceleration, sideslip angle,
steering-wheel torque: with it the mass is told from the stiffnesses) of the config's car at
80 km/h under a random then a swept-sine steer (about 3 m/s^2 at most), simulated at 1 kHz by
model.run and written as a CSV with white noise (yaw rate 0.005 rad/s, lateral acceleration
0.05 m/s^2, sideslip 0.002 rad, torque 0.05 N m). Four parameters start 20 % off the truth:
both cornering stiffnesses, the yaw inertia and the mass.

1. vehicle_sim.identify.identify on the CSV (noise given, so one pass: the restarts side by
   side, the Jacobian from one batch simulation of the perturbed cars per iteration); then
   once more with the noise estimated from the residuals (the default: more passes).
2. A plain fit: scipy.optimize.least_squares ('trf', the same bounds, weights and the same three
   starts one after another) whose residual function calls model.run once per evaluation and
   whose Jacobian is scipy's own 2-point differences (one model.run per unknown).
Both print the wall time, the residual evaluations and the fitted values against the truth.
The machine is shared: compare the two in the same run, not with other runs. No asserts.
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import least_squares

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from vehicle_sim import model, params as _params  # noqa: E402
from vehicle_sim.identify import identify  # noqa: E402
from vehicle_sim.identify.experiment import OUTPUT_INDEX  # noqa: E402
from vehicle_sim.identify.fit import START_FACTORS  # noqa: E402

NAMES = ('tyres.cornering_stiffness_front', 'tyres.cornering_stiffness_rear',
         'vehicle.yaw_inertia', 'vehicle.mass')
NOISE = {'yaw_rate': 0.005, 'lateral_acceleration': 0.05, 'sideslip_angle': 0.002,
         'steering_wheel_torque': 0.05}
OUTS = {s: OUTPUT_INDEX[s] for s in NOISE}
SPEED = 80.0 / 3.6


def profile(seconds: float, seed: int = 1) -> np.ndarray:
    """Steering-wheel angle at 100 Hz: 1 s straight, random steer, then a 0.2-2 Hz sweep."""
    t = np.arange(int(seconds * 100) + 1) / 100.0
    rng = np.random.default_rng(seed)
    w = np.convolve(rng.standard_normal(len(t)), np.hanning(31) / np.hanning(31).sum(), 'same')
    half = t < seconds / 2
    a = np.where(half, 0.2 * w / np.sqrt(np.mean(w ** 2)), 0.0)
    tau = np.clip(t - seconds / 2, 0.0, None)
    f0, f1 = 0.2, 2.0
    a += np.where(half, 0.0, 0.25 * np.sin(2 * math.pi * (f0 * tau + 0.5 * (f1 - f0)
                                                           / (seconds / 2) * tau ** 2)))
    return a * np.clip(t - 1.0, 0.0, 1.0)


def table(p, knots: np.ndarray) -> np.ndarray:
    h = 1.0 / p.simulation.physics_rate_hz
    n = (len(knots) - 1) * 10
    t = np.arange(len(knots)) / 100.0
    U = np.tile(model.inputs(speed=SPEED), (n, 1))
    U[:, model.U_SW_ANGLE] = np.interp((np.arange(n) + 1) * h, t, knots)
    return U


def outputs(p, U) -> np.ndarray:
    """Rows at t = 0, 10 ms, ... of the outputs of the car p under U (model.run)."""
    h = 1.0 / p.simulation.physics_rate_hz
    x = model.initial_state(p, SPEED)
    P = model.pack(p)
    Y = np.empty((len(U) // 10 + 1, model.NY))
    model.outputs(x, U[0], P, Y[0])
    model.run(x, U, P, h, len(U), Y[1:], 10)
    return Y


def write_csv(path: str, p, knots: np.ndarray, seed: int = 2) -> dict:
    Y = outputs(p, table(p, knots))
    rng = np.random.default_rng(seed)
    cols = {s: Y[:, i] + NOISE[s] * rng.standard_normal(len(Y)) for s, i in OUTS.items()}
    t = np.arange(len(Y)) / 100.0
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['t', 'steering_wheel_angle', 'speed', *cols])
        for i in range(len(t)):
            w.writerow([repr(float(t[i])), repr(float(knots[i])), repr(SPEED)]
                       + [repr(float(cols[s][i])) for s in cols])
    return cols


def plain_fit(base, knots, measured, starts) -> tuple[float, int, np.ndarray]:
    """least_squares with model.run per residual and scipy's 2-point Jacobian."""
    from vehicle_sim.params import SPECS, ParameterError
    U = table(base, knots)
    x0 = np.array([base.to_flat()[n] for n in NAMES])
    lb = np.array([SPECS[n].low for n in NAMES]) / x0
    ub = np.array([SPECS[n].high for n in NAMES]) / x0
    nfev = [0]

    def fun(theta):
        nfev[0] += 1
        try:
            p = base.replace(**{n: float(v) for n, v in zip(NAMES, theta * x0)})
        except ParameterError:
            return np.concatenate([1e3 * (np.abs(measured[s]) / NOISE[s] + 1) for s in OUTS])
        Y = outputs(p, U)
        return np.concatenate([(Y[:, i] - measured[s]) / NOISE[s] for s, i in OUTS.items()])

    best = None
    for s in starts:
        res = least_squares(fun, s, bounds=(lb, ub), method='trf', x_scale=1.0, ftol=1e-10,
                            xtol=1e-10, gtol=1e-10, max_nfev=60 * (len(NAMES) + 1))
        if best is None or res.cost < best.cost:
            best = res
    return best.cost, nfev[0], best.x * x0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--config', default=os.path.join(ROOT, 'config', 'default.yaml'))
    ap.add_argument('--seconds', type=float, default=60.0)
    ap.add_argument('--repeats', type=int, default=1)
    args = ap.parse_args()
    truth = _params.load(args.config)
    flat = truth.to_flat()
    base = truth.replace(**{n: flat[n] * 1.2 for n in NAMES})
    knots = profile(args.seconds)
    print(f'record: {args.seconds:g} s at 100 Hz, physics {truth.simulation.physics_rate_hz:g} '
          f'Hz, {len(NAMES)} parameters ({", ".join(NAMES)}), base car 20 % off the truth')
    with tempfile.TemporaryDirectory() as tmp:
        csv_path = os.path.join(tmp, 'record.csv')
        measured = write_csv(csv_path, truth, knots)
        # warm-up (numba's cache load, scipy imports) outside the timings
        identify([csv_path], base, list(NAMES[:1]), noise=NOISE)
        for r in range(args.repeats):
            t0 = time.perf_counter()
            res = identify([csv_path], base, list(NAMES), noise=NOISE)
            t1 = time.perf_counter()
            print(f'vehicle_sim.identify: {t1 - t0:.2f} s wall (converged {res.converged}; '
                  f'{1 + len(START_FACTORS)} starts side by side)')
            for n, v, s in zip(res.names, res.values, res.std):
                print(f'    {n:34s} {v:12.6g}  truth {flat[n]:12.6g}  '
                      f'({(v / flat[n] - 1) * 100:+.3f} %, std {s if s is None else f"{s:.3g}"})')
        t0 = time.perf_counter()
        res = identify([csv_path], base, list(NAMES))
        t1 = time.perf_counter()
        print(f'vehicle_sim.identify, noise estimated from the residuals (the default: passes '
              f'until the weights settle): {t1 - t0:.2f} s wall; sigma '
              + ', '.join(f'{s} {v:.4g}' for s, v in res.sigma.items()))
        starts = [np.ones(len(NAMES))] + [np.full(len(NAMES), f) for f in START_FACTORS]
        t0 = time.perf_counter()
        cost, nfev, values = plain_fit(base, knots, measured, starts)
        t1 = time.perf_counter()
        print(f'plain scipy fit (model.run per residual, 2-point Jacobian, '
              f'{len(starts)} starts in turn): {t1 - t0:.2f} s wall, {nfev} model.run calls')
        for n, v in zip(NAMES, values):
            print(f'    {n:34s} {v:12.6g}  truth {flat[n]:12.6g}  '
                  f'({(v / flat[n] - 1) * 100:+.3f} %)')


if __name__ == '__main__':
    main()
