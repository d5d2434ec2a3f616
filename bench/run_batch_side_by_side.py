#!/usr/bin/env python3
"""run_batch of this tree against run_batch of an older commit, in one process.  Prints.

    .venv/bin/python bench/run_batch_side_by_side.py OLD_PACKAGE_DIR [--cars 2048] [--repeats 5]

OLD_PACKAGE_DIR: a directory holding an older vehicle_sim as the package `vehicle_sim_old`, e.g.
    mkdir /tmp/old && git archive COMMIT vehicle_sim | tar -x -C /tmp/old \\
        && mv /tmp/old/vehicle_sim /tmp/old/vehicle_sim_old
(its kernels compile on first use: about a minute quiet).  Both run the same cars (the complex
level, masses spread), alternating, one numba thread and all of them; CPU and wall seconds, and
whether the final states agree bit for bit.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import time

import numba
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('old_dir')
    ap.add_argument('--cars', type=int, default=2048)
    ap.add_argument('--steps', type=int, default=2000)
    ap.add_argument('--repeats', type=int, default=5)
    a = ap.parse_args()
    sys.path.insert(0, a.old_dir)
    from vehicle_sim import model as new, params
    old = importlib.import_module('vehicle_sim_old.model')
    p = params.load(os.path.join(ROOT, 'config', 'default.yaml')).replace(
        **{'steering.model': 'complex'})
    P = np.tile(new.pack(p), (a.cars, 1))
    P[:, new.P_MASS] *= np.linspace(0.9, 1.1, a.cars)
    X0 = np.tile(new.initial_state(p, 27.8), (a.cars, 1))
    U = np.tile(new.inputs(speed=27.8, steering_wheel_angle=0.05), (a.cars, 1))
    for m in (old, new):
        m.run_batch(X0.copy(), U, P, 1e-3, 2)
    print(f'run_batch, {a.cars} cars x {a.steps} steps, load average {os.getloadavg()[0]:.2f}')
    for threads in (1, numba.config.NUMBA_NUM_THREADS):
        numba.set_num_threads(threads)
        times = {'old': [], 'new': []}
        finals = {}
        for _ in range(a.repeats):
            for name, m in (('old', old), ('new', new)):
                X = X0.copy()
                c0, w0 = time.process_time(), time.perf_counter()
                m.run_batch(X, U, P, 1e-3, a.steps)
                times[name].append((time.process_time() - c0, time.perf_counter() - w0))
                finals[name] = X
        same = np.array_equal(finals['old'], finals['new'])
        for name in ('old', 'new'):
            c = np.median([t[0] for t in times[name]])
            w = np.median([t[1] for t in times[name]])
            print(f'  {threads} thread(s) {name}: median {c:.3f} s CPU, {w:.3f} s wall '
                  f'({a.cars * a.steps / w / 1e6:.1f} M vehicle-steps/s)')
        print(f'  final states bit for bit equal: {same}')
    print(f'load average {os.getloadavg()[0]:.2f} at the end')
    return 0


if __name__ == '__main__':
    sys.exit(main())
