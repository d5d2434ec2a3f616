"""Running a study: rows into batches, batches on local processes or a Dask cluster, resume.

Rows.  For each test in `tests:` order, each car (sampling.design order) and each speed: one row
(a standard test without a speed option: one row per car).  Consecutive rows of one test make a
batch of `batch_size` rows (default 512 for step_steer, whose rows run together in
model.run_batch, 32 for tests that run one car at a time).

Where.  Locally (default) the batches run on `workers` processes (default: every core), this one
and workers - 1 spawned, each running numba single-threaded, so the cores are shared by processes
rather than threads and the Python part of each batch (KPI extraction) runs in parallel too.  With `scheduler='tcp://host:port'`
or `client=` (a dask.distributed Client) they go to that cluster's workers, which need
vehicle_sim installed; run workers with one thread each (`dask worker ADDRESS --nthreads 1
--nworkers N`), as each batch runs numba on one thread.  The table does not depend on where a
batch ran: `procedures.run_rows` is a pure function of the batch, and results are put together in
batch order.

Resume.  Every finished batch is written to DIR/batches/ at once (atomically: a temporary file
renamed), named by a hash of everything it depends on (the batch's rows and parameters, the test
and its options, and the vehicle_sim source code).  A study started again with the same DIR
skips the batches already there; a changed study or code simply does not find them.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import sys
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from ..installation.kernels import kernel_cached
from ..progress import Progress
from . import procedures
from .sampling import design
from .spec import Study, StudyError

DEFAULT_BATCH = {'batched': 512, 'single': 32}
BATCH_DIR = 'batches'
RESULTS = 'results.parquet'


@dataclass
class Batch:
    index: int
    key: str
    payload: dict
    rows: int

    @property
    def filename(self) -> str:
        return f'batch_{self.index:06d}_{self.key[:16]}.parquet'


def _code_fingerprint() -> str:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    digest = hashlib.sha256()
    for folder, dirs, files in sorted(os.walk(root)):
        dirs.sort()
        if '__pycache__' in folder:
            continue
        for f in sorted(files):
            if f.endswith('.py'):
                with open(os.path.join(folder, f), 'rb') as fh:
                    digest.update(f.encode() + b'\0' + fh.read())
    return digest.hexdigest()


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, float):
        return value.hex()            # exact: the key changes with any bit of a value
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def make_batches(study: Study) -> tuple[list[Batch], dict, list[str]]:
    """(batches, columns, car names): every batch of the study, in table order."""
    columns, names = design(study)
    n_cars = len(names)
    code = _code_fingerprint()
    batches: list[Batch] = []
    speeds = np.array(study.speeds)
    for test in study.tests:
        if procedures.runs_per_speed(test.name):
            car = np.repeat(np.arange(n_cars), len(speeds))
            speed = np.tile(speeds, n_cars)
        else:
            car, speed = np.arange(n_cars), np.full(n_cars, math.nan)
        kind = 'batched' if procedures.is_batchable(test.name) else 'single'
        size = study.batch_size or DEFAULT_BATCH[kind]
        for start in range(0, len(car), size):
            c, v = car[start:start + size], speed[start:start + size]
            payload = {'test': test.name, 'label': test.label, 'options': dict(test.options),
                       'base': dict(study.base), 'car': c.tolist(), 'speed': v.tolist(),
                       'columns': {k: col[c] for k, col in columns.items()},
                       'names': [names[i] for i in c]}
            key = hashlib.sha256(json.dumps(
                [code, _jsonable({k: payload[k] for k in ('test', 'options', 'base', 'car',
                                                          'speed', 'columns')})]
            ).encode()).hexdigest()
            batches.append(Batch(len(batches), key, payload, len(c)))
    return batches, columns, names


def compile_notice(study: Study, stream=None) -> Optional[str]:
    """One line, printed once before the batches, when a batched test's kernel is not in numba's
    cache: its first compilation takes minutes (~3 on a 2-core machine) and would otherwise look
    like a hang. tools/bootstrap.sh fills the cache (tools/warm_numba_cache.py)."""
    if not any(procedures.is_batchable(t.name) for t in study.tests):
        return None
    from ..model import batch
    if kernel_cached(batch.run_batch_outputs) is not False:
        return None
    line = ('vehicle_sim_sweep: compiling the batch kernel (model.run_batch_outputs) on first use '
            'after an install or a model change: a few minutes, cached afterwards '
            '(tools/bootstrap.sh does it ahead)')
    print(line, file=stream or sys.stderr, flush=True)
    return line


def execute_batch(payload: dict):
    """Worker entry: one batch -> its result table (pyarrow), rows in the batch's order.

    numba runs on one thread here: a batch calls run_batch every few steps, and a thread team
    that synchronises at every call is slower than one thread per worker process (much slower on
    a loaded machine)."""
    import numba
    from .output import batch_table
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return batch_table(payload, procedures.run_rows(payload))
    finally:
        numba.set_num_threads(threads)


def _in_flight(workers: int) -> int:
    """Batches submitted ahead of the finished ones: enough to keep every worker busy, few
    enough that payloads and results never pile up in memory (a million-run study included)."""
    return max(8, 4 * workers)


def _local_results(todo: list[Batch], workers: int):
    """(batch, table) as they finish, on `workers` processes: this one and workers - 1 spawned.

    This process starts on the first batch at once (its numba kernels load while the pool's
    interpreters start); each pool process has at most one batch running and one queued, so at
    the end no batch waits behind another while a process is idle."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    queue = iter(todo)
    if workers <= 1:
        for one in queue:
            yield one, execute_batch(one.payload)
        return
    ctx = multiprocessing.get_context('spawn')     # numba's thread pools are not fork-safe
    with ProcessPoolExecutor(max_workers=workers - 1, mp_context=ctx) as pool:
        pending: dict = {}
        while True:
            while len(pending) < 2 * (workers - 1):
                b = next(queue, None)
                if b is None:
                    break
                pending[pool.submit(execute_batch, b.payload)] = b
            for future in sorted((f for f in pending if f.done()),
                                 key=lambda f: pending[f].index):
                yield pending.pop(future), future.result()
            b = next(queue, None)
            if b is not None:
                yield b, execute_batch(b.payload)         # this process's share
            elif pending:
                wait(pending, return_when=FIRST_COMPLETED)
            else:
                return


def _dask_results(todo: list[Batch], client):
    from distributed import as_completed
    queue = iter(todo)
    workers = max(1, sum(client.nthreads().values()))

    def submit(b):
        return client.submit(execute_batch, b.payload, key=f'vehicle_sim-batch-{b.key}',
                             pure=False)
    pending = {}
    for b in itertools.islice(queue, _in_flight(workers)):
        pending[submit(b)] = b
    flow = as_completed(list(pending))
    for future in flow:
        batch = pending.pop(future)
        nxt = next(queue, None)
        if nxt is not None:
            f = submit(nxt)
            pending[f] = nxt
            flow.add(f)
        table = future.result()
        future.release()
        yield batch, table


def _dask_client(scheduler: str):
    try:
        from distributed import Client
    except ImportError:
        raise StudyError('vehicle_sim_sweep: --scheduler needs dask.distributed: pip install '
                         '"dask[distributed]"') \
            from None
    try:
        return Client(scheduler, timeout='10s')
    except (OSError, TimeoutError) as exc:
        raise StudyError(f'vehicle_sim_sweep: --scheduler {scheduler}: cannot connect: {exc}') \
            from None


def run_study(study: Study, out_dir: str, scheduler: Optional[str] = None, client: Any = None,
              workers: Optional[int] = None, progress: bool = True, plots: bool = True):
    """Run (or resume) a study into out_dir; returns the results table (pyarrow.Table).

    out_dir/results.parquet: one row per car, speed and test; out_dir/batches/: the finished
    batches (kept, so an interrupted study resumes); plots and index.html (plots=True).
    workers: local processes, this one included (default: every core); 1 runs every batch in
    this process.
    """
    from . import output
    os.makedirs(os.path.join(out_dir, BATCH_DIR), exist_ok=True)
    batches, columns, names = make_batches(study)
    batch_dir = os.path.join(out_dir, BATCH_DIR)
    present = set(os.listdir(batch_dir))
    todo = [b for b in batches if b.filename not in present]
    done, rows = len(batches) - len(todo), sum(b.rows for b in batches)
    done_rows = sum(b.rows for b in batches if b.filename in present)
    if done and progress:
        print(f'resuming: {done} of {len(batches)} batches already in the output directory',
              file=sys.stderr, flush=True)
    bar = Progress(len(batches), enabled=progress, start=done)
    if todo:
        if progress and client is None and scheduler is None:
            compile_notice(study)
        own_client = None
        if client is None and scheduler is not None:
            client = own_client = _dask_client(scheduler)
        try:
            if client is not None:
                results = _dask_results(todo, client)
            else:
                n = (os.cpu_count() or 1) if workers is None else workers
                results = _local_results(todo, max(1, min(n, len(todo))))
            for batch, table in results:
                output.write_parquet(table, os.path.join(batch_dir, batch.filename))
                done, done_rows = done + 1, done_rows + batch.rows
                bar(done, f'{done}/{len(batches)} batches, {done_rows}/{rows} runs')
        finally:
            bar.finish()
            if own_client is not None:
                own_client.close()
    table = output.combine([os.path.join(batch_dir, b.filename) for b in batches], study)
    output.write_parquet(table, os.path.join(out_dir, RESULTS))
    if plots:
        output.report(study, table, out_dir)
    return table
