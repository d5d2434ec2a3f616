"""vehicle_sim_maneuver says when a run left the linear range, exits non-zero when it
went unstable (free-control flutter raises its own status), and offline runs start at the
manoeuvre's speed.

Expectations: the free-control flutter speed of the Table 5.2 car is 263 km/h (README; here from
the eigenvalues of a state matrix assembled by hand from the chapter's equations), so a release at
280 km/h is unstable and at 150 km/h is not; a 90 deg step at 80 km/h gives about
ay = v * yaw_gain * dH > 4 m/s^2 (closed form 5.45), a 10 deg step stays below.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import CONFIG, ROOT
from vehicle_sim import analysis, model, params, stability
from vehicle_sim.bags.reader import BagReader
from vehicle_sim.ros.maneuver import EXIT_UNSTABLE, main

DEFAULT = str(CONFIG / 'default.yaml')


def run(capsys, *args):
    code = main(['vehicle_sim_maneuver', *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def free_control_matrix(p, v):
    """d/dt z = A z, z = (beta, yaw rate, dH, dH', d*, d*'), simple level, driver torque 0,
    assembled by hand from shared/PHYSICS.md (no tyre lag, front steer only, constant v):

    * road wheel on the compliant axle: CR (d* - d) = MS = r FYF (5.24, 5.21) and
      FYF = CaF (d - beta - lF yaw_rate / v) (5.4, 5.8); eliminating d,
      FYF = C1 (d* - beta - lF yaw_rate / v) with 1/C1 = 1/CaF + r/CR
    * FYR = CaR (-beta + lR yaw_rate / v) (5.4, 5.9)
    * m v (beta' + yaw_rate) = FYF + FYR (5.12 with at = 0, 5.16); Iz yaw_rate' = lF FYF - lR FYR
      (5.13)
    * torsion bar MT = CT (dH - iS d*) (5.23); steering wheel JH dH'' = MH - MT - dH_damp dH'
      with MH = 0 (free control); rack, about the steering axes in road-wheel angle units,
      JR d*'' = iS AS MT - MS - dR d*' (the pinion torque MT boosted by AS, 5.22)."""
    vh, s = p.vehicle, p.steering
    m, Iz, lF, lR = vh.mass, vh.yaw_inertia, vh.cg_to_front_axle, vh.cg_to_rear_axle
    CF, CRt = p.tyres.cornering_stiffness_front, p.tyres.cornering_stiffness_rear
    r, iS, AS, CT = s.caster_trail + s.pneumatic_trail, s.ratio, s.assist_ratio, \
        s.torsion_bar_stiffness
    C1 = 1.0 / (1.0 / CF + r / s.axle_stiffness)
    # the forces as rows over z
    FYF = np.array([-C1, -C1 * lF / v, 0.0, 0.0, C1, 0.0])
    FYR = np.array([-CRt, CRt * lR / v, 0.0, 0.0, 0.0, 0.0])
    MT = np.array([0.0, 0.0, CT, 0.0, -CT * iS, 0.0])
    A = np.zeros((6, 6))
    A[0] = (FYF + FYR) / (m * v) - np.eye(6)[1]
    A[1] = (lF * FYF - lR * FYR) / Iz
    A[2, 3] = 1.0
    A[3] = (-MT - s.wheel_damping * np.eye(6)[3]) / s.wheel_inertia
    A[4, 5] = 1.0
    A[5] = (iS * AS * MT - r * FYF - s.rack_damping * np.eye(6)[5]) / s.rack_inertia
    return A


@pytest.mark.parametrize('name, kmh', [('default.yaml', 263.0), ('power_assist.yaml', 255.0)])
def test_flutter_speed_matches_a_hand_built_linearisation(name, kmh):
    """The speed where the largest real part of free_control_matrix's eigenvalues crosses 0
    (brentq between 50 m/s, stable, and 100 m/s, unstable) against the code's: its bisection
    stops within 1 mm/s and returns the unstable end, so the code's speed lies in
    [v_hand, v_hand + 1 mm/s] (1e-6 m/s either way for the two linearisations' rounding; the
    growth tolerance, 1e-9 max|lambda|, moves the crossing by ~1e-7 m/s). README: 263 km/h, 255 km/h
    with assist ratio 2 (power_assist.yaml's friction is not in the simple level linearised)."""
    from scipy.optimize import brentq
    p = params.load(str(CONFIG / name))

    def growth(v):
        return float(np.max(np.linalg.eigvals(free_control_matrix(p, v)).real))

    assert growth(50.0) < 0.0 < growth(100.0)
    v_hand = brentq(growth, 50.0, 100.0, xtol=1e-9)
    assert v_hand * 3.6 == pytest.approx(kmh, abs=0.5)            # README, Table 5.2
    v = stability.free_control_unstable_speed(p)
    assert v_hand - 1e-6 <= v <= v_hand + 1e-3 + 1e-6, (v, v_hand)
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
    v, deg = 80 / 3.6, 45.0
    linear = p.replace(**{'tyres.model': 'linear'})
    assert v * analysis.yaw_gain(linear, v) * math.radians(deg) > model.LINEAR_RANGE_LAT_ACC
    code, out, err = run(capsys, 'step_steer', '--speed-kmh', '80', '--amplitude-deg', str(deg),
                         '--offline', '--params', mf, '-o', str(tmp_path / 'mf'))
    assert code == 0, err
    assert 'linear range' not in out, out
