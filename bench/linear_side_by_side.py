#!/usr/bin/env python3
"""The model's speed, this tree against another checkout, side by side in one process.

    git worktree add /tmp/base <commit>   (or: git archive <commit> | tar -x -C /tmp/base)
    .venv/bin/python bench/linear_side_by_side.py --base /tmp/base [--repeats 7]
    .venv/bin/python bench/linear_side_by_side.py --base /tmp/base \
        --configs limit_handling.yaml complex.yaml       # MF 5.2 tyres (issue 10) and linear

Loads the other checkout's vehicle_sim as a second package (its own numba cache), then times the
same runs alternately in both (one vehicle, model.run, 10 s at 1 kHz; a batch of 10,000 for 200
steps; by default config/complex.yaml and config/default.yaml, the linear tyre): best of
--repeats, so a shared machine disturbs both alike; the load average is printed. Also checks
whether both give bit-identical states (all NX of them). No asserts: this prints.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from vehicle_sim import model, params  # noqa: E402


def load_package(path: str, name: str):
    spec = importlib.util.spec_from_file_location(
        name, os.path.join(path, 'vehicle_sim', '__init__.py'),
        submodule_search_locations=[os.path.join(path, 'vehicle_sim')])
    pkg = importlib.util.module_from_spec(spec)
    sys.modules[name] = pkg
    spec.loader.exec_module(pkg)
    return importlib.import_module(name + '.model'), importlib.import_module(name + '.params')


def cases(M, prm, config):
    p = prm.load(os.path.join(ROOT, 'config', config))
    P = M.pack(p)
    h = 1.0 / p.simulation.physics_rate_hz
    U = M.inputs(steering_wheel_angle=0.035, speed=p.simulation.initial_speed).reshape(1, M.NU)
    none = np.empty((0, M.NY))
    n = 10000
    rng = np.random.default_rng(1)
    X0 = np.tile(M.initial_state(p), (10000, 1))
    UB = np.tile(U[0], (10000, 1))
    UB[:, M.U_SW_ANGLE] = rng.uniform(-0.1, 0.1, 10000)
    PB = np.tile(P, (10000, 1))
    out = {}

    def single():
        x = M.initial_state(p)
        M.run(x, U, P, h, n, none, 1)
        out['single'] = x.copy()

    def batch():
        X = X0.copy()
        M.run_batch(X, UB, PB, h, 200)
        out['batch'] = X.copy()

    return single, batch, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--base', required=True, help='the other checkout (its root directory)')
    ap.add_argument('--repeats', type=int, default=7)
    ap.add_argument('--configs', nargs='+', default=['complex.yaml', 'default.yaml'],
                    help='files in config/ to run')
    a = ap.parse_args(argv)
    Mb, pb = load_package(a.base, 'vehicle_sim_base')
    print(f'this tree vs {a.base}, best of {a.repeats} (alternating), '
          f'{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}')
    for config in a.configs:
        runs = {'this': cases(model, params, config), 'base': cases(Mb, pb, config)}
        for which in runs.values():              # compile / load caches
            which[0]()
            which[1]()
        same = all(np.array_equal(runs['this'][2][k], runs['base'][2][k])
                   for k in ('single', 'batch'))
        best = {(w, k): np.inf for w in runs for k in ('single', 'batch')}
        cpu = dict(best)          # process CPU time (all threads): robust against a loaded machine
        for _ in range(a.repeats):
            for w, (single, batch, _) in runs.items():
                for k, fn in (('single', single), ('batch', batch)):
                    c0, t0 = time.process_time(), time.perf_counter()
                    fn()
                    best[w, k] = min(best[w, k], time.perf_counter() - t0)
                    cpu[w, k] = min(cpu[w, k], time.process_time() - c0)
        print(f'  {config}: states bit-identical: {same}; load average {os.getloadavg()[0]:.2f}')
        for k, steps, unit in (('single', 10000, 'us/step'), ('batch', 2e6, 'M vehicle-steps/s')):
            vals = {w: (best[w, k] / steps * 1e6 if k == 'single' else steps / best[w, k] / 1e6)
                    for w in runs}
            rtf = f"  ({1e3 / vals['this']:.0f}x vs {1e3 / vals['base']:.0f}x real time at 1 kHz)" \
                if k == 'single' else ''
            print(f"    {k:7s} this {vals['this']:8.3f}  base {vals['base']:8.3f}  {unit}  "
                  f"(this/base {vals['this'] / vals['base']:.3f}){rtf}", flush=True)
            ns = {w: cpu[w, k] / steps * 1e9 for w in runs}
            print(f"            CPU time per step: this {ns['this']:.0f} ns, base {ns['base']:.0f} ns "
                  f"(this/base {ns['this'] / ns['base']:.3f})", flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
