#!/usr/bin/env python3
"""Benchmark of the vehicle_sim model kernels.

    .venv/bin/python bench/model.py [--config config/complex.yaml] [--seconds 10]
                                    [--batch 10000] [--batch-steps 200] [--repeats 5]

1. One vehicle, complex steering level, 1 kHz, constant inputs (steering-wheel angle held at
   2 deg after a step, 80 km/h): microseconds per step amortised and the real-time factor,
   a) through model.run over --seconds of simulated time (one numba call),
   b) through Simulator.advance, the path the node uses: advance(10) per call (the default
      1 kHz physics / 100 Hz publish: one call per publish period) and advance(1) per call
      (the worst case: a Python call per physics step).
   Targets: >= 500x real time, <= 2 us per step.
2. A batch of --batch vehicles through model.run_batch (blocks of model.BLOCK vehicles in
   SIMD lanes, numba prange over the blocks, both cores): vehicle-steps per second, a) every
   vehicle at the config's steering level (each block runs that level's code only), b) the
   levels analytic, simple, complex in turn (every block mixed: all levels' code in every lane).
   Target: >= 20 million.
3. Nonlinear tyres, --tyres-config (default config/limit_handling.yaml, MF 5.2, two
   tyres per axle, complex steering): one vehicle through model.run, and the batch.
   Targets: >= 3000x real time, >= 12 million vehicle-steps/s. Also whether the batch's loop
   over lanes compiled to SIMD (its packed vs scalar divisions; x86-64 only).

Numba compiles (or loads its cache) before any timing; every figure is the best of --repeats
runs (the machine is shared, the minimum is the least disturbed).  No asserts: this prints.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

import numba
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from vehicle_sim import model, params  # noqa: E402

TARGET_RT = 500.0
TARGET_US = 2.0
TARGET_BATCH = 20e6
TARGET_RT_MF = 3000.0
TARGET_BATCH_MF = 12e6


CPU = {'cpu': 0.0}


def best(fn, repeats):
    """(best, median) wall time; CPU['cpu'] gets the best process CPU time (all threads)."""
    times, cpus = [], []
    for _ in range(repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    CPU['cpu'] = min(cpus)
    return min(times), sorted(times)[len(times) // 2]


def single(p, seconds, repeats):
    h = 1.0 / p.simulation.physics_rate_hz
    n = int(round(seconds / h))
    P = model.pack(p)
    U = model.inputs(mode=model.MODE_ANGLE, steering_wheel_angle=math.radians(2.0),
                     speed=p.simulation.initial_speed).reshape(1, model.NU)
    no_rows = np.empty((0, model.NY))
    model.run(model.initial_state(p), U, P, h, 10, no_rows, 1)         # compile / load cache
    x = model.initial_state(p)

    def go():
        x[:] = model.initial_state(p)
        model.run(x, U, P, h, n, no_rows, 1)

    t_min, t_med = best(go, repeats)
    return n, h, t_min, t_med, CPU['cpu'], x


def simulator(p, seconds, repeats, per_call):
    sim = model.Simulator(p)
    h = sim.h
    n = int(round(seconds / h)) // per_call * per_call
    sim.set_inputs(mode=model.MODE_ANGLE, steering_wheel_angle=math.radians(2.0))
    sim.advance(per_call)                                             # compile / load cache
    calls = n // per_call

    def go():
        sim.reset()
        sim.set_inputs(mode=model.MODE_ANGLE, steering_wheel_angle=math.radians(2.0))
        advance = sim.advance
        for _ in range(calls):
            advance(per_call)

    t_min, t_med = best(go, repeats)
    return n, h, t_min, t_med, CPU['cpu'], sim.x


def batch(p, n_vehicles, n_steps, repeats, mixed=False):
    h = 1.0 / p.simulation.physics_rate_hz
    P1 = model.pack(p)
    x1 = model.initial_state(p)
    rng = np.random.default_rng(1)
    X = np.tile(x1, (n_vehicles, 1))
    U = np.tile(model.inputs(mode=model.MODE_ANGLE, speed=x1[model.X_SPEED]), (n_vehicles, 1))
    U[:, model.U_SW_ANGLE] = rng.uniform(-0.1, 0.1, n_vehicles)        # different cars' inputs
    P = np.tile(P1, (n_vehicles, 1))
    if mixed:
        for k, level in enumerate(params.STEERING_MODELS):
            P[k::len(params.STEERING_MODELS)] = model.pack(p.replace(**{'steering.model': level}))
    X0 = X.copy()
    model.run_batch(X.copy(), U, P, h, 2)                             # compile / load cache

    def go():
        X[:] = X0
        model.run_batch(X, U, P, h, n_steps)

    t_min, t_med = best(go, repeats)
    return n_vehicles * n_steps, t_min, t_med, CPU['cpu'], X


def verdict(ok):
    return 'meets target' if ok else 'MISSES target'


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--config', default=os.path.join(ROOT, 'config', 'complex.yaml'))
    ap.add_argument('--seconds', type=float, default=10.0, help='simulated time per run, s')
    ap.add_argument('--batch', type=int, default=10000, help='vehicles in the batch')
    ap.add_argument('--batch-steps', type=int, default=200, help='steps per batch run')
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--tyres-config', default=os.path.join(ROOT, 'config', 'limit_handling.yaml'),
                    help='params file of the nonlinear-tyre case')
    ap.add_argument('--only-tyres', action='store_true', help='the nonlinear-tyre case only')
    a = ap.parse_args(argv)
    if a.only_tyres:
        return nonlinear_tyres(a)
    p = params.load(a.config)
    print(f'vehicle_sim model benchmark: {os.path.relpath(a.config, ROOT)} '
          f'(steering.model {p.steering.model}), {p.simulation.physics_rate_hz:g} Hz, '
          f'{a.seconds:g} s simulated per run, best of {a.repeats}')
    print(f'  python {platform.python_version()}, numpy {np.__version__}, '
          f'numba {numba.__version__}, {os.cpu_count()} CPUs, '
          f'numba threads {numba.get_num_threads()}')
    rows = []
    n, h, t_min, t_med, cpu, x = single(p, a.seconds, a.repeats)
    rows.append(('model.run (one call)', n, h, t_min, t_med, cpu, x))
    for per_call in (10, 1):
        n, h, t_min, t_med, cpu, x = simulator(p, a.seconds, a.repeats, per_call)
        rows.append((f'Simulator.advance({per_call}) x {n // per_call}', n, h, t_min, t_med, cpu,
                     x))
    print()
    print(f"  {'one vehicle':34s} {'us/step':>9s} {'(median)':>9s} {'(CPU)':>8s} "
          f"{'x real time':>12s}")
    for name, n, h, t_min, t_med, cpu, x in rows:
        us = t_min / n * 1e6
        rt = n * h / t_min
        ok = rt >= TARGET_RT and us <= TARGET_US
        bad = '' if x[model.X_DIVERGED] == 0.0 else '  (diverged!)'
        print(f'  {name:34s} {us:9.3f} {t_med / n * 1e6:9.3f} {cpu / n * 1e6:8.3f} {rt:12.0f}   '
              f'{verdict(ok)} (>= {TARGET_RT:g}x, <= {TARGET_US:g} us){bad}')
    print()
    print(f'  batch: {a.batch} vehicles x {a.batch_steps} steps through model.run_batch')
    ncpu = os.cpu_count() or 1
    for mixed in (False, True):
        steps, t_min, t_med, cpu, X = batch(p, a.batch, a.batch_steps, a.repeats, mixed)
        rate = steps / t_min
        print(f"  {'levels ' + '/'.join(params.STEERING_MODELS) if mixed else p.steering.model}:")
        print(f'  {rate / 1e6:9.2f} million vehicle-steps/s (median {steps / t_med / 1e6:.2f}), '
              f'{t_min / steps * 1e9:.1f} ns per vehicle-step   '
              f'{verdict(rate >= TARGET_BATCH)} (>= {TARGET_BATCH / 1e6:g} million)')
        print(f'  CPU time {cpu / steps * 1e9:.0f} ns per vehicle-step (all threads): '
              f'{steps / cpu * ncpu / 1e6:.2f} million/s if all {ncpu} cores were free')
        if np.any(X[:, model.X_DIVERGED] != 0.0):
            print('  (some batch vehicles diverged!)')
    return nonlinear_tyres(a)


def lane_loop_simd(p, tyre):
    """Whether one RK4 stage's loop over a run_batch block's lanes compiled to SIMD: the packed
    and scalar divisions in its machine code (x86-64; a block of BLOCK lanes at p's level).
    A branch around loads in any inlined lane function (e.g. `if ...: x = P[...]`, as in
    _assist_torque) is enough to keep LLVM from vectorising the whole loop (its remark: "control
    flow cannot be substituted for a select"). This compiles the stage on its own; whether
    run_batch's copy vectorises too is not shown (BENCHMARKS.md, nonlinear tyres)."""
    import re

    from vehicle_sim.model import dynamics, integrate

    level = float(model.LEVELS[p.steering.model])

    @numba.njit(error_model='numpy')
    def stage(column):
        S = np.empty((model.L_ROWS, model.BLOCK))
        xs, us, Ps, k1, k2, k3, k4, xt, aux = integrate._lane_views(S)
        for j in range(model.BLOCK):
            for i in range(model.L_ROWS):
                S[i, j] = column[i]
        dynamics._evaluate(xs, us, Ps, k1, aux, model.BLOCK, level, tyre, 0.0)   # ext: plain
        return S[model.L_K, 0]

    column = np.zeros(model.L_ROWS)
    column[:model.NX] = model.initial_state(p)
    column[model.NX:model.NX + model.NU] = model.inputs(speed=p.simulation.initial_speed)
    column[model.NX + model.NU:model.NX + model.NU + model.NP] = model.pack(p)
    stage(column)
    asm = '\n'.join(stage.inspect_asm().values())
    packed = len(re.findall(r'\bv?divpd\s', asm))
    scalar = len(re.findall(r'\bv?divsd\s', asm))
    return packed, scalar


def nonlinear_tyres(a):
    p = params.load(a.tyres_config)
    print()
    print(f'  nonlinear tyres: {os.path.relpath(a.tyres_config, ROOT)} (tyres.model '
          f'{p.tyres.model}, steering.model {p.steering.model})')
    n, h, t_min, t_med, cpu, x = single(p, a.seconds, a.repeats)
    rt = n * h / t_min
    print(f'  model.run (one call)     {t_min / n * 1e6:9.3f} us/step (median '
          f'{t_med / n * 1e6:.3f}) {rt:9.0f} x real time   {verdict(rt >= TARGET_RT_MF)} '
          f'(>= {TARGET_RT_MF:g}x)')
    steps, t_min, t_med, cpu, X = batch(p, a.batch, a.batch_steps, a.repeats)
    rate = steps / t_min
    print(f'  batch {a.batch} x {a.batch_steps}: {rate / 1e6:9.2f} million vehicle-steps/s '
          f'(median {steps / t_med / 1e6:.2f})   {verdict(rate >= TARGET_BATCH_MF)} '
          f'(>= {TARGET_BATCH_MF / 1e6:g} million)')
    print(f'  CPU time {cpu / steps * 1e9:.0f} ns per vehicle-step (all threads)')
    if np.any(X[:, model.X_DIVERGED] != 0.0) or x[model.X_DIVERGED] != 0.0:
        print('  (some vehicles diverged!)')
    if platform.machine() in ('x86_64', 'AMD64'):
        packed, scalar = lane_loop_simd(p, 1.0)
        print(f'  batch lane loop (one RK4 stage): {packed} packed, {scalar} scalar divisions in '
              f'its machine code: {"SIMD" if packed > scalar else "NOT vectorised"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
