#!/usr/bin/env bash
# Create .venv (if missing) with everything vehicle_sim needs, from PyPI, at the exact versions of
# requirements.lock (regenerate it with `bash tools/update_lock.sh` after changing
# requirements.txt), install the package in editable mode so its executables are on .venv/bin,
# and fill numba's cache for every kernel variant the node, the CLIs and the tests run (so the
# node's first start does not compile, and the test workers load the batch kernels instead of
# each compiling them: tools/warm_numba_cache.py), taking what this machine compiled before for
# the same kernel sources from its kernel store (tools/numba_kernel_store.py).
# Idempotent: a second run only checks.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
stamp=.venv/.installed-$(cat requirements.txt requirements.lock setup.py | sha256sum | cut -c1-16)
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
if [ ! -e "$stamp" ]; then
  .venv/bin/python -m pip install --quiet --upgrade pip >/dev/null 2>&1 || true
  .venv/bin/python -m pip install --quiet -r requirements.txt -c requirements.lock 2>&1 | grep -v '^WARNING: Location' || true
  .venv/bin/python -m pip install --quiet --no-deps -e . 2>&1 | grep -v -E "^WARNING: Location|Warning|warn|^ *$|!!|\*\*\*|Please be careful|name as your package|with strategy" || true
  .venv/bin/python -c 'import rclpy, numba, mcap, vehicle_sim' || { echo "bootstrap: install failed" >&2; exit 1; }
  rm -f .venv/.installed-* .venv/.numba-*
  touch "$stamp"
fi
# numba stamps its cache with the kernel sources' sha256; this stamp (paths, sizes, mtimes) is
# only a cheap "something may have changed": check the cache again whenever a source was touched
# (or after a fresh clone, whose files all have new mtimes). A checkout of kernel sources this
# machine compiled before (another clone or worktree) first takes that compilation from the
# machine-wide store (tools/numba_kernel_store.py; VEHICLE_SIM_NUMBA_STORE=off for a cold build),
# so the warm-up only loads and checks.
numba_stamp=.venv/.numba-$(find vehicle_sim -name '*.py' -printf '%p %s %T@\n' | sort | sha256sum | cut -c1-16)
if [ ! -e "$numba_stamp" ]; then
  .venv/bin/python tools/numba_kernel_store.py restore
  .venv/bin/python tools/warm_numba_cache.py || { echo "bootstrap: numba cache warm-up failed" >&2; exit 1; }
  .venv/bin/python tools/numba_kernel_store.py save
  rm -f .venv/.numba-*
  touch "$numba_stamp"
fi
