"""vehicle_sim_identify: fit a car's parameters to recorded bags, with confidence, and validate.

    vehicle_sim_identify BAG [BAG ...] --params BASE.yaml --fit NAME [NAME ...] -o DIR
                         [--map SIGNAL=TOPIC[:FIELD.PATH] ...] [--outputs SIGNAL ...]
                         [--validate BAG ...] [--noise SIGNAL=SIGMA ...] [--input angle|torque]
                         [--settle S] [--json] [--no-progress]

Writes DIR/identified.yaml (BASE.yaml with the fitted values), DIR/fit.json and
DIR/report.html (docs/identification.md). `--json` prints fit.json on stdout. Errors (an
unknown or non-numeric parameter, a missing signal, no convergence, ...): one line, exit 2,
nothing written into DIR.
"""
from __future__ import annotations

import argparse
import sys
from typing import Optional, Sequence

from ..cli import ArgumentParser, run
from ..errors import UsageError
from ..standard_tests.evaluate import parse_map
from . import output
from .identification import DEFAULT_OUTPUTS, FITTABLE, NotConverged, identify
from .report import html_report

PROG = 'vehicle_sim_identify'


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog=PROG, description='Identify a car from its measurements: fit '
                       'parameters to recorded bags or CSV files (weighted least squares), '
                       'with standard errors, 95 % intervals and identifiability warnings.')
    p.add_argument('records', nargs='+', metavar='BAG', help='bags or CSV files to fit')
    p.add_argument('--params', required=True, metavar='BASE.yaml',
                   help='the base car (a params file); the fit starts from its values')
    p.add_argument('--fit', nargs='+', required=True, metavar='NAME',
                   help='parameters to fit: schema names (vehicle.yaw_inertia, ...), '
                        'offset.SIGNAL, delay.SIGNAL')
    p.add_argument('-o', '--output', required=True, metavar='DIR',
                   help='writes DIR/identified.yaml, DIR/fit.json, DIR/report.html')
    p.add_argument('--map', action='append', default=[], metavar='SIGNAL=TOPIC[:FIELD.PATH]',
                   help='where a signal is in the records (as vehicle_sim_test evaluate)')
    p.add_argument('--outputs', nargs='+', metavar='SIGNAL', choices=FITTABLE,
                   help=f'signals fitted (default: those of {", ".join(DEFAULT_OUTPUTS)} '
                        'present in every record)')
    p.add_argument('--validate', nargs='+', default=[], metavar='BAG',
                   help='held-out records, simulated with the fitted car, never fitted')
    p.add_argument('--noise', action='append', default=[], metavar='SIGNAL=SIGMA',
                   help="a signal's noise (SI; default: estimated from the residuals)")
    p.add_argument('--input', choices=('angle', 'torque'),
                   help='steering input replayed: the measured angle (default where recorded) '
                        'or torque (the steering system then runs in torque mode)')
    p.add_argument('--settle', type=float, default=0.0, metavar='S',
                   help='hold the first inputs S seconds before each record (one that starts '
                        'in a steady state); default 0: straight running')
    p.add_argument('--json', action='store_true', help='print fit.json on stdout')
    p.add_argument('--no-progress', action='store_true', help='no progress bar on stderr')
    return p


def _noise(items: Sequence[str]) -> dict:
    out = {}
    for item in items:
        name, sep, value = item.partition('=')
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ''
        if not sep:
            raise UsageError(f'--noise {item!r}: expected SIGNAL=SIGMA (SI units)')
    return out


def _body(args) -> int:
    result = identify(args.records, args.params, args.fit, mapping=parse_map(args.map),
                      outputs=args.outputs, validate=args.validate, noise=_noise(args.noise),
                      settle=args.settle, input=args.input, progress=not args.no_progress)
    if not result.converged:
        raise NotConverged(f'the fit did not converge: {result.message}')
    files = {'identified.yaml': output.identified_yaml(args.params, result),
             'fit.json': output.fit_json(result), 'report.html': html_report(result)}
    output.write_files(args.output, files)
    if args.json:
        sys.stdout.write(files['fit.json'])
    else:
        for n, v, s, ok in zip(result.names, result.values, result.std, result.identified):
            shown = f'{v:.6g}' + (f' +- {s:.3g}' if s is not None else '')
            print(f'{n}: {shown}{"" if ok else "  (not identified)"}')
        for w in result.warnings:
            print(f'warning: {w}')
        print(f'wrote {args.output}/identified.yaml, fit.json, report.html')
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    return run(PROG, _body, argv, parser=_parser())


if __name__ == '__main__':
    sys.exit(main())
