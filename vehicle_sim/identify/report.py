"""report.html of an identification: self-contained (plots inlined as PNG), in engineers' units.

The parameter table with intervals, the warnings, the correlation matrix as a heat map, every
fitted record measured against simulated before (base car) and after the fit with the
residuals, and every validation record with the cross plots and the ISO 19364-style tolerance
band of the standard tests' report (standard_tests/report.py: the same band code, offsets and
gains; measured points outside it listed). No ROS.
"""
from __future__ import annotations

import html
import os

import numpy as np

from ..standard_tests import report as _report
from ..standard_tests.catalogue import Series, TestRun

TRACES = {name: (factor, label) for name, factor, label in _report.TRACES}


def _fmt(v) -> str:
    return '–' if v is None else f'{v:.6g}'


def parameter_table(result) -> str:
    rows = ['<table><tr><th>name</th><th>kind</th><th>initial</th><th>value</th><th>std</th>'
            '<th>95 % interval</th><th>identified</th></tr>']
    for n, k, i, v, s, c, ok in zip(result.names, result.kinds, result.initial, result.values,
                                    result.std, result.ci95, result.identified):
        ci = '–' if c is None else f'[{c[0]:.6g}, {c[1]:.6g}]'
        mark = _report.status_mark('ok') if ok else '<span class="status bad">no</span>'
        rows.append(f'<tr><td>{html.escape(n)}</td><td>{k}</td><td>{_fmt(i)}</td>'
                    f'<td>{_fmt(v)}</td><td>{_fmt(s)}</td><td>{ci}</td><td>{mark}</td></tr>')
    rows.append('</table>')
    return ''.join(rows)


def signal_table(per: dict, sigma: dict) -> str:
    rows = ['<table><tr><th>signal</th><th>rms (SI)</th><th>nrmse</th><th>sigma (SI)</th></tr>']
    for s, v in per.items():
        rows.append(f'<tr><td>{s}</td><td>{_fmt(v.get("rms"))}</td><td>{_fmt(v.get("nrmse"))}'
                    f'</td><td>{_fmt(sigma.get(s))}</td></tr>')
    rows.append('</table>')
    return ''.join(rows)


def correlation_map(result) -> str:
    n = len(result.names)
    if n < 2:
        return ''
    c = np.array([[np.nan if v is None else v for v in row] for row in result.correlation])
    plt, fig, axes = _report._figure(1, 1, 0.5 * n + 2.0)
    ax = axes[0, 0]
    im = ax.imshow(c, vmin=-1.0, vmax=1.0, cmap='RdBu_r')
    ax.set_xticks(range(n), result.names, rotation=45, ha='right', fontsize=7)
    ax.set_yticks(range(n), result.names, fontsize=7)
    for i in range(n):
        for j in range(n):
            if np.isfinite(c[i, j]):
                ax.text(j, i, f'{c[i, j]:+.2f}', ha='center', va='center', fontsize=7)
    fig.colorbar(im, ax=ax, label='correlation')
    return _report._png(plt, fig)


def record_plot(trace) -> str:
    """Measured, before and after per signal, and the residual after the fit."""
    signals = list(trace.measured)
    plt, fig, axes = _report._figure(len(signals), 2, 2.2)
    d = _report._decimate(len(trace.t))
    for row, s in enumerate(signals):
        factor, label = TRACES.get(s, (1.0, s))
        ax, res = axes[row, 0], axes[row, 1]
        ax.plot(trace.t[d], factor * trace.measured[s][d], 'k-', lw=0.6, label='measured')
        if s in trace.before:
            ax.plot(trace.t[d], factor * trace.before[s][d], 'C1--', lw=0.8, label='base car')
        if s in trace.after:
            ax.plot(trace.t[d], factor * trace.after[s][d], 'C0-', lw=0.8, label='fitted car')
            res.plot(trace.t[d], factor * (trace.after[s] - trace.measured[s])[d], 'C0-',
                     lw=0.5)
        ax.set_ylabel(label)
        res.set_ylabel('residual ' + label)
        for a in (ax, res):
            a.grid(True, alpha=0.3)
        if row == 0:
            ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel('t [s]')
    axes[-1, 1].set_xlabel('t [s]')
    return _report._png(plt, fig)


def _runs(trace, input_name: str) -> list[TestRun]:
    """The validation record as a measured and a simulated run for the cross plots."""
    inputs = trace.inputs
    meas = {input_name: inputs.get(input_name), **trace.measured}
    sim = {input_name: inputs.get(input_name), **trace.after}
    keep = ('steering_wheel_angle', 'steering_wheel_torque', 'yaw_rate', 'lateral_acceleration',
            'sideslip_angle')
    out = []
    for values, measured, source in ((sim, False, 'fitted car'), (meas, True, trace.source)):
        series = Series(t=trace.t, **{k: v for k, v in values.items() if k in keep
                                      and v is not None})
        out.append(TestRun('identify', source, 'left', {}, {}, series,
                           {'measured': measured}))
    return out


def html_report(result, title: str = 'vehicle_sim identification') -> str:
    parts = [f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{html.escape(title)}'
             f'</title><style>{_report.STYLE}</style></head><body><h1>{html.escape(title)}</h1>',
             '<p>Records fitted: ' + ', '.join(html.escape(t.source) for t in result.traces)
             + f'. Input: {result.input_signal} and speed, replayed as recorded. Converged: '
             f'{"yes" if result.converged else "no"} ({html.escape(result.message)}).</p>']
    if result.warnings:
        parts.append('<ul class="note">' + ''.join(f'<li>{html.escape(w)}</li>'
                                                   for w in result.warnings) + '</ul>')
    parts += ['<h2>Parameters</h2>', parameter_table(result),
              '<h2>Fitted signals</h2>', signal_table(result.signals, result.sigma),
              '<h2>Correlation</h2>', correlation_map(result)]
    for trace in result.traces:
        parts += [f'<h2>{html.escape(os.path.basename(trace.source) or trace.source)}: fitted '
                  'record</h2>', record_plot(trace)]
    band = _report.Band()
    for trace in result.validation_traces:
        parts += [f'<h2>{html.escape(os.path.basename(trace.source) or trace.source)}: '
                  'validation record (not fitted)</h2>',
                  signal_table(result.validation.get(trace.source, {}), result.sigma),
                  record_plot(trace)]
        plot, notes = _report.cross_plots(_runs(trace, result.input_signal), band)
        parts.append(plot)
        if notes:
            parts.append('<ul class="note">' + ''.join(f'<li>{html.escape(n)}</li>'
                                                       for n in notes) + '</ul>')
    parts.append('</body></html>')
    return '\n'.join(p for p in parts if p)
