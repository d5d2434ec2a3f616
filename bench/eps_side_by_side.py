#!/usr/bin/env python3
"""The model with the issue-12 steering interfaces unused, against another checkout, side by
side in one process.

    git archive <commit> | tar -x -C /tmp/base
    .venv/bin/python bench/eps_side_by_side.py --base /tmp/base [--repeats 5]

Like bench/linear_side_by_side.py (whose loader it uses), for config/complex.yaml,
config/default.yaml (linear tyres) and config/limit_handling.yaml (Magic Formula): one vehicle
through model.run (10 s at 1 kHz) and a batch of 10,000 for 200 steps, best of --repeats,
alternating between the trees. Checks that both give bit-identical states (the first 19, the
RK4-integrated ones both trees have). No asserts: this prints.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, 'bench'))

from linear_side_by_side import load_package, side_by_side  # noqa: E402

N_STATES = 19          # the states of the base (pre-issue-12) model


def cases(M, prm, config):
    p = prm.load(os.path.join(ROOT, 'config', config))
    P = M.pack(p)
    h = 1.0 / p.simulation.physics_rate_hz
    U = M.inputs(steering_wheel_angle=0.035, speed=p.simulation.initial_speed).reshape(1, M.NU)
    none = np.empty((0, M.NY))
    rng = np.random.default_rng(1)
    X0 = np.tile(M.initial_state(p), (10000, 1))
    UB = np.tile(U[0], (10000, 1))
    UB[:, M.U_SW_ANGLE] = rng.uniform(-0.1, 0.1, 10000)
    PB = np.tile(P, (10000, 1))
    out = {}

    def single():
        x = M.initial_state(p)
        M.run(x, U, P, h, 10000, none, 1)
        out['single'] = x[:N_STATES].copy()

    def batch():
        X = X0.copy()
        M.run_batch(X, UB, PB, h, 200)
        out['batch'] = X[:, :N_STATES].copy()

    return single, batch, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--base', required=True, help='the other checkout (its root directory)')
    ap.add_argument('--repeats', type=int, default=5)
    a = ap.parse_args(argv)
    Mb, pb = load_package(a.base, 'vehicle_sim_base')
    print(f'interfaces unused: this tree vs {a.base}, best of {a.repeats} (alternating), '
          f'{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}')
    side_by_side(cases, ('complex.yaml', 'default.yaml', 'limit_handling.yaml'), Mb, pb,
                 a.repeats)
    return 0


if __name__ == '__main__':
    sys.exit(main())
