"""A machine-wide store of the model's compiled kernels, keyed by the content of their sources, so
that a second checkout (a fresh clone, a git worktree, a CI job with ~/.cache kept) of the same
kernel sources loads them instead of compiling them again (minutes on a 2-core machine).

numba's in-tree cache (vehicle_sim/model/__pycache__/*.nbi, *.nbc) is stamped by the sha256 of
every kernel source (vehicle_sim/model/kernel_cache.py), not by paths or mtimes, and its index
holds the numba version and each variant's CPU: a copy into another checkout whose sources are
the same bytes is loaded as it is, and anything that does not match (another CPU, an edited
source) is compiled and added by numba as usual. The store only finds the right files.

    python tools/numba_kernel_store.py restore   # store -> this checkout, if it has a set
    python tools/numba_kernel_store.py save      # this checkout -> store, if it has none

Run by tools/bootstrap.sh around tools/warm_numba_cache.py. The store is
$VEHICLE_SIM_NUMBA_STORE, default ${XDG_CACHE_HOME:-~/.cache}/vehicle_sim/numba;
VEHICLE_SIM_NUMBA_STORE=off disables it (a truly cold build, as on a fresh machine).
A set is written whole into a temporary directory and renamed into place, and restored whole
after removing the checkout's own files: an index and data files of two different compilations
(whose variant numbering may differ) are never mixed.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import platform
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / 'vehicle_sim' / 'model' / '__pycache__'


def _kernel_cache_module():
    # the file alone, not the package: importing vehicle_sim.model would define every kernel
    path = ROOT / 'vehicle_sim' / 'model' / 'kernel_cache.py'
    spec = importlib.util.spec_from_file_location('_vehicle_sim_kernel_cache', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def key() -> str:
    """sha256 of numba's and Python's versions, the machine and every kernel source's bytes."""
    import numba
    h = hashlib.sha256()
    h.update(f'numba {numba.__version__} python {sys.version} {platform.machine()}\n'.encode())
    for path in _kernel_cache_module().kernel_sources():
        h.update(os.path.relpath(path, ROOT).encode() + b'\n')
        h.update(Path(path).read_bytes())
    return h.hexdigest()[:32]


def store_dir() -> Path | None:
    where = os.environ.get('VEHICLE_SIM_NUMBA_STORE', '')
    if where.lower() in ('off', '0', 'no', 'false'):
        return None
    if not where:
        where = os.path.join(os.environ.get('XDG_CACHE_HOME') or os.path.expanduser('~/.cache'),
                             'vehicle_sim', 'numba')
    return Path(where)


def _kernel_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob('*') if p.suffix in ('.nbi', '.nbc'))


def restore(store: Path) -> str:
    src = store / key()
    files = _kernel_files(src) if src.is_dir() else []
    if not files:
        return f'numba kernel store: nothing stored for these sources ({src})'
    CACHE.mkdir(exist_ok=True)
    for old in _kernel_files(CACHE):
        old.unlink()
    for f in files:
        shutil.copy2(f, CACHE / f.name)
    return f'numba kernel store: {len(files)} files restored from {src}'


def save(store: Path) -> str:
    dst = store / key()
    files = _kernel_files(CACHE)
    if dst.is_dir() or not files:
        return f'numba kernel store: kept {dst}' if files else 'numba kernel store: nothing to save'
    store.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix='.incoming-', dir=store))
    for f in files:
        shutil.copy2(f, tmp / f.name)
    try:
        tmp.rename(dst)
    except OSError:                      # another checkout stored the same sources meanwhile
        shutil.rmtree(tmp, ignore_errors=True)
        return f'numba kernel store: kept {dst}'
    return f'numba kernel store: {len(files)} files saved to {dst}'


def main(argv: list[str]) -> int:
    if len(argv) != 1 or argv[0] not in ('restore', 'save'):
        print('usage: numba_kernel_store.py restore|save', file=sys.stderr)
        return 2
    store = store_dir()
    if store is None:
        print('numba kernel store: off (VEHICLE_SIM_NUMBA_STORE)')
        return 0
    try:
        print(restore(store) if argv[0] == 'restore' else save(store), flush=True)
    except OSError as exc:               # a store that cannot be used only costs the compilation
        print(f'numba kernel store: {argv[0]} skipped: {exc}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
