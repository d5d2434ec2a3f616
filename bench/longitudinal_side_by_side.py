#!/usr/bin/env python3
"""The force longitudinal model's cost per step against the Magic Formula lateral car
(speed_lag), side by side in one process.

    .venv/bin/python bench/longitudinal_side_by_side.py [--repeats 7]

config/limit_handling.yaml as it is (speed_lag) and with vehicle.longitudinal_model force, the
same steering input (and the force car's speed held by speed_cmd through its controller): one
vehicle through model.run (10 s at 1 kHz) and a batch of 10,000 for 200 steps, best of
--repeats, alternating between the two cars so that a shared machine disturbs both alike. The
target (docs/longitudinal.md): force <= 1.5 x the lateral car per step. The speed_lag cars
against main: bench/linear_side_by_side.py --configs limit_handling.yaml complex.yaml
default.yaml --n-states 19 --base <main checkout>. No asserts: this prints.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from vehicle_sim import model, params  # noqa: E402


def cases(p):
    P = model.pack(p)
    h = 1.0 / p.simulation.physics_rate_hz
    U = model.inputs(steering_wheel_angle=0.5, speed=p.simulation.initial_speed)
    U1 = U.reshape(1, model.NU)
    none = np.empty((0, model.NY))
    rng = np.random.default_rng(1)
    X0 = np.tile(model.initial_state(p), (10000, 1))
    UB = np.tile(U, (10000, 1))
    UB[:, model.U_SW_ANGLE] = rng.uniform(-1.0, 1.0, 10000)
    PB = np.tile(P, (10000, 1))

    def single():
        x = model.initial_state(p)
        model.run(x, U1, P, h, 10000, none, 1)

    def batch():
        X = X0.copy()
        model.run_batch(X, UB, PB, h, 200)

    return single, batch


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--repeats', type=int, default=7)
    a = ap.parse_args(argv)
    lateral = params.load(os.path.join(ROOT, 'config', 'limit_handling.yaml'))
    cars = {'speed_lag': cases(lateral),
            'force': cases(lateral.replace(**{'vehicle.longitudinal_model': 'force'}))}
    for fns in cars.values():                     # compile / load the caches
        fns[0]()
        fns[1]()
    print(f'force vs speed_lag (limit_handling.yaml), best of {a.repeats} (alternating), '
          f'{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}')
    for i, (what, steps) in enumerate((('single', 10000), ('batch', 2e6))):
        best = {w: np.inf for w in cars}
        cpu = dict(best)
        for _ in range(a.repeats):
            for w, fns in cars.items():
                c0, t0 = time.process_time(), time.perf_counter()
                fns[i]()
                best[w] = min(best[w], time.perf_counter() - t0)
                cpu[w] = min(cpu[w], time.process_time() - c0)
        ns = {w: best[w] / steps * 1e9 for w in cars}
        cns = {w: cpu[w] / steps * 1e9 for w in cars}
        print(f"  {what:6s} per {'step' if what == 'single' else 'vehicle-step'}: "
              f"speed_lag {ns['speed_lag']:.0f} ns, force {ns['force']:.0f} ns "
              f"(force/speed_lag {ns['force'] / ns['speed_lag']:.2f}); CPU time "
              f"{cns['speed_lag']:.0f} / {cns['force']:.0f} ns "
              f"({cns['force'] / cns['speed_lag']:.2f})  (load {os.getloadavg()[0]:.2f})",
              flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
