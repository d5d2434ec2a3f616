"""Issue 8: vehicle_sim_maneuver says when a run left the linear range, exits non-zero when it
went unstable (free-control flutter raises its own status), and offline runs start at the
manoeuvre's speed.

Expectations: the free-control flutter speed of the Table 5.2 car is 263 km/h (README, from the
eigenvalues; vehicle_sim.stability finds it independently of the test), so a release at
280 km/h is unstable and at 150 km/h is not; a 90 deg step at 80 km/h gives about
ay = v * yaw_gain * dH > 4 m/s^2 (closed form 5.45), a 10 deg step stays below.
"""
from __future__ import annotations

import math

import pytest

from conftest import CONFIG, ROOT
from vehicle_sim import analysis, model, params, stability
from vehicle_sim.bag_reader import BagReader
from vehicle_sim.maneuver import EXIT_UNSTABLE, main

DEFAULT = str(CONFIG / 'default.yaml')


def run(capsys, *args):
    code = main(['vehicle_sim_maneuver', *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_flutter_speed_matches_the_readme():
    v = stability.free_control_unstable_speed(params.load(DEFAULT))
    assert v * 3.6 == pytest.approx(263.0, abs=0.5)
    assert stability.free_control_unstable_speed(params.load(str(CONFIG / 'analytic.yaml'))) \
        is None


def test_release_above_the_flutter_speed_exits_non_zero(capsys, tmp_path):
    code, out, err = run(capsys, 'release', '--speed-kmh', '280', '--amplitude-deg', '2',
                         '--release-time', '1', '--duration', '3', '--offline', '--params',
                         DEFAULT, '-o', str(tmp_path / 'flutter'))
    assert code == EXIT_UNSTABLE, out + err
    assert 'unstable in free control' in out and 'went unstable' in out
    assert err.strip().startswith('vehicle_sim_maneuver: error:') and len(err.splitlines()) == 1


def test_release_below_it_is_fine(capsys, tmp_path):
    code, out, err = run(capsys, 'release', '--speed-kmh', '150', '--amplitude-deg', '2',
                         '--release-time', '1', '--duration', '3', '--offline', '--params',
                         DEFAULT, '-o', str(tmp_path / 'ok'))
    assert code == 0, out + err
    assert 'stayed in the linear range' in out and 'unstable' not in out


@pytest.mark.parametrize('deg, leaves', [(90.0, True), (10.0, False)])
def test_summary_says_when_the_run_left_the_linear_range(capsys, tmp_path, deg, leaves):
    p = params.load(DEFAULT)
    v = 80 / 3.6
    ay = v * analysis.yaw_gain(p, v) * math.radians(deg)          # steady state, 5.45
    assert (ay > model.LINEAR_RANGE_LAT_ACC) is leaves
    code, out, err = run(capsys, 'step_steer', '--speed-kmh', '80', '--amplitude-deg', str(deg),
                         '--offline', '--params', DEFAULT, '-o', str(tmp_path / 'b'))
    assert code == 0, err
    assert ('left the linear range' in out) is leaves, out
    if leaves:
        t = float(out.split('left the linear range (|ay| > 4 m/s^2) ')[1].split(' s after')[0])
        assert 0.0 < t < 3.0


def test_offline_run_starts_at_the_manoeuvre_speed(capsys, tmp_path):
    code, out, err = run(capsys, 'hold', '--speed', '0.5', '--amplitude-deg', '10',
                         '--duration', '1', '--offline', '--params', DEFAULT, '-o',
                         str(tmp_path / 'slow'))
    assert code == 0, err
    with BagReader(str(tmp_path / 'slow')) as bag:
        odom = bag.tables(['/odom'])['/odom']
        vx = odom.columns['twist.twist.linear.x']
    assert vx[0] == pytest.approx(0.5, abs=1e-12)          # not 22.2 m/s (80 km/h)
    # asked for: from the file's initial speed, reaching the manoeuvre speed first
    code, out, err = run(capsys, 'hold', '--speed', '20', '--amplitude-deg', '10',
                         '--duration', '1', '--offline', '--params', DEFAULT, '-o',
                         str(tmp_path / 'from80'), '--from-initial-speed')
    assert code == 0, err
    with BagReader(str(tmp_path / 'from80')) as bag:
        vx = bag.tables(['/odom'])['/odom'].columns['twist.twist.linear.x']
    assert vx[0] == pytest.approx(80 / 3.6, abs=1e-9)


def test_no_linear_range_note_for_magic_formula_tyres(capsys, tmp_path):
    """A Magic Formula car is modelled beyond the linear range: a step well past 4 m/s^2 (the
    linear closed form 5.45 of the car it matches at small slip, config/limit_handling.yaml)
    gets no linear-range note, which a linear car's same step does get."""
    mf = str(CONFIG / 'limit_handling.yaml')
    p = params.load(mf)
    assert p.tyres.model == 'magic_formula'
    v, deg = 80 / 3.6, 30.0
    linear = p.replace(**{'tyres.model': 'linear'})
    assert v * analysis.yaw_gain(linear, v) * math.radians(deg) > model.LINEAR_RANGE_LAT_ACC
    code, out, err = run(capsys, 'step_steer', '--speed-kmh', '80', '--amplitude-deg', str(deg),
                         '--offline', '--params', mf, '-o', str(tmp_path / 'mf'))
    assert code == 0, err
    assert 'linear range' not in out, out
