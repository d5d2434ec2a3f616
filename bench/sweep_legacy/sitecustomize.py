"""bench/sweep.py --compare: the step steer of an older commit, in every process of a study.

bench/sweep.py puts this directory on PYTHONPATH (so spawned worker processes run it at start)
and VEHICLE_SIM_BENCH_LEGACY at a copy of that commit's vehicle_sim/sweep/procedures.py; its
_step_steer then replaces the current one (the rest of the package is the current code, and
run_batch is unchanged bit for bit, so the comparison is the step-steer path alone)."""
import os


def install(path: str) -> None:
    import types

    from vehicle_sim.sweep import procedures
    legacy = types.ModuleType('vehicle_sim.sweep._legacy_procedures')
    legacy.__package__ = 'vehicle_sim.sweep'
    with open(path) as fh:
        exec(compile(fh.read(), path, 'exec'), legacy.__dict__)
    procedures._step_steer = legacy._step_steer


if os.environ.get('VEHICLE_SIM_BENCH_LEGACY'):
    install(os.environ['VEHICLE_SIM_BENCH_LEGACY'])
