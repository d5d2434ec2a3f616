"""vehicle_sim_sweep's output says what it holds: units in results.parquet's schema, a message
for every row that is not ok, one study's plots per directory, a line before a long compile.

Expectations: the critical speed of an oversteering car from vehicle_sim.analysis (5.42:
v_crit = sqrt(-1/K)), the units of the README's parameter table (params.SPECS), hand-chosen.
"""
from __future__ import annotations

import io
import json
import os

import pytest

pa = pytest.importorskip('pyarrow')
import pyarrow.parquet as pq  # noqa: E402

from vehicle_sim import analysis, params  # noqa: E402
from vehicle_sim.sweep import execute, load_study, output, run_study  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT = os.path.join(ROOT, 'config', 'default.yaml')
REAR = 60000.0          # N/rad: far below the front axle's, so the car oversteers


def _oversteer_study(tmp_path):
    car = params.load(DEFAULT).replace(**{'tyres.cornering_stiffness_rear': REAR})
    vcrit = analysis.critical_speed(car)
    assert vcrit is not None                      # oversteer: a critical speed exists
    slow, fast = 0.5 * vcrit * 3.6, 1.5 * vcrit * 3.6
    path = tmp_path / 'study.yaml'
    path.write_text(f"""base: {DEFAULT}
cars: [{{name: oversteer, tyres.cornering_stiffness_rear: {REAR}}}]
vary:
  vehicle.mass: {{values: [1500.0, 1700.0]}}
speeds_kmh: [{slow!r}, {fast!r}]
tests: [characteristics]
""")
    return str(path)


@pytest.mark.slow
def test_units_in_the_schema_and_messages_for_unstable_rows(tmp_path):
    study = load_study(_oversteer_study(tmp_path))
    out = tmp_path / 'out'
    (out).mkdir()
    (out / 'kpis_an_earlier_study.png').write_bytes(b'')      # another study's plot
    run_study(study, str(out), workers=1, progress=False, plots=True)
    table = pq.read_table(out / 'results.parquet')
    units = json.loads(table.schema.metadata[b'vehicle_sim.units'])
    assert units['vehicle.mass'] == 'kg' == params.SPECS['vehicle.mass'].unit
    assert (units['speed'], units['yaw_gain'], units['natural_frequency'],
            units['self_steering_gradient']) == ('m/s', '1/s', 'Hz', 'rad/(m/s^2)')
    assert table.schema.field('yaw_gain').metadata[b'unit'] == b'1/s'
    assert set(units) == set(table.column_names)
    for row in table.to_pylist():
        car = params.load(DEFAULT).replace(**{'tyres.cornering_stiffness_rear': REAR,
                                              'vehicle.mass': row['vehicle.mass']})
        vcrit = analysis.critical_speed(car)
        if row['speed'] < vcrit:
            assert (row['status'], row['message']) == ('ok', '')
        else:
            assert row['status'] == 'unstable'
            assert row['message'].startswith(
                f"{row['speed'] * 3.6:.1f} km/h is above the critical speed "
                f'{vcrit * 3.6:.1f} km/h'), row['message']
    # the index's plots are this study's only
    assert not (out / 'kpis_an_earlier_study.png').exists()
    assert (out / 'kpis_characteristics.png').exists()
    index = (out / 'index.html').read_text()
    assert '<th>kg</th>' in index and '<th>1/s</th>' in index


def test_axis_labels_carry_units():
    assert output.label('vehicle.mass') == 'vehicle.mass [kg]'
    assert output.label('yaw_gain') == 'yaw gain [1/s]'
    assert output.label('cornering_stiffness_rear_eff') == 'cornering_stiffness_rear_eff [N/rad]'
    # a standard test's KPI: report.units (SI)
    assert output.label('understeer_gradient') == 'understeer_gradient [rad/(m/s^2)]'


def test_one_line_before_the_batch_kernel_compiles(tmp_path, monkeypatch):
    path = tmp_path / 'study.yaml'
    path.write_text(f'base: {DEFAULT}\nspeeds_kmh: [80.0]\ntests: [step_steer]\n')
    study = load_study(str(path))
    monkeypatch.setattr(execute, 'kernel_cached', lambda d: False)
    stream = io.StringIO()
    line = execute.compile_notice(study, stream)
    assert line and stream.getvalue() == line + '\n' and 'compiling' in line
    monkeypatch.setattr(execute, 'kernel_cached', lambda d: True)
    assert execute.compile_notice(study, io.StringIO()) is None
    path.write_text(f'base: {DEFAULT}\nspeeds_kmh: [80.0]\ntests: [characteristics]\n')
    assert execute.compile_notice(load_study(str(path)), io.StringIO()) is None


def test_kernel_cached_asks_numba():
    """After a run_batch_outputs call the kernel is compiled and cached (cache=True)."""
    from vehicle_sim.model import batch
    from vehicle_sim.sweep import procedures
    procedures.run_rows({'test': 'step_steer', 'options': {'duration': 0.02}, 'base':
                         params.flat_from_yaml_text(open(DEFAULT).read()), 'car': [0],
                         'speed': [20.0], 'columns': {}})
    assert execute.kernel_cached(batch.run_batch_outputs) is True
