#!/usr/bin/env python3
"""Benchmark of the standard-test catalogue offline.

    .venv/bin/python bench/standard_tests.py [--config config/default.yaml] [--repeats 3]
                                             [--bags]

1. The whole catalogue (every test registered in vehicle_sim.standard_tests.TESTS), one car,
   left and right: wall time of simulate + KPIs per test and in total. Target: <= 10 s.
2. Ten cars (the config's car with the CG moved from lF = 1.0 m to 1.8 m in ten steps: all
   understeering, like the chapter's ten-car studies), the whole catalogue each, both
   directions, in one process and over two worker processes (forked, warm). Target: <= 30 s.
3. With --bags: one car through `vehicle_sim_test run all` (the report drawn), three ways
   taken in turn in one process: --no-bags; the open-loop runs' bags only (what the CLI kept
   before the closed-loop runs kept bags: their extra['input_table'] is dropped); every run
   kept as a bag through Session + Recorder. The differences are what bags cost.

Warm cache: numba compiles (or loads its cache) and every test runs once before any timing;
each figure is the best of --repeats (the machine is shared; the minimum is the least
disturbed). No asserts: this prints.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import dataclasses
import io
import multiprocessing as mp
import os
import platform
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from vehicle_sim import params  # noqa: E402
from vehicle_sim.standard_tests import TESTS, cli, simulate  # noqa: E402


def catalogue(p) -> dict[str, float]:
    """Seconds per test (both directions) for one car, from scratch (the remembered input
    amplitudes are forgotten first, so every repeat does all the work)."""
    simulate._AMPLITUDES.clear()
    out = {}
    for name, test in TESTS.items():
        t0 = time.perf_counter()
        for direction in ('left', 'right'):
            test.simulate(p, direction)
        out[name] = time.perf_counter() - t0
    return out


CARS: list = []


def _catalogue_of_car(i: int) -> float:
    return sum(catalogue(CARS[i]).values())


@contextlib.contextmanager
def _open_loop_bags_only(active: bool):
    """While active, the tests' runs carry no input table (the closed-loop ones then keep no
    bag, as before they did); the open-loop ones keep theirs (extra['open_loop'])."""
    if not active:
        yield
        return
    saved = dict(TESTS)

    def strip(simulate_fn):
        def run(*a, **kw):
            made = simulate_fn(*a, **kw)
            for r in made:
                r.extra.pop('input_table', None)
            return made
        return run
    for name, t in saved.items():
        TESTS[name] = dataclasses.replace(t, simulate=strip(t.simulate))
    try:
        yield
    finally:
        TESTS.update(saved)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', default=os.path.join(ROOT, 'config', 'default.yaml'))
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--bags', action='store_true')
    args = ap.parse_args()
    car = params.load(args.config)
    print(f'{platform.python_version()} on {os.cpu_count()} cores, load average '
          f'{os.getloadavg()[0]:.2f}; {len(TESTS)} tests: {", ".join(TESTS)}')
    t0 = time.perf_counter()
    catalogue(car)
    print(f'warm-up (kernels from the numba cache, every test once): '
          f'{time.perf_counter() - t0:.2f} s')

    best: dict[str, float] = {}
    totals = []
    for _ in range(args.repeats):
        times = catalogue(car)
        totals.append(sum(times.values()))
        for k, v in times.items():
            best[k] = min(best.get(k, float('inf')), v)
    print(f'\n1. whole catalogue, one car ({os.path.basename(args.config)}), left and right: '
          f'{min(totals):.2f} s best of {args.repeats} (target <= 10 s)')
    for k, v in best.items():
        print(f'   {k:<26} {v:6.3f} s')

    lf = [1.0 + 0.8 * i / 9 for i in range(10)]
    l = car.wheelbase
    cars = [car.replace(**{'vehicle.cg_to_front_axle': a, 'vehicle.cg_to_rear_axle': l - a})
            for a in lf]
    CARS[:] = cars              # the forked workers inherit them (Params do not pickle)
    totals = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        for c in cars:
            catalogue(c)
        totals.append(time.perf_counter() - t0)
    print(f'\n2. whole catalogue, ten cars (lF = 1.0 .. 1.8 m), left and right: '
          f'{min(totals):.2f} s best of {args.repeats} (target <= 30 s)')

    totals = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        with concurrent.futures.ProcessPoolExecutor(2, mp_context=mp.get_context('fork')) as ex:
            list(ex.map(_catalogue_of_car, range(len(cars))))
        totals.append(time.perf_counter() - t0)
    print(f'   the same over 2 worker processes (one car each at a time): {min(totals):.2f} s '
          f'best of {args.repeats}')

    if args.bags:
        ways = {'--no-bags': ['--no-bags'], 'open-loop bags only': [], 'every run a bag': []}
        best3 = {w: float('inf') for w in ways}
        sizes = {}
        for _ in range(args.repeats):
            for way, extra in ways.items():
                with tempfile.TemporaryDirectory() as d, _open_loop_bags_only(
                        way == 'open-loop bags only'):
                    t0 = time.perf_counter()
                    with contextlib.redirect_stdout(io.StringIO()):
                        cli.main(['run', 'all', '--params', args.config, '-o', d,
                                  '--no-progress', *extra])
                    best3[way] = min(best3[way], time.perf_counter() - t0)
                    sizes[way] = sum(os.path.getsize(os.path.join(r, f))
                                     for r, _, fs in os.walk(d) for f in fs)
        print(f'\n3. vehicle_sim_test run all, one car, left and right, report drawn '
              f'(best of {args.repeats}):')
        for way in ways:
            print(f'   {way:<22} {best3[way]:6.2f} s   {sizes[way] / 1e6:7.1f} MB written')
    print(f'\nload average after: {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
