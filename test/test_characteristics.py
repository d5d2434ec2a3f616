"""The vehicle_sim_characteristics executable, run as a user would (subprocess)."""
import json
import math
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXE = os.path.join(ROOT, '.venv', 'bin', 'vehicle_sim_characteristics')
DEFAULT = os.path.join(ROOT, 'config', 'default.yaml')
POWER_ASSIST = os.path.join(ROOT, 'config', 'power_assist.yaml')

REQUIRED_KEYS = ('params_file', 'speed', 'cornering_stiffness_front_eff', 'self_steering_gradient',
                 'characteristic_speed', 'critical_speed', 'yaw_gain', 'natural_frequency',
                 'damping_ratio', 'response_time_63', 'response_time_90', 'peak_time', 'overshoot',
                 'steering_torque_gradient')


def cli(*args, timeout=120):
    cmd = [EXE] if os.path.exists(EXE) else [sys.executable, '-m', 'vehicle_sim.characteristics']
    return subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT)


@pytest.fixture(scope='module')
def sweep():
    """Both Table 5.2 files over 20:200:10 km/h as JSON."""
    r = cli('--params', DEFAULT, POWER_ASSIST, '--speeds-kmh', '20:200:10', '--json')
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.slow
def test_json_keys_and_layout(sweep):
    assert isinstance(sweep, list) and len(sweep) == 2 * 19
    for row in sweep:
        for key in REQUIRED_KEYS:
            assert key in row, key
    assert [r['params_file'] for r in sweep] == [DEFAULT] * 19 + [POWER_ASSIST] * 19
    # SI: the speed is in m/s, 20 km/h .. 200 km/h
    speeds = [r['speed'] for r in sweep[:19]]
    assert speeds[0] == pytest.approx(20 / 3.6) and speeds[-1] == pytest.approx(200 / 3.6)
    assert all(b > a for a, b in zip(speeds, speeds[1:]))


@pytest.mark.slow
def test_json_values_table_5_2(sweep):
    at80 = [r for r in sweep if r['params_file'] == DEFAULT
            and r['speed'] == pytest.approx(80 / 3.6)][0]
    # hand arithmetic, see test_analysis.py: CS = 1/(1/30000 + 1/(75.5*16^2)), r = 0.045 m
    cs = 1.0 / (1.0 / 30000.0 + 1.0 / (75.5 * 256.0))
    cfe = 1.0 / (1.0 / 220000.0 + 0.045 / cs)
    assert at80['cornering_stiffness_front_eff'] == pytest.approx(cfe, rel=1e-9)
    assert abs(at80['cornering_stiffness_front_eff'] / 119438.0 - 1.0) < 1e-3
    K = 1700.0 * 1.4 * (220000.0 - cfe) / (cfe * 220000.0 * 2.8 ** 2)
    assert at80['self_steering_gradient'] == pytest.approx(K * 2.8, rel=1e-9)   # rad/(m/s^2)
    assert at80['characteristic_speed'] == pytest.approx(1.0 / math.sqrt(K), rel=1e-9)  # m/s
    assert at80['critical_speed'] is None
    v = 80 / 3.6
    assert at80['yaw_gain'] == pytest.approx(v / (16.0 * 2.8 * (1.0 + K * v * v)), rel=1e-9)
    # natural frequency in Hz (undamped): 5.38 / (2 pi)
    m, Iz, l = 1700.0, 2600.0, 2.8
    wn2 = (cfe * 220000.0 * l * l + m * v * v * (220000.0 * 1.4 - cfe * 1.4)) / (Iz * m * v * v)
    assert at80['natural_frequency'] == pytest.approx(math.sqrt(wn2) / (2 * math.pi), rel=1e-9)
    assert 0.5 < at80['damping_ratio'] < 1.0
    assert 0.05 < at80['response_time_63'] < at80['response_time_90'] < at80['peak_time'] < 0.5
    assert 0.0 < at80['overshoot'] < 0.2                  # a fraction, not percent
    assert at80['steering_torque_gradient'] == pytest.approx(0.045 * 1700 * 1.4 / (2.8 * 16.0))
    pa80 = [r for r in sweep if r['params_file'] == POWER_ASSIST
            and r['speed'] == pytest.approx(80 / 3.6)][0]
    assert abs(pa80['cornering_stiffness_front_eff'] / 138715.0 - 1.0) < 1e-3
    assert pa80['steering_torque_gradient'] == pytest.approx(at80['steering_torque_gradient'] / 2)


@pytest.mark.slow
def test_yaw_gain_peaks_near_characteristic_speed(sweep):
    rows = [r for r in sweep if r['params_file'] == DEFAULT]
    best = max(rows, key=lambda r: r['yaw_gain'])
    assert abs(best['speed'] - rows[0]['characteristic_speed']) < 10 / 3.6


@pytest.mark.slow
def test_single_speed_and_oversteer_nulls(tmp_path):
    over = tmp_path / 'over.yaml'
    text = open(DEFAULT).read().replace('cornering_stiffness_rear: 220000.0',
                                        'cornering_stiffness_rear: 110000.0')
    assert text != open(DEFAULT).read()
    over.write_text(text)
    r = cli('--params', str(over), '--speed-kmh', '260', '--json')
    assert r.returncode == 0, r.stderr
    (row,) = json.loads(r.stdout)
    assert row['characteristic_speed'] is None
    assert row['critical_speed'] * 3.6 == pytest.approx(244, abs=1)
    assert row['self_steering_gradient'] < 0
    for key in ('yaw_gain', 'natural_frequency', 'damping_ratio', 'response_time_63',
                'response_time_90', 'peak_time', 'overshoot'):
        assert row[key] is None, key


@pytest.mark.slow
def test_table_output():
    r = cli('--params', DEFAULT, POWER_ASSIST, '--speeds-kmh', '60:100:20')
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert DEFAULT in out and POWER_ASSIST in out
    assert 'characteristic speed 29.33 m/s (105.6 km/h)' in out
    assert 'km/h' in out and 'Hz' in out and '1/s' in out
    lines = [ln.split() for ln in out.splitlines()]
    speeds = [float(ln[0]) for ln in lines if ln and ln[0] in ('60.0', '80.0', '100.0')]
    assert speeds == [60.0, 80.0, 100.0] * 2
    row80 = [ln for ln in lines if ln and ln[0] == '80.0'][0]
    assert float(row80[1]) == pytest.approx(0.3152, abs=1e-4)     # yaw gain 1/s


@pytest.mark.slow
def test_plot_makes_a_png(tmp_path):
    png = tmp_path / 'char.png'
    r = cli('--params', DEFAULT, POWER_ASSIST, '--speeds-kmh', '20:200:20', '--plot', str(png))
    assert r.returncode == 0, r.stderr
    data = png.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10000


@pytest.mark.parametrize('content, key', [
    ('vehicle_sim:\n  ros__parameters:\n    vehicle: {mass: -1700.0}\n', 'vehicle.mass'),
    ('vehicle_sim:\n  ros__parameters:\n    vehicle: {masss: 1700.0}\n', 'vehicle.masss'),
    ('vehicle_sim:\n  ros__parameters:\n    steering: {ratio: sixteen}\n', 'steering.ratio'),
    ('vehicle_sim: [\n', 'YAML'),
])
def test_bad_params_file_one_line_exit_2(tmp_path, content, key):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(content)
    r = cli('--params', DEFAULT, str(bad), '--speed-kmh', '80', '--json')
    assert r.returncode == 2
    assert r.stdout == ''
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and 'Traceback' not in r.stderr


def test_missing_file_and_bad_speeds():
    r = cli('--params', '/nonexistent/x.yaml', '--speed-kmh', '80')
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    for speed_args in (['--speeds-kmh', '200:20:10'], ['--speeds-kmh', 'a:b'],
                       ['--speed-kmh', '0'], ['--speed-kmh', '-5']):
        r = cli('--params', DEFAULT, *speed_args)
        assert r.returncode == 2 and 'Traceback' not in r.stderr, speed_args
