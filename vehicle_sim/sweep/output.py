"""A study's output: the Parquet table, the summary plots and the HTML index.

Table columns (docs/sweep.md): `car` (index into the car table), `name` (explicit cars only), each
varied and derived parameter by its dotted name, `speed` (m/s), `test` (the test's name, with its
options where the study gives any), `status`, `message`, then the test's own columns (a standard
test's `direction` and run values) and every KPI by its key, SI units; undefined values are null.
Every column's SI unit is in the Parquet schema: field metadata b'unit' per column, and the
schema's metadata b'vehicle_sim.units' holds them all as one JSON object (column -> unit; '-'
dimensionless, '' for names, flags and text).
"""
from __future__ import annotations

import html
import math
import os
from typing import Any

import numpy as np

from .spec import Study

MAIN_KPIS = {
    'characteristics': ('yaw_gain', 'lateral_acceleration_gain', 'sideslip_gain',
                        'natural_frequency', 'damping_ratio', 'response_time_63',
                        'steering_torque_gain', 'self_steering_gradient'),
    'step_steer': ('response_time_63', 'response_time_90', 'peak_time', 'overshoot', 'yaw_gain',
                   'steering_torque_gain'),
}
KPI_LABELS = {  # key -> axis label (unit)
    'yaw_gain': 'yaw gain [1/s]', 'lateral_acceleration_gain': 'ay gain [m/s²/rad]',
    'sideslip_gain': 'sideslip gain [-]', 'natural_frequency': 'natural yaw frequency [Hz]',
    'damping_ratio': 'yaw damping D [-]', 'response_time_63': 'TA 63 % [s]',
    'response_time_90': 'T 90 % [s]', 'peak_time': 'peak time [s]', 'overshoot': 'overshoot [-]',
    'steering_torque_gain': 'MH/δH [N m/rad]', 'self_steering_gradient': 'EG [rad/(m/s²)]',
}
# SI units of the characteristics and step_steer columns (the standard tests' KPIs: report.units)
SWEEP_UNITS = {
    'steering_stiffness': 'N m/rad', 'cornering_stiffness_front_eff': 'N/rad',
    'cornering_stiffness_rear_eff': 'N/rad', 'stability_factor': 's^2/m^2',
    'self_steering_gradient': 'rad/(m/s^2)', 'steering_wheel_angle_gradient': 'rad/(m/s^2)',
    'characteristic_speed': 'm/s', 'critical_speed': 'm/s', 'stable': '',
    'yaw_gain': '1/s', 'lateral_acceleration_gain': '(m/s^2)/rad', 'sideslip_gain': '-',
    'sideslip_gradient': 'rad/(m/s^2)', 'natural_frequency': 'Hz',
    'natural_angular_frequency': 'rad/s', 'damping_ratio': '-',
    'steering_torque_gradient': 'N m/(m/s^2)', 'steering_torque_gain': 'N m/rad',
    'response_time_63': 's', 'response_time_90': 's', 'peak_time': 's', 'overshoot': '-',
    'yaw_rate_steady': 'rad/s', 'sideslip_angle_steady': 'rad',
    'lateral_acceleration_steady': 'm/s^2', 'steering_wheel_torque_steady': 'N m',
    'car': '', 'name': '', 'speed': 'm/s', 'run_speed': 'm/s', 'test': '', 'status': '',
    'message': '', 'direction': '',
}


def unit(column: str) -> str:
    """The SI unit of a results column: a parameter's own (params.SPECS), a sweep KPI's, or a
    standard test's KPI or run value (report.units)."""
    from ..params import SPECS
    if column in SWEEP_UNITS:
        return SWEEP_UNITS[column]
    if column in SPECS:
        return SPECS[column].unit
    from ..standard_tests.report import units
    return units(column)[0]


def with_units(table):
    """The table with each column's unit in its field metadata and all of them as JSON in the
    schema metadata (Parquet keeps both)."""
    import json

    import pyarrow as pa
    fields = [f.with_metadata({b'unit': unit(f.name).encode()}) for f in table.schema]
    meta = {b'vehicle_sim.units': json.dumps({f.name: unit(f.name) for f in table.schema})
            .encode()}
    return table.cast(pa.schema(fields, metadata=meta))


def label(column: str) -> str:
    """An axis label with the unit: 'vehicle.mass [kg]', 'yaw gain [1/s]'."""
    if column in KPI_LABELS:
        return KPI_LABELS[column]
    u = unit(column)
    return f'{column} [{u}]' if u else column


MAX_OVERLAY_CARS = 12
MAX_POINTS = 20000
MAX_PANELS = 6           # varied parameters in a plot's columns


def batch_table(payload: dict, result: dict):
    """The pyarrow table of one batch's results (rows in the batch's order)."""
    import pyarrow as pa
    rows = np.asarray(result['row'], dtype=np.int64)
    car = np.asarray(payload['car'], dtype=np.int64)[rows]
    cols: dict[str, Any] = {'car': pa.array(car)}
    if any(payload['names']):
        cols['name'] = pa.array([payload['names'][i] for i in rows], pa.string())
    for name, values in payload['columns'].items():
        values = np.asarray(values)[rows]
        cols[name] = pa.array(values.tolist(), pa.string()) if values.dtype == object \
            else pa.array(values.astype(float))
    speed = np.asarray(payload['speed'], dtype=float)[rows]
    cols['speed'] = pa.array(speed, mask=np.isnan(speed))
    cols['test'] = pa.array([payload['label']] * len(rows), pa.string())
    cols['status'] = pa.array(result['status'], pa.string())
    cols['message'] = pa.array([m or '' for m in result['message']], pa.string())
    for key, values in result.items():
        if key in ('row', 'status', 'message'):
            continue
        if all(v is None or isinstance(v, bool) for v in values) and \
                any(isinstance(v, bool) for v in values):
            cols[key] = pa.array(values, pa.bool_())
        elif all(v is None or isinstance(v, str) for v in values) and \
                any(isinstance(v, str) for v in values):
            cols[key] = pa.array(values, pa.string())
        else:
            cols[key] = pa.array([None if v is None else float(v) for v in values], pa.float64())
    return pa.table(cols)


def write_parquet(table, path: str) -> None:
    """Write atomically: a reader (or a resumed study) never sees half a file."""
    import pyarrow.parquet as pq
    tmp = f'{path}.{os.getpid()}.tmp'
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def combine(files: list[str], study: Study):
    """The batches' tables, in order, with one schema (columns missing from a batch are null)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    tables = [pq.read_table(f) for f in files]
    order: list[str] = []
    types: dict[str, Any] = {}
    for t in tables:
        for f in t.schema:
            if f.name not in order:
                order.append(f.name)
            if f.name not in types or pa.types.is_null(types[f.name]):
                types[f.name] = f.type
    fixed = ['car', 'name', *study.varied, 'speed', 'test', 'status', 'message']
    order = [c for c in fixed if c in order] + [c for c in order if c not in fixed]
    out = []
    for t in tables:
        arrays = [t.column(c).cast(types[c]) if c in t.column_names
                  else pa.nulls(len(t), types[c]) for c in order]
        out.append(pa.table(arrays, names=order))
    return with_units(pa.concat_tables(out))


# ----------------------------------------------------------------------------------------------
# plots and index
# ----------------------------------------------------------------------------------------------

def _kpis(test_rows: dict[str, np.ndarray], test_name: str) -> list[str]:
    numeric = [k for k, v in test_rows.items() if v.dtype.kind == 'f' and
               np.isfinite(v).any() and k not in ('speed', 'car', 'run_speed')
               and '.' not in k]
    main = [k for k in MAIN_KPIS.get(test_name, ()) if k in numeric]
    return main or numeric[:6]


def _columns(table) -> dict[str, np.ndarray]:
    out = {}
    for name in table.column_names:
        col = table.column(name)
        import pyarrow as pa
        if pa.types.is_floating(col.type) or pa.types.is_integer(col.type):
            out[name] = np.asarray(col.to_numpy(zero_copy_only=False), dtype=float)
        elif pa.types.is_boolean(col.type):
            out[name] = np.array([np.nan if v is None else float(v) for v in col.to_pylist()])
        else:
            out[name] = np.array(col.to_pylist(), dtype=object)
    return out


def _slug(text: str) -> str:
    return ''.join(c if c.isalnum() else '_' for c in text).strip('_')


def report(study: Study, table, out_dir: str) -> list[str]:
    """Write the summary plots and index.html; returns the plot file names."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    cols = _columns(table)
    # the scatter plots are over the designed parameters (vary: and derived:); explicit cars
    # change one thing each and are drawn as the chapter does, one line per car
    designed = [e.name for e in study.entries] + [n for n, _ in study.derived]
    varied = [v for v in designed if cols[v].dtype.kind == 'f'][:MAX_PANELS]
    speeds_kmh = [v * 3.6 for v in study.speeds]
    n_cars = study.n_cars
    images: list[tuple[str, str]] = []
    for test in dict.fromkeys(cols['test'].tolist()):
        sel = cols['test'] == test
        rows = {k: v[sel] for k, v in cols.items()}
        kpis = _kpis(rows, test.split('(')[0])[:MAX_PANELS]
        if not kpis:
            continue
        color = rows['speed'] * 3.6
        thin = np.arange(len(color))
        if len(thin) > MAX_POINTS:
            thin = np.random.default_rng(0).choice(len(thin), MAX_POINTS, replace=False)
        # KPI over each varied parameter
        if varied:
            fig, axes = _figure(plt, len(kpis), len(varied),
                                (2.8 * len(varied) + 1.0, 2.2 * len(kpis) + 0.6))
            for r, k in enumerate(kpis):
                for c, v in enumerate(varied):
                    ax = axes[r, c]
                    if len(speeds_kmh) > 1:
                        sc = ax.scatter(rows[v][thin], rows[k][thin], c=color[thin], s=6,
                                        cmap='viridis', alpha=0.7, vmin=min(speeds_kmh),
                                        vmax=max(speeds_kmh))
                    else:
                        ax.scatter(rows[v][thin], rows[k][thin], s=6, alpha=0.7)
                    if c == 0:
                        ax.set_ylabel(label(k), fontsize=8)
                    if r == len(kpis) - 1:
                        ax.set_xlabel(label(v), fontsize=8)
                    _ticks(ax, 7)
                    ax.grid(True, alpha=0.3)
            if len(speeds_kmh) > 1:
                fig.colorbar(sc, ax=axes, label='speed [km/h]', shrink=0.6, pad=0.02)
            fig.suptitle(f'{test}: KPIs over each varied parameter ({n_cars} cars, '
                         + (f'{speeds_kmh[0]:g} km/h)' if len(speeds_kmh) == 1 else
                            'colour = speed)'), fontsize=10)
            images.append(_save(fig, out_dir, f'kpis_{_slug(test)}.png',
                                f'{test}: each KPI over each varied parameter, colour = speed'))
        # pairwise scatter of the varied parameters and the first KPIs, at the first speed
        names = varied[:4] + kpis[:2]
        if len(names) >= 2:
            first = rows['speed'] == rows['speed'][0] if np.isfinite(rows['speed'][0]) \
                else np.ones(len(color), bool)
            pts = np.nonzero(first)[0][:MAX_POINTS]
            fig, axes = _figure(plt, len(names), len(names), (1.9 * len(names) + 0.5,) * 2)
            for r, a in enumerate(names):
                for c, b in enumerate(names):
                    ax = axes[r, c]
                    if r == c:
                        x = rows[a][pts]
                        ax.hist(x[np.isfinite(x)], bins=30, color='0.5')
                    else:
                        ax.scatter(rows[b][pts], rows[a][pts], s=3, alpha=0.5)
                    _ticks(ax, 6)
                    if c == 0:
                        ax.set_ylabel(label(a), fontsize=7)
                    if r == len(names) - 1:
                        ax.set_xlabel(label(b), fontsize=7)
            fig.suptitle(f'{test}: pairwise scatter at {speeds_kmh[0]:g} km/h', fontsize=10)
            images.append(_save(fig, out_dir, f'pairs_{_slug(test)}.png',
                                f'{test}: pairwise scatter of the varied parameters and KPIs'))
        # chapter-style overlays (Figs. 5.11-5.16): one line per car over speed
        if n_cars <= MAX_OVERLAY_CARS and len(study.speeds) > 1:
            fig, axes = _figure(plt, len(kpis), 1, (9.5, 2.1 * len(kpis) + 0.8), sharex=True)
            fig.subplots_adjust(right=0.7)
            labels = rows.get('name')
            for car in dict.fromkeys(rows['car'].tolist()):
                m = rows['car'] == car
                order = np.argsort(rows['speed'][m])
                # the table's own car index (column `car`), so legend and table agree
                car_label = (labels[m][0] if labels is not None else '') or f'car {int(car)}'
                for r, k in enumerate(kpis):
                    axes[r, 0].plot(rows['speed'][m][order] * 3.6, rows[k][m][order],
                                    marker='o', markersize=3, label=car_label)
            for r, k in enumerate(kpis):
                axes[r, 0].set_ylabel(label(k), fontsize=8)
                axes[r, 0].grid(True, alpha=0.3)
                _ticks(axes[r, 0], 7)
            axes[-1, 0].set_xlabel('speed [km/h]')
            axes[0, 0].legend(fontsize=7, loc='upper left', bbox_to_anchor=(1.01, 1.0))
            fig.suptitle(f'{test}: the cars over speed (cf. Figs. 5.11-5.16)', fontsize=10)
            images.append(_save(fig, out_dir, f'cars_{_slug(test)}.png',
                                f'{test}: one line per car over speed (chapter style)'))
    _index(study, table, cols, images, out_dir)
    drop_stale_plots(out_dir, [f for f, _ in images])
    return [f for f, _ in images]


PLOT_PREFIXES = ('kpis_', 'pairs_', 'cars_')


def drop_stale_plots(out_dir: str, keep: list[str]) -> list[str]:
    """Remove the summary plots an earlier study left in out_dir (another study's tests), so
    that the directory's plots, index.html and results.parquet are of one study; returns the
    removed names. The batches stay: they are found by their hash, never by name."""
    removed = []
    for name in sorted(os.listdir(out_dir)):
        if name.endswith('.png') and name.startswith(PLOT_PREFIXES) and name not in keep:
            os.remove(os.path.join(out_dir, name))
            removed.append(name)
    return removed


def _ticks(ax, size: float) -> None:
    """At most 4 ticks per axis, large numbers with a common exponent (1e5 beside the axis
    rather than '180000' after '170000'), so that narrow panels' tick labels do not run
    together."""
    from matplotlib.ticker import MaxNLocator, ScalarFormatter
    ax.tick_params(labelsize=size)
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(nbins=4, min_n_ticks=2))
        fmt = ScalarFormatter(useMathText=True)
        fmt.set_powerlimits((-3, 4))
        axis.set_major_formatter(fmt)
        axis.get_offset_text().set_fontsize(size)


def _figure(plt, nrows, ncols, size, **kw):
    """Subplots with room for the title on top and labels below, whatever the figure height."""
    fig, axes = plt.subplots(nrows, ncols, squeeze=False, figsize=size, **kw)
    fig.subplots_adjust(top=1.0 - 0.55 / size[1], bottom=0.5 / size[1], hspace=0.35, wspace=0.3)
    return fig, axes


def _save(fig, out_dir, name, caption):
    import matplotlib.pyplot as plt
    fig.savefig(os.path.join(out_dir, name), dpi=90, bbox_inches='tight')
    plt.close(fig)
    return name, caption


def _index(study: Study, table, cols, images, out_dir) -> None:
    e = html.escape
    tests = list(dict.fromkeys(cols['test'].tolist()))
    status_rows = []
    for test in tests:
        sel = cols['test'] == test
        counts: dict[str, int] = {}
        for s in cols['status'][sel]:
            counts[s] = counts.get(s, 0) + 1
        status_rows.append(f'<tr><td>{e(test)}</td><td>{int(sel.sum())}</td><td>'
                           + ', '.join(f'{e(k)}: {v}' for k, v in sorted(counts.items()))
                           + '</td></tr>')
    head = table.slice(0, 20).to_pylist()
    names = table.column_names

    def cell(v):
        if isinstance(v, float):
            return f'{v:.6g}' if math.isfinite(v) else e(str(v))
        return e('' if v is None else str(v))
    rows_html = ''.join('<tr>' + ''.join(f'<td>{cell(r[n])}</td>' for n in names) + '</tr>'
                        for r in head)
    figs = ''.join(f'<figure><img src="{e(f)}" alt="{e(c)}"><figcaption>{e(c)}</figcaption>'
                   f'</figure>' for f, c in images)
    text = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>vehicle_sim study: {e(study.path)}</title>
<style>body{{font-family:sans-serif;margin:1.5em}}table{{border-collapse:collapse;font-size:12px}}
td,th{{border:1px solid #ccc;padding:2px 6px;text-align:right}}img{{max-width:100%}}
figure{{margin:1em 0}}</style></head><body>
<h1>vehicle_sim study</h1>
<p>study file <code>{e(study.path or '(mapping)')}</code>, base <code>{e(', '.join(study.base_files))}</code>;
{study.n_cars} cars &times; {len(study.speeds)} speeds ({', '.join(f'{v * 3.6:g}' for v in study.speeds)} km/h)
&times; {len(tests)} tests = {table.num_rows} rows in <a href="results.parquet">results.parquet</a>.
Varied: {e(', '.join(study.varied) or 'nothing')}. SI units in the table (speed in m/s).</p>
<h2>Status</h2><table><tr><th>test</th><th>rows</th><th>status</th></tr>{''.join(status_rows)}</table>
<h2>Plots</h2>{figs}
<h2>First rows</h2><div style="overflow-x:auto"><table><tr>{''.join(f'<th>{e(n)}</th>' for n in names)}</tr><tr>{''.join(f'<th>{e(unit(n))}</th>' for n in names)}</tr>{rows_html}</table></div>
</body></html>
"""
    with open(os.path.join(out_dir, 'index.html'), 'w', encoding='utf-8') as fh:
        fh.write(text)
