"""Fill numba's on-disk cache for the kernels the node runs, so that the first start of
`vehicle_sim_node` after an install loads them instead of compiling them (~9 s -> < 2 s).

Run by tools/bootstrap.sh (so by CI and ./run.sh) after the editable install:
    .venv/bin/python tools/warm_numba_cache.py

numba keys its cache (vehicle_sim/model/__pycache__/*.nbi, *.nbc) to the CPU and to a hash of
the sources the kernels compile (vehicle_sim/model/kernel_cache.py): an edit of any of them
invalidates it and bootstrap fills it again (its stamp covers the sources' mtimes). Kernels
only tests and batch studies use (run_batch) compile on first use.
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
