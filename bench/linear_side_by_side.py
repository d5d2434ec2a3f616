#!/usr/bin/env python3
"""The linear tyre's speed, this tree against another checkout, side by side in one process.

    git worktree add /tmp/base <commit>   (or: git archive <commit> | tar -x -C /tmp/base)
    .venv/bin/python bench/linear_side_by_side.py --base /tmp/base [--repeats 7]

Loads the other checkout's vehicle_sim as a second package (its own numba cache), then times the
same runs alternately in both (one vehicle, model.run, 10 s at 1 kHz; a batch of 10,000 for 200
steps; config/complex.yaml and config/default.yaml): best of --repeats, so a shared machine
disturbs both alike. Also checks that both give bit-identical states. No asserts: this prints.
"""
from __future__ import annotations

import argparse
import functools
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


def cases(M, prm, config, n_states=15):
    """(single, batch, out): one vehicle for 10 s, a batch of 10,000 for 200 steps; out keeps
    the first n_states states of each."""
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
        out['single'] = x[:n_states].copy()

    def batch():
        X = X0.copy()
        M.run_batch(X, UB, PB, h, 200)
        out['batch'] = X[:, :n_states].copy()

    return single, batch, out


def side_by_side(cases_of, configs, Mb, pb, repeats):
    """Time cases_of(model, params, config) -> (single, batch, out) in this tree and the base
    alternately, best of `repeats`, and print the figures and whether the states agree."""
    for config in configs:
        runs = {'this': cases_of(model, params, config), 'base': cases_of(Mb, pb, config)}
        for which in runs.values():              # compile / load caches
            which[0]()
            which[1]()
        same = all(np.array_equal(runs['this'][2][k], runs['base'][2][k])
                   for k in ('single', 'batch'))
        best = {(w, k): np.inf for w in runs for k in ('single', 'batch')}
        cpu = dict(best)          # process CPU time (all threads): robust against a loaded machine
        # all single runs first: after a batch, numba's worker threads spin on for a while, and
        # a single run timed then shares the machine with them
        for i, k in enumerate(('single', 'batch')):
            for _ in range(repeats):
                for w, fns in runs.items():
                    c0, t0 = time.process_time(), time.perf_counter()
                    fns[i]()
                    best[w, k] = min(best[w, k], time.perf_counter() - t0)
                    cpu[w, k] = min(cpu[w, k], time.process_time() - c0)
        print(f'  {config}: states bit-identical: {same}  (load {os.getloadavg()[0]:.2f})')
        for k, steps, unit in (('single', 10000, 'us/step'), ('batch', 2e6, 'M vehicle-steps/s')):
            vals = {w: (best[w, k] / steps * 1e6 if k == 'single' else steps / best[w, k] / 1e6)
                    for w in runs}
            rtf = f"  ({1e3 / vals['this']:.0f}x vs {1e3 / vals['base']:.0f}x real time at 1 kHz)" \
                if k == 'single' else ''
            print(f"    {k:7s} this {vals['this']:8.3f}  base {vals['base']:8.3f}  {unit}  "
                  f"(this/base {vals['this'] / vals['base']:.3f}){rtf}", flush=True)
            ns = {w: cpu[w, k] / steps * 1e9 for w in runs}
            print(f"            CPU time per step: this {ns['this']:.0f} ns, base {ns['base']:.0f} "
                  f"ns (this/base {ns['this'] / ns['base']:.3f})", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--base', required=True, help='the other checkout (its root directory)')
    ap.add_argument('--repeats', type=int, default=7)
    ap.add_argument('--configs', nargs='+', default=['complex.yaml', 'default.yaml'],
                    help='files in config/ to run (limit_handling.yaml: Magic Formula tyres)')
    ap.add_argument('--n-states', type=int, default=15,
                    help='states compared (15 linear; 19 with the nonlinear tyres)')
    a = ap.parse_args(argv)
    Mb, pb = load_package(a.base, 'vehicle_sim_base')
    print(f'this tree vs {a.base}, best of {a.repeats} (alternating), '
          f'{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}')
    side_by_side(functools.partial(cases, n_states=a.n_states), a.configs, Mb, pb, a.repeats)
    return 0


if __name__ == '__main__':
    sys.exit(main())
