"""numba's on-disk cache of the kernels the node runs: is it filled, and fill it.

numba compiles vehicle_sim's model kernels (model.run, model.outputs) at their first call (about
40 s of CPU), and keeps them in `vehicle_sim/model/__pycache__/*.nbi, *.nbc` beside the sources (model/kernel_cache.py: stamped by the hashes of every kernel source, and keyed by the
CPU), so a later start loads them in well under a second. The cache belongs to the install: a
colcon build fills it in the install tree (setup.py's install and develop commands run
`compile_node_kernels` on the installed package), bootstrap fills the checkout's; a wheel has no
post-install step, so after `pip install .` the one-time command `vehicle_sim_compile` does it
(else the node's first start compiles, and says so). Where the install tree is not writable (a
system-wide install run by another user), numba falls back to NUMBA_CACHE_DIR or the user's
cache directory (~/.cache/numba), filled at that user's first start.
"""
from __future__ import annotations

import sys
import time

# what a first start costs without the cache (the node's log says it; bench/first_start.py
# --pip: 42 s of the node's CPU, 138 s wall at load 13 on two cores; 22.7 s wall measured before)
COMPILE_ESTIMATE = 'about 20-45 s on an idle core, minutes under load'


def _node_kernels():
    from .. import model
    return (model.run, model.outputs)


def kernel_cached(dispatcher) -> bool | None:
    """True when this process loaded dispatcher from numba's on-disk cache or that cache holds a
    compilation of it for this CPU; None when that cannot be told (no cache, another numba's
    internals)."""
    try:
        if dispatcher.stats.cache_hits:
            return True
        index = dispatcher._cache._cache_file._load_index()
        magic = dispatcher.targetctx.codegen().magic_tuple()
    except Exception:  # noqa: BLE001 - numba internals: unknown is an answer
        return None
    return any(key[1] == magic for key in index)


def node_kernels_cached() -> bool | None:
    """Will the node's first start load its kernels (True), compile them (False), or cannot it
    be told (None)?"""
    states = [kernel_cached(k) for k in _node_kernels()]
    if None in states:
        return None
    return all(states)


def cache_dirs() -> list[str]:
    """Where numba keeps the node's kernels."""
    out = []
    for k in _node_kernels():
        try:
            out.append(k._cache.cache_path)
        except AttributeError:
            pass
    return sorted(set(out))


def compile_node_kernels() -> float:
    """Compile (or load) every kernel variant the node's start runs, by the node's own calls on
    the default car (Session.warm_up, then a few publish periods); returns the seconds taken."""
    from .. import params
    from ..session import Session
    from .share import default_params_file
    t0 = time.perf_counter()
    session = Session(params.load(str(default_params_file())))
    session.warm_up()
    session.run_steps(2 * session.decimation)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    """`vehicle_sim_compile`: fill numba's cache for the node's kernels (once after an install)."""
    from .. import cli
    from ..errors import UsageError
    args = sys.argv[1:] if argv is None else argv

    def body(_):
        if args:
            raise UsageError('vehicle_sim_compile takes no arguments (it fills numba\'s cache '
                                 'for the kernels of vehicle_sim_node, once after an install)')
        before = node_kernels_cached()
        seconds = compile_node_kernels()
        what = 'loaded (already cached)' if before else 'compiled'
        print(f'vehicle_sim_compile: node kernels {what} in {seconds:.1f} s; cache in '
              + ', '.join(cache_dirs()), flush=True)
        return 0
    return cli.run('vehicle_sim_compile', body, args)


if __name__ == '__main__':
    sys.exit(main())
