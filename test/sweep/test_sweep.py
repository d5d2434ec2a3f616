"""vehicle_sim.sweep and vehicle_sim_sweep.

Expectations come from elsewhere than the code under test: single runs of the same cars through
vehicle_sim.analysis / model.run, hand-computed derived values, scipy.stats for the
distributions, stratum counting for the Latin hypercube.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

pa = pytest.importorskip('pyarrow')
import pyarrow.parquet as pq  # noqa: E402
from scipy import stats  # noqa: E402

from vehicle_sim import analysis, model, params  # noqa: E402
from vehicle_sim.sweep import StudyError, load_study, parse_study, run_study  # noqa: E402
from vehicle_sim.sweep import sampling  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT = os.path.join(ROOT, 'config', 'default.yaml')
CLI = os.path.join(os.path.dirname(sys.executable), 'vehicle_sim_sweep')

MINIMAL = f"""base: {DEFAULT}
vary:
  vehicle.mass: {{values: [1500.0, 1700.0, 1900.0]}}
  tyres.cornering_stiffness_rear: {{range: [180000.0, 260000.0], count: 3}}
speeds_kmh: [60.0, 100.0]
tests: [characteristics]      # closed forms; any `vehicle_sim_test` name as well
"""


def _study(tmp_path, text, name='study.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _bits(table):
    """Every column as exact values: floats by their bit patterns, nulls as None."""
    out = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_floating(col.type):
            out[name] = [None if v is None else float(v).hex() for v in col.to_pylist()]
        else:
            out[name] = col.to_pylist()
    return out


# ----------------------------------------------------------------------------------------------
# the minimal study through the CLI; KPIs equal single runs
# ----------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_minimal_study_cli_rows_columns_and_kpis_equal_single_runs(tmp_path):
    study = _study(tmp_path, MINIMAL)
    out = tmp_path / 'out'
    proc = subprocess.run([CLI, study, '-o', str(out), '--workers', '2', '--quiet'],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert 'results.parquet: 18 rows (ok 18)' in proc.stdout
    table = pq.read_table(out / 'results.parquet')
    assert table.num_rows == 3 * 3 * 2
    for col in ('vehicle.mass', 'tyres.cornering_stiffness_rear', 'speed', 'test', 'status',
                'yaw_gain', 'natural_frequency', 'response_time_63', 'stability_factor'):
        assert col in table.column_names
    rows = table.to_pylist()
    base = params.load(DEFAULT)
    seen = set()
    for row in rows:
        seen.add((row['vehicle.mass'], row['tyres.cornering_stiffness_rear'], row['speed']))
        p = base.replace(**{'vehicle.mass': row['vehicle.mass'],
                            'tyres.cornering_stiffness_rear': row['tyres.cornering_stiffness_rear']})
        expected = analysis.characteristics(p, row['speed'])
        for key, value in expected.items():
            assert row[key] == value, key           # the same closed forms, to the bit
    # the full factorial of the grid: 1500/1700/1900 x 180k/220k/260k x 60/100 km/h
    assert seen == {(m, c, v / 3.6) for m in (1500.0, 1700.0, 1900.0)
                    for c in (180000.0, 220000.0, 260000.0) for v in (60.0, 100.0)}
    assert (out / 'index.html').exists()
    html = (out / 'index.html').read_text()
    for png in ('kpis_characteristics.png', 'pairs_characteristics.png'):
        assert png in html and (out / png).stat().st_size > 1000


def _single_step_steer(p, speed, amplitude, rate, start_time, duration, sample_rate_hz):
    """The step steer of one car through model.run: u_k = profile(k h) per step, outputs every
    decimation steps, then analysis.step_response_measures."""
    from vehicle_sim import maneuvers
    h = 1.0 / p.simulation.physics_rate_hz
    d = int(round(1.0 / (h * sample_rate_hz)))
    n = int(math.ceil(duration / h / d - 1e-9)) * d
    prof = maneuvers.MANEUVERS['step_steer'].build(
        {'amplitude': amplitude, 'rate': rate, 'start_time': start_time, 'speed': speed}).profile
    U = np.zeros((n, model.NU))
    U[:, model.U_MODE] = model.MODE_ANGLE
    U[:, model.U_SPEED] = speed
    U[:, model.U_SW_ANGLE] = [prof(k * h) for k in range(n)]
    x = model.initial_state(p, speed)
    Y = np.zeros((n // d + 1, model.NY))
    Y[0, model.Y_SW_ANGLE], Y[0, model.Y_YAW_RATE] = 0.0, 0.0
    model.run(x, U, model.pack(p), h, n, Y[1:], d)
    t = np.arange(n // d + 1) * d * h
    sr = analysis.step_response_measures(t, Y[:, model.Y_SW_ANGLE], Y[:, model.Y_YAW_RATE])
    return sr, Y[-1]


def test_step_steer_kpis_equal_single_runs(tmp_path):
    text = f"""base: {DEFAULT}
set: {{steering.model: complex}}
vary:
  vehicle.mass: {{values: [1500.0, 1900.0]}}
  steering.ratio: {{values: [14.0, 18.0]}}
speeds_kmh: [80.0, 120.0]
tests: [{{name: step_steer, amplitude: 0.05, duration: 2.0}}]
batch_size: 3
"""
    study = load_study(_study(tmp_path, text))
    table = run_study(study, str(tmp_path / 'out'), workers=1, progress=False, plots=False)
    assert table.num_rows == 8
    base = params.load(DEFAULT).replace(**{'steering.model': 'complex'})
    for row in table.to_pylist():
        assert row['test'] == 'step_steer(amplitude=0.05, duration=2)'
        assert row['status'] == 'ok'
        p = base.replace(**{'vehicle.mass': row['vehicle.mass'],
                            'steering.ratio': row['steering.ratio']})
        sr, y_end = _single_step_steer(p, row['speed'], 0.05, math.radians(500.0), 0.5, 2.0,
                                       100.0)
        assert row['response_time_63'] == sr.response_time_63
        assert row['response_time_90'] == sr.response_time_90
        assert row['peak_time'] == sr.peak_time
        assert row['overshoot'] == sr.overshoot
        assert row['yaw_rate_steady'] == y_end[model.Y_YAW_RATE]
        assert row['yaw_gain'] == y_end[model.Y_YAW_RATE] / 0.05
        assert row['sideslip_angle_steady'] == y_end[model.Y_SIDESLIP]
        assert 0.0 < row['response_time_63'] < row['response_time_90'] < 1.0


def test_step_steer_steady_yaw_gain_matches_the_closed_form(tmp_path):
    """At the analytic level the settled simulated yaw gain is the closed form 5.45."""
    text = f"""base: {DEFAULT}
set: {{steering.model: analytic}}
vary:
  vehicle.yaw_inertia: {{values: [2200.0, 3000.0]}}
speeds_kmh: [60.0, 100.0]
tests: [{{name: step_steer, amplitude: 0.02, duration: 8.0}}]
"""
    table = run_study(load_study(_study(tmp_path, text)), str(tmp_path / 'o'), workers=1,
                      progress=False, plots=False)
    base = params.load(DEFAULT)
    for row in table.to_pylist():
        p = base.replace(**{'vehicle.yaw_inertia': row['vehicle.yaw_inertia']})
        assert row['yaw_gain'] == pytest.approx(analysis.yaw_gain(p, row['speed']), rel=1e-9)


# ----------------------------------------------------------------------------------------------
# sampling
# ----------------------------------------------------------------------------------------------

def _design(text, tmp_path):
    return sampling.design(parse_study(yaml.safe_load(text), str(tmp_path / 's.yaml')))


def test_latin_hypercube_strata_hold_one_sample_each(tmp_path):
    n = 64
    columns, _ = _design(f"""base: {DEFAULT}
vary:
  vehicle.mass: {{distribution: uniform, low: 1400.0, high: 2000.0}}
  steering.ratio: {{distribution: uniform, low: 12.0, high: 20.0}}
  vehicle.yaw_inertia: {{distribution: normal, mean: 2600.0, std: 150.0}}
  tyres.cornering_stiffness_front: {{distribution: truncated_normal, mean: 220000.0,
                                     std: 20000.0, low: 190000.0, high: 240000.0}}
samples: {n}
seed: 7
sampling: latin_hypercube
speeds_kmh: [80.0]
""", tmp_path)
    probs = {
        'vehicle.mass': (columns['vehicle.mass'] - 1400.0) / 600.0,
        'steering.ratio': (columns['steering.ratio'] - 12.0) / 8.0,
        'vehicle.yaw_inertia': stats.norm.cdf(columns['vehicle.yaw_inertia'], 2600.0, 150.0),
        'tyres.cornering_stiffness_front': stats.truncnorm.cdf(
            columns['tyres.cornering_stiffness_front'], -1.5, 1.0, 220000.0, 20000.0),
    }
    for name, u in probs.items():
        strata = np.floor(u * n).astype(int)
        assert sorted(strata.tolist()) == list(range(n)), name
    # the pairing differs between parameters (independent permutations)
    assert not np.array_equal(np.argsort(probs['vehicle.mass']), np.argsort(probs['steering.ratio']))


def test_distributions_match_their_parameters(tmp_path):
    n = 4000
    columns, _ = _design(f"""base: {DEFAULT}
vary:
  vehicle.mass: {{distribution: normal, mean: 1700.0, std: 80.0}}
  steering.ratio: {{distribution: uniform, low: 14.0, high: 18.0}}
  tyres.cornering_stiffness_rear: {{distribution: truncated_normal, mean: 220000.0,
                                    std: 30000.0, low: 200000.0, high: 300000.0}}
samples: {n}
seed: 12345
speeds_kmh: [80.0]
""", tmp_path)
    assert stats.kstest(columns['vehicle.mass'], stats.norm(1700.0, 80.0).cdf).pvalue > 0.01
    assert stats.kstest(columns['steering.ratio'], stats.uniform(14.0, 4.0).cdf).pvalue > 0.01
    a, b = (200000.0 - 220000.0) / 30000.0, (300000.0 - 220000.0) / 30000.0
    tn = stats.truncnorm(a, b, 220000.0, 30000.0)
    assert stats.kstest(columns['tyres.cornering_stiffness_rear'], tn.cdf).pvalue > 0.01
    assert columns['tyres.cornering_stiffness_rear'].min() >= 200000.0
    # means within 4 standard errors
    assert abs(columns['vehicle.mass'].mean() - 1700.0) < 4 * 80.0 / math.sqrt(n)
    assert abs(columns['vehicle.mass'].std() - 80.0) < 4 * 80.0 / math.sqrt(2 * n)
    # a seed repeats, another seed does not
    text = f"""base: {DEFAULT}
vary:
  vehicle.mass: {{distribution: normal, mean: 1700.0, std: 80.0}}
samples: 5
seed: SEED
speeds_kmh: [80.0]
"""
    first, _ = _design(text.replace('SEED', '5'), tmp_path)
    again, _ = _design(text.replace('SEED', '5'), tmp_path)
    other, _ = _design(text.replace('SEED', '6'), tmp_path)
    assert np.array_equal(first['vehicle.mass'], again['vehicle.mass'])
    assert not np.array_equal(first['vehicle.mass'], other['vehicle.mass'])


def test_grid_times_samples_and_explicit_cars(tmp_path):
    columns, names = _design(f"""base: {DEFAULT}
cars: [{{name: light, vehicle.mass: 1500.0}}, {{name: heavy, vehicle.mass: 1900.0}}]
vary:
  steering.ratio: {{values: [14.0, 16.0, 18.0]}}
  vehicle.yaw_inertia: {{distribution: normal, mean: 2600.0, std: 100.0}}
samples: 4
seed: 1
speeds_kmh: [80.0]
""", tmp_path)
    assert len(names) == 2 * 3 * 4
    assert names[:12] == ['light'] * 12 and names[12:] == ['heavy'] * 12
    assert columns['vehicle.mass'].tolist() == [1500.0] * 12 + [1900.0] * 12
    assert columns['steering.ratio'].tolist()[:12] == [14.0] * 4 + [16.0] * 4 + [18.0] * 4
    # the same draws at every grid point and car
    draws = columns['vehicle.yaw_inertia'].reshape(6, 4)
    assert (draws == draws[0]).all()


def test_derived_parameters_evaluate_as_written(tmp_path):
    columns, _ = _design(f"""base: {DEFAULT}
vary:
  vehicle.cg_to_front_axle: {{values: [1.2, 1.4, 1.5]}}
  vehicle.mass: {{values: [1500.0, 1800.0]}}
derived:
  vehicle.cg_to_rear_axle: 2.8 - vehicle.cg_to_front_axle
  vehicle.yaw_inertia: vehicle.mass * vehicle.cg_to_front_axle * vehicle.cg_to_rear_axle
  steering.ratio: "max(12.0, sqrt(tyres.cornering_stiffness_front) / 30.0) + 2 ** -1"
speeds_kmh: [80.0]
""", tmp_path)
    lf = np.repeat([1.2, 1.4, 1.5], 2)
    m = np.tile([1500.0, 1800.0], 3)
    assert columns['vehicle.cg_to_rear_axle'].tolist() == (2.8 - lf).tolist()
    assert columns['vehicle.yaw_inertia'].tolist() == (m * lf * (2.8 - lf)).tolist()
    # base CαF = 220000: sqrt(220000)/30 = 15.635..., + 0.5
    assert columns['steering.ratio'] == pytest.approx(math.sqrt(220000.0) / 30.0 + 0.5, abs=0)
    assert columns['steering.ratio'][0] == max(12.0, math.sqrt(220000.0) / 30.0) + 0.5


# ----------------------------------------------------------------------------------------------
# bad study files: one line naming the entry
# ----------------------------------------------------------------------------------------------

BAD = [
    ('vary:\n  vehicle.mas: {values: [1.0]}', "vary: unknown parameter 'vehicle.mas'"),
    ('vary:\n  vehicle.mass: {range: [1800.0, 1500.0], count: 3}',
     "vary 'vehicle.mass': empty range"),
    ('vary:\n  vehicle.mass: {values: []}', "vary 'vehicle.mass': values must be a non-empty"),
    ('vary:\n  vehicle.mass: {values: [1500.0]}\nderived:\n  vehicle.yaw_inertia: "vehicle.mass *"',
     "derived 'vehicle.yaw_inertia': bad expression 'vehicle.mass *'"),
    ('derived:\n  vehicle.yaw_inertia: "__import__(\'os\').getcwd()"',
     "derived 'vehicle.yaw_inertia': bad expression"),
    ('derived:\n  vehicle.yaw_inertia: "vehicle.mass.real"',
     "derived 'vehicle.yaw_inertia': bad expression 'vehicle.mass.real': unknown name"),
    ('derived:\n  vehicle.yaw_inertia: "(lambda: 1)()"', "derived 'vehicle.yaw_inertia'"),
    ('vary:\n  vehicle.mass: {distribution: normal, mean: 1700.0, std: 10.0}',
     'samples: missing'),
    ('vary:\n  vehicle.mass: {distribution: gamma, mean: 1.0}', "distribution 'gamma'"),
    ('vary:\n  publish_rate_hz: {values: [10.0]}', "'publish_rate_hz' is a node setting"),
    ('tests: [step_stear]', "tests[0] 'step_stear': unknown test"),
    ('tests: [{name: step_steer, amplitud: 0.1}]', "unknown option 'amplitud'"),
    ('colour: red', "unknown entry 'colour'"),
]


@pytest.mark.parametrize('body,message', BAD, ids=[m for _, m in BAD])
def test_bad_study_file_one_line_naming_the_entry(tmp_path, body, message):
    text = f'base: {DEFAULT}\nspeeds_kmh: [80.0]\n' + body + '\n'
    path = _study(tmp_path, text)
    with pytest.raises(StudyError) as exc:
        load_study(path)
    text = str(exc.value)
    assert '\n' not in text and text.startswith(path + ': ') and message in text, text


def test_bad_study_file_cli_exit_2_one_line(tmp_path):
    path = _study(tmp_path, f'base: {DEFAULT}\nspeeds_kmh: [80.0]\n'
                            'vary:\n  tyres.cornering_stiffness_rear: {range: [2.0, 2.0], '
                            'count: 4}\n')
    proc = subprocess.run([CLI, path, '-o', str(tmp_path / 'o')], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "vary 'tyres.cornering_stiffness_rear': empty range" in lines[0]
    assert not (tmp_path / 'o').exists()


def test_out_of_range_sample_is_an_invalid_row_not_a_lost_study(tmp_path):
    text = f"""base: {DEFAULT}
vary:
  vehicle.mass: {{values: [1500.0, -5.0]}}
speeds_kmh: [80.0]
tests: [characteristics]
"""
    table = run_study(load_study(_study(tmp_path, text)), str(tmp_path / 'o'), workers=1,
                      progress=False, plots=False)
    rows = table.to_pylist()
    assert [r['status'] for r in rows] == ['ok', 'invalid']
    assert "parameter 'vehicle.mass' = -5" in rows[1]['message'] and rows[1]['yaw_gain'] is None


# ----------------------------------------------------------------------------------------------
# Dask cluster and resume
# ----------------------------------------------------------------------------------------------

MIXED = f"""base: {DEFAULT}
vary:
  vehicle.mass: {{distribution: normal, mean: 1700.0, std: 100.0}}
  steering.model: {{values: [simple, complex]}}
samples: 6
seed: 3
derived:
  vehicle.yaw_inertia: vehicle.mass * 1.53
speeds_kmh: [70.0, 110.0]
tests: [{{name: step_steer, duration: 1.5}}, characteristics]
batch_size: 5
"""


@pytest.mark.slow
def test_dask_local_cluster_table_equals_local_run_bit_for_bit(tmp_path):
    distributed = pytest.importorskip('distributed')
    study = load_study(_study(tmp_path, MIXED))
    local = run_study(study, str(tmp_path / 'local'), workers=2, progress=False, plots=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host='127.0.0.1', dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = run_study(study, str(tmp_path / 'dask'), client=client, progress=False,
                           plots=False)
    assert local.num_rows == 2 * 6 * 2 * 2
    assert local.schema == remote.schema
    assert _bits(local) == _bits(remote)
    assert (tmp_path / 'local' / 'results.parquet').read_bytes() == \
        (tmp_path / 'dask' / 'results.parquet').read_bytes()
    assert set(local.column('status').to_pylist()) == {'ok'}


@pytest.mark.slow
def test_resume_after_sigkill(tmp_path):
    text = f"""base: {DEFAULT}
vary:
  vehicle.mass: {{range: [1500.0, 1900.0], count: 60}}
speeds_kmh: [80.0]
tests: [characteristics]
batch_size: 1
"""
    path = _study(tmp_path, text)
    out = tmp_path / 'out'
    proc = subprocess.Popen([CLI, path, '-o', str(out), '--workers', '1'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    batches = out / 'batches'
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        done = [f for f in os.listdir(batches) if f.endswith('.parquet')] \
            if batches.exists() else []
        if len(done) >= 3:
            break
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)          # the study and its worker process
    proc.wait()
    assert not (out / 'results.parquet').exists()
    kept = {f: os.stat(batches / f).st_mtime_ns for f in os.listdir(batches)
            if f.endswith('.parquet')}
    assert 3 <= len(kept) < 60
    second = subprocess.run([CLI, path, '-o', str(out), '--workers', '1', '--no-plots'],
                            capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr
    assert f'resuming: {len(kept)} of 60 batches' in second.stderr
    for f, mtime in kept.items():                 # kept batches were not run again
        assert os.stat(batches / f).st_mtime_ns == mtime
    fresh = run_study(load_study(path), str(tmp_path / 'fresh'), workers=1, progress=False,
                      plots=False)
    assert _bits(pq.read_table(out / 'results.parquet')) == _bits(fresh)


# ----------------------------------------------------------------------------------------------
# standard tests through the catalogue's contract
# ----------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_standard_test_rows_equal_direct_simulate(tmp_path):
    from vehicle_sim.standard_tests import TESTS
    if not TESTS:
        pytest.skip('standard_tests.TESTS is empty in this tree (no standard tests in this checkout); this '
                    'test runs the first catalogue test through a study once it is')
    name = sorted(TESTS)[0]
    test = TESTS[name]
    speeds = '[80.0]' if 'speed' in test.defaults else '[80.0]'
    text = f"""base: {DEFAULT}
vary:
  vehicle.mass: {{values: [1600.0, 1800.0]}}
speeds_kmh: {speeds}
tests: [{name}]
"""
    table = run_study(load_study(_study(tmp_path, text)), str(tmp_path / 'o'), workers=1,
                      progress=False, plots=False)
    base = params.load(DEFAULT)
    rows = table.to_pylist()
    expected = []
    for mass in (1600.0, 1800.0):
        kw = {'speed': 80.0 / 3.6} if 'speed' in test.defaults else {}
        expected += [(mass, r) for r in test.simulate(base.replace(**{'vehicle.mass': mass}),
                                                      'left', **kw)]
    assert len(rows) == len(expected)
    for row, (mass, run) in zip(rows, expected):
        assert row['vehicle.mass'] == mass and row['test'] == name
        assert row['direction'] == run.direction
        for key, value in run.kpis.items():
            if isinstance(value, float) and math.isfinite(value):
                assert row[key] == value, key


def test_step_steer_past_a_cars_steering_lock_is_input_limited(tmp_path):
    """A car whose lock (steering.max_wheel_angle) is below the step's amplitude cannot be
    steered as asked: its row is input_limited without KPIs, the other car's row answers."""
    text = f"""base: {DEFAULT}
vary:
  steering.max_wheel_angle: {{values: [0.04, 9.0]}}
speeds_kmh: [80.0]
tests: [{{name: step_steer, amplitude: 0.05, duration: 2.0}}]
"""
    table = run_study(load_study(_study(tmp_path, text)), str(tmp_path / 'o'), workers=1,
                      progress=False, plots=False)
    rows = {row['steering.max_wheel_angle']: row for row in table.to_pylist()}
    short, long = rows[0.04], rows[9.0]
    assert short['status'] == 'input_limited'
    assert '0.05 rad' in short['message'] and 'steering.max_wheel_angle' in short['message']
    assert short['response_time_63'] is None and short['yaw_gain'] is None
    assert long['status'] == 'ok' and long['yaw_gain'] > 0.0
