"""Fill numba's on-disk cache for the kernels the node and vehicle_sim_sweep run, so that the
first start of `vehicle_sim_node` after an install loads them instead of compiling them
(~9 s -> < 2 s), and the first step_steer study does not compile its batch kernel in silence
(minutes on a 2-core machine; vehicle_sim_sweep says so when its cache is empty).

Run by tools/bootstrap.sh (so by CI and ./run.sh) after the editable install:
    .venv/bin/python tools/warm_numba_cache.py

numba keys its cache (vehicle_sim/model/__pycache__/*.nbi, *.nbc) to the CPU and to a hash of
the sources the kernels compile (vehicle_sim/model/kernel_cache.py): an edit of any of them
invalidates it and bootstrap fills it again (its stamp covers the sources' mtimes). Kernels
only tests use (run_batch) compile on first use.
"""
from __future__ import annotations

import time
from pathlib import Path

t0 = time.perf_counter()
from vehicle_sim import params  # noqa: E402
from vehicle_sim.session import Session  # noqa: E402

# the node's path: Session.warm_up() (model.run, model.outputs), then a few publish periods
session = Session(params.load(str(Path(__file__).resolve().parents[1] / 'config' / 'default.yaml')))
session.warm_up()
session.run_steps(2 * session.decimation)
print(f'numba cache filled for the node kernels in {time.perf_counter() - t0:.1f} s')

# the CLIs' batch kernel: vehicle_sim_sweep's step_steer runs its rows in
# model.run_batch_outputs (parallel), whose first compilation takes minutes; one tiny batch
# compiles and caches it (and characteristics' closed forms and simulated step too)
t1 = time.perf_counter()
from vehicle_sim.sweep import procedures  # noqa: E402

base = params.flat_from_yaml_text(
    (Path(__file__).resolve().parents[1] / 'config' / 'default.yaml').read_text())
for test in ('step_steer', 'characteristics'):
    procedures.run_rows({'test': test, 'options': {'duration': 0.05} if test == 'step_steer'
                         else {}, 'base': base, 'car': [0], 'speed': [20.0], 'columns': {}})
print(f'numba cache filled for vehicle_sim_sweep\'s batch kernel in '
      f'{time.perf_counter() - t1:.1f} s')
