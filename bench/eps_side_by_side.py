#!/usr/bin/env python3
"""The model with the steering interfaces (EPS motor input, steer-by-wire, driver) unused, against another checkout, side by
side in one process.

    git archive <commit> | tar -x -C /tmp/base
    .venv/bin/python bench/eps_side_by_side.py --base /tmp/base [--repeats 5]

Like bench/linear_side_by_side.py (whose loader, cases and timing loop it uses), for
config/complex.yaml, config/default.yaml (linear tyres) and config/limit_handling.yaml (Magic
Formula): one vehicle
through model.run (10 s at 1 kHz) and a batch of 10,000 for 200 steps, best of --repeats,
alternating between the trees. Checks that both give bit-identical states (the first 19, the
RK4-integrated ones both trees have). No asserts: this prints.
"""
from __future__ import annotations

import argparse
import functools
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, 'bench'))

from linear_side_by_side import cases, load_package, side_by_side  # noqa: E402

N_STATES = 19          # the states of the base (mechanical-steering) model


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--base', required=True, help='the other checkout (its root directory)')
    ap.add_argument('--repeats', type=int, default=5)
    a = ap.parse_args(argv)
    Mb, pb = load_package(a.base, 'vehicle_sim_base')
    print(f'interfaces unused: this tree vs {a.base}, best of {a.repeats} (alternating), '
          f'{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}')
    side_by_side(functools.partial(cases, n_states=N_STATES),
                 ('complex.yaml', 'default.yaml', 'limit_handling.yaml'), Mb, pb, a.repeats)
    return 0


if __name__ == '__main__':
    sys.exit(main())
