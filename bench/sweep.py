#!/usr/bin/env python3
"""Benchmark of vehicle_sim.sweep.  Prints; asserts nothing.

    .venv/bin/python bench/sweep.py [--cars 10000] [--duration 5] [--repeats 2] [--no-cluster]

1. Local, side by side in this process: a study of --cars cars (examples/monte_carlo_10000.yaml's
   Monte Carlo, complex steering level), a --duration s step steer at 1 kHz, against
   model.run_batch's raw throughput on the same cars (one call, --duration s, both cores):
   a) the study on local processes (every core: this process and one spawned per further core;
      KPI extraction and Parquet writing included, plots off), as a user runs it (process
      start-up included), then the batches alone on an already started pool of every core;
   b) the study in this process alone (workers=1: one core), against run_batch raw on one
      thread: the same resources on both sides, so this ratio holds however many cores a loaded
      machine leaves free.
   Target: >= 70 % of the raw throughput.
2. Cluster: the same study on a Dask LocalCluster of 2 worker processes (1 thread each) against
   the local run, and the overhead per batch: a study of 200 one-car batches of a 10 ms step steer
   (almost no work) on the local pool and on the cluster, wall time per batch.

Throughput is vehicle-steps per second (cars x steps / wall time).  Best of --repeats.
"""
from __future__ import annotations

import argparse
import os
import platform
import shutil
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from vehicle_sim import model, params  # noqa: E402
from vehicle_sim.sweep import execute, parse_study, procedures, run_study  # noqa: E402
from vehicle_sim.sweep.sampling import design  # noqa: E402

import yaml  # noqa: E402


def study_doc(cars: int, duration: float, start_time: float = 0.5) -> dict:
    with open(os.path.join(ROOT, 'examples', 'monte_carlo_10000.yaml')) as fh:
        doc = yaml.safe_load(fh)
    doc['base'] = os.path.join(ROOT, 'config', 'default.yaml')
    doc['samples'] = cars
    doc['tests'] = [{'name': 'step_steer', 'amplitude': 0.05, 'duration': duration,
                     'start_time': start_time}]
    return doc


def raw(study, duration: float, repeats: int, threads: int = 0,
        clock=time.perf_counter) -> tuple[float, int]:
    """Best wall time of run_batch over every car of the study, one call of duration s
    (threads: numba threads, 0 = all)."""
    import numba
    all_threads = numba.get_num_threads()
    numba.set_num_threads(threads or numba.config.NUMBA_NUM_THREADS)
    columns, names = design(study)
    base = study.base
    P, X, U = [], [], []
    for i in range(len(names)):
        flat = dict(base)
        flat.update({k: (v[i] if isinstance(v[i], str) else float(v[i]))
                     for k, v in columns.items()})
        p = params.from_flat(flat)
        P.append(model.pack(p))
        X.append(model.initial_state(p, study.speeds[0]))
        U.append(model.inputs(mode=model.MODE_ANGLE, steering_wheel_angle=0.05,
                              speed=study.speeds[0]))
    P, X0, U = np.array(P), np.array(X), np.array(U)
    h = 1e-3
    n = int(round(duration / h))
    model.run_batch(X0.copy(), U, P, h, 2)
    best = np.inf
    for _ in range(repeats):
        X = X0.copy()
        t0 = clock()
        model.run_batch(X, U, P, h, n)
        best = min(best, clock() - t0)
    numba.set_num_threads(all_threads)
    return best, n


def timed_study(study, repeats, clock=time.perf_counter, **kw) -> float:
    best = np.inf
    for _ in range(repeats):
        out = tempfile.mkdtemp(prefix='bench_sweep_')
        try:
            t0 = clock()
            run_study(study, out, progress=False, plots=False, **kw)
            best = min(best, clock() - t0)
        finally:
            shutil.rmtree(out, ignore_errors=True)
    return best


def warm_pool_study(study, workers: int) -> float:
    """The study's batches on an already started pool (its start-up excluded)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    batches, _, _ = execute.make_batches(study)
    ctx = multiprocessing.get_context('spawn')
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        list(pool.map(_warm, range(workers)))
        out = tempfile.mkdtemp(prefix='bench_sweep_')
        try:
            t0 = time.perf_counter()
            tables = list(pool.map(execute.execute_batch, [b.payload for b in batches]))
            from vehicle_sim.sweep import output
            for b, t in zip(batches, tables):
                output.write_parquet(t, os.path.join(out, b.filename))
            table = output.combine([os.path.join(out, b.filename) for b in batches], study)
            output.write_parquet(table, os.path.join(out, 'results.parquet'))
            return time.perf_counter() - t0
        finally:
            shutil.rmtree(out, ignore_errors=True)


def _warm(_):
    """Load the kernels in a worker (numba's cache) with a one-car batch."""
    doc = study_doc(1, 0.02, 0.0)
    study = parse_study(doc, os.path.join(ROOT, 'examples', 'monte_carlo_10000.yaml'))
    batches, _, _ = execute.make_batches(study)
    execute.execute_batch(batches[0].payload)
    time.sleep(0.2)
    return os.getpid()


def _set_legacy(path: str | None) -> None:
    """Run the step steer of procedures file `path` (None: the current one) here and in the
    processes spawned from now on (bench/sweep_legacy/sitecustomize.py)."""
    from vehicle_sim.sweep import procedures
    if not hasattr(_set_legacy, 'current'):
        _set_legacy.current = procedures._step_steer
    site = os.path.join(ROOT, 'bench', 'sweep_legacy')
    paths = [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p and p != site]
    if path is None:
        os.environ.pop('VEHICLE_SIM_BENCH_LEGACY', None)
        procedures._step_steer = _set_legacy.current
    else:
        os.environ['VEHICLE_SIM_BENCH_LEGACY'] = path
        paths.insert(0, site)
        import importlib.util
        spec = importlib.util.spec_from_file_location('_sweep_legacy_site',
                                                      os.path.join(site, 'sitecustomize.py'))
        legacy_site = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(legacy_site)
        legacy_site.install(path)
    os.environ['PYTHONPATH'] = os.pathsep.join(paths)


def _duration(study) -> float:
    return study.tests[0].options['duration']


def compare(study, commit: str, repeats: int, workers: int, t_raw: float, vs: float,
            cpu_only: bool = False) -> None:
    """The study with the step steer of `commit` and the current one, alternating."""
    import subprocess
    src = subprocess.run(['git', '-C', ROOT, 'show', f'{commit}:vehicle_sim/sweep/procedures.py'],
                         check=True, capture_output=True, text=True).stdout
    fd, path = tempfile.mkstemp(prefix='legacy_procedures_', suffix='.py')
    with os.fdopen(fd, 'w') as fh:
        fh.write(src)
    label = {None: 'this commit', path: commit}
    print(f'   one core, CPU seconds of this process (workers=1; less sensitive to load than '
          f'wall time), old and new alternating with run_batch raw on one thread:')
    try:
        for r in range(repeats):
            c_raw = raw(study, _duration(study), 1, threads=1, clock=time.process_time)[0]
            for which in (path, None):
                _set_legacy(which)
                c = timed_study(study, 1, workers=1, clock=time.process_time)
                print(f'   {label[which]:>12s} #{r + 1}: {c:6.2f} s CPU against {c_raw:6.2f} s '
                      f'raw ({100 * c_raw / c:5.1f} %)  load {os.getloadavg()[0]:.2f}')
    finally:
        _set_legacy(None)
    if cpu_only:
        os.unlink(path)
        return
    print(f'   old ({commit}) and new (this commit) alternating, {repeats} each, '
          f'load average {os.getloadavg()[0]:.2f}:')
    try:
        for r in range(repeats):
            for which in (path, None):
                _set_legacy(which)
                t_run = timed_study(study, 1, workers=workers)
                t_pool = warm_pool_study(study, workers)
                print(f'   {label[which]:>12s} #{r + 1}: as run {t_run:6.2f} s '
                      f'({100 * t_raw / t_run:5.1f} %), started pool {t_pool:6.2f} s '
                      f'({100 * t_raw / t_pool:5.1f} %)  load {os.getloadavg()[0]:.2f}')
    finally:
        _set_legacy(None)
        os.unlink(path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--cars', type=int, default=10000)
    ap.add_argument('--duration', type=float, default=5.0)
    ap.add_argument('--repeats', type=int, default=2)
    ap.add_argument('--no-cluster', action='store_true')
    ap.add_argument('--compare', metavar='COMMIT',
                    help='also run the step steer of this commit (its sweep/procedures.py), '
                    'alternating with the current one, --repeats times each')
    ap.add_argument('--cpu-only', action='store_true',
                    help='with --compare: only the one-core CPU-time comparison')
    args = ap.parse_args()
    print(f'vehicle_sim bench/sweep.py: {platform.python_version()}, {os.cpu_count()} cores, '
          f'load average {os.getloadavg()[0]:.2f} at start')
    src = os.path.join(ROOT, 'examples', 'monte_carlo_10000.yaml')
    study = parse_study(study_doc(args.cars, args.duration), src)
    batches, _, _ = execute.make_batches(study)
    n_batches = len(batches)
    if args.cpu_only:
        compare(study, args.compare, args.repeats, 0, 0.0, 0.0, True)
        return 0
    t_raw, n = raw(study, args.duration, args.repeats)
    vs = args.cars * n
    print(f'\n1. {args.cars} cars x {args.duration:g} s step steer at 1 kHz (complex level), '
          f'{n_batches} batches of {study.batch_size or execute.DEFAULT_BATCH["batched"]}; '
          'yaw rate sampled at '
          f'{procedures.STEP_STEER_DEFAULTS["sample_rate_hz"]:g} Hz for the KPIs')
    print(f'   run_batch raw, one call, both cores   {t_raw:7.2f} s  {vs / t_raw / 1e6:6.1f} M '
          'vehicle-steps/s  (100 %)')
    workers = os.cpu_count() or 1
    rows = [('study, local processes (as run: start-up included)',
             timed_study(study, args.repeats, workers=workers)),
            ('study, started pool of every core (batches, KPIs, writing)',
             warm_pool_study(study, workers))]
    for label, t in rows:
        print(f'   {label:<58s} {t:7.2f} s  {vs / t / 1e6:6.1f} M  ({100 * t_raw / t:5.1f} %)')
    if args.compare:
        compare(study, args.compare, args.repeats, workers, t_raw, vs, args.cpu_only)
    t_raw1, _ = raw(study, args.duration, args.repeats, threads=1)
    t_one = timed_study(study, args.repeats, workers=1)
    print(f'   one core each: run_batch raw, 1 thread {t_raw1:7.2f} s  {vs / t_raw1 / 1e6:6.1f} M'
          f'  (100 %)')
    print(f'   {"study in this process alone (workers=1)":<58s} {t_one:7.2f} s  '
          f'{vs / t_one / 1e6:6.1f} M  ({100 * t_raw1 / t_one:5.1f} %)')
    if not args.no_cluster:
        import distributed
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      host='127.0.0.1', dashboard_address=None) as cluster, \
                distributed.Client(cluster) as client:
            client.run(_warm, 0)
            t_cluster = timed_study(study, args.repeats, client=client)
            tiny = parse_study({**study_doc(200, 0.01, 0.0), 'batch_size': 1}, src)
            t_tiny_cluster = timed_study(tiny, 1, client=client)
        t_local = rows[0][1]
        t_tiny_local = timed_study(tiny, 1, workers=2)
        print(f'\n2. Dask LocalCluster, 2 worker processes x 1 thread (warm), same study')
        print(f'   cluster {t_cluster:7.2f} s  {vs / t_cluster / 1e6:6.1f} M vehicle-steps/s; '
              f'local processes (as run) {t_local:.2f} s; ratio cluster/local '
              f'{t_cluster / t_local:.2f}')
        print(f'   overhead per batch (200 one-car batches of a 10 ms step steer): cluster '
              f'{1e3 * t_tiny_cluster / 200:.1f} ms, local processes (as run) '
              f'{1e3 * t_tiny_local / 200:.1f} ms')
    print(f'\nload average {os.getloadavg()[0]:.2f} at the end')
    return 0


if __name__ == '__main__':
    sys.exit(main())
