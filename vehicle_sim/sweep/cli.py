"""vehicle_sim_sweep: run a parameter study (sweep, design of experiments, Monte Carlo).

    vehicle_sim_sweep STUDY.yaml -o DIR [--scheduler ADDRESS] [--workers N]

Writes DIR/results.parquet (one row per car, speed and test), DIR/index.html with the summary
plots, and DIR/batches/ (finished batches: run the same command again to resume an interrupted
study).  Without --scheduler the batches run on N local processes (default: every core); with
--scheduler tcp://host:port on that Dask distributed cluster.  See docs/sweep.md.

Exit codes (vehicle_sim.cli): 0 ok, 2 bad arguments, a bad study file or an output directory that
cannot be written (one line on stderr), 1 the study cannot run (pyarrow missing).
"""
from __future__ import annotations

import argparse
import sys

from ..cli import ArgumentParser, run
from ..errors import NoResult, UsageError

PROG = 'vehicle_sim_sweep'


def build_parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(
        prog=PROG,
        description='Run a vehicle_sim parameter study: grids, lists, Latin hypercube and random '
                    'designs over params-file parameters, tests at several speeds, KPIs into '
                    'DIR/results.parquet with plots and an HTML index; local processes or a Dask '
                    'cluster; resumes from finished batches.')
    ap.add_argument('study', metavar='STUDY.yaml', help='the study file (docs/sweep.md)')
    ap.add_argument('-o', '--output', metavar='DIR', required=True,
                    help='output directory (created; an existing one is resumed)')
    ap.add_argument('--scheduler', metavar='ADDRESS',
                    help='Dask scheduler address, e.g. tcp://host:8786 (default: local processes)')
    ap.add_argument('--workers', metavar='N', type=int,
                    help='local worker processes (default: every core); not with --scheduler')
    ap.add_argument('--no-plots', action='store_true', help='write the table only')
    ap.add_argument('--quiet', action='store_true', help='no progress bar')
    return ap


def _main(args: argparse.Namespace) -> int:
    if args.workers is not None and args.workers < 1:
        raise UsageError(f'--workers must be >= 1, got {args.workers}')
    if args.workers is not None and args.scheduler:
        raise UsageError('--workers is for local runs; the cluster has its own workers')
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise NoResult('needs pyarrow for the Parquet table: pip install pyarrow') from None
    from .execute import run_study
    from .study import load_study
    study = load_study(args.study)
    table = run_study(study, args.output, scheduler=args.scheduler, workers=args.workers,
                      progress=not args.quiet, plots=not args.no_plots)
    statuses: dict[str, int] = {}
    for s in table.column('status').to_pylist():
        statuses[s] = statuses.get(s, 0) + 1
    summary = ', '.join(f'{k} {v}' for k, v in sorted(statuses.items()))
    print(f'{args.output}/results.parquet: {table.num_rows} rows ({summary})')
    return 0


def _interrupted(args) -> str:
    if args is None:
        return 'interrupted'
    return f'interrupted; the finished batches are kept in {args.output}/batches: run the same ' \
        'command again to resume'


def main(argv: list[str] | None = None) -> int:
    return run(PROG, _main, argv, parser=build_parser(), interrupted=_interrupted)


if __name__ == '__main__':
    sys.exit(main())
