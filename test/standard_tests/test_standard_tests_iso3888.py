"""ISO 3888-1/-2 lane changes: the cone layout from the vehicle width (section
lengths and widths of MANEUVERS_AND_KPIS.md section 6, checked by hand here), the gate check on
hand-made paths whose clearances are computed by hand, and the closed-loop run: the default
car (config/default.yaml) passes ISO 3888-2 at 60 km/h both ways."""
import math
import os

import numpy as np
import pytest

from vehicle_sim import params
from vehicle_sim.standard_tests import TESTS, Series, iso3888

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT = params.load(os.path.join(ROOT, 'config', 'default.yaml'))
W = 1.8


def lane_of(cones, x0, x1):
    c = cones[(cones[:, 0] >= x0 - 1e-9) & (cones[:, 0] <= x1 + 1e-9)]
    return c[:, 1].min(), c[:, 1].max(), c[:, 0].min(), c[:, 0].max()


def test_iso3888_2_layout_from_width():
    path, cones = iso3888.cone_layout('iso3888-2', W)
    lo1, hi1, a1, b1 = lane_of(cones, 0.0, 12.0)
    lo3, hi3, a3, b3 = lane_of(cones, 25.5, 36.5)
    lo5, hi5, a5, b5 = lane_of(cones, 49.0, 61.0)
    assert (a1, b1, a3, b3, a5, b5) == (0.0, 12.0, 25.5, 36.5, 49.0, 61.0)
    assert hi1 - lo1 == pytest.approx(1.1 * W + 0.25) and lo1 == pytest.approx(-hi1)
    assert hi3 - lo3 == pytest.approx(W + 1.0)
    assert lo3 - hi1 == pytest.approx(1.0)                     # 1 m between the lanes
    assert hi5 - lo5 == pytest.approx(3.0)                     # 1.3 w + 0.25 = 2.59 < 3 m
    assert lo5 == pytest.approx(lo1)                           # right boundaries aligned
    _, wide = iso3888.cone_layout('iso3888-2', 2.2)
    lo, hi, _, _ = lane_of(wide, 49.0, 61.0)
    assert hi - lo == pytest.approx(1.3 * 2.2 + 0.25)
    # the right variant is the mirror image
    _, right = iso3888.cone_layout('iso3888-2', W, 'right')
    np.testing.assert_allclose(np.sort(right[:, 1]), np.sort(-cones[:, 1]))
    # the path starts straight on the entry centreline and ends past the track
    assert path[0, 1] == 0.0 and path[-1, 0] > 61.0


def test_iso3888_1_layout_from_width():
    _, cones = iso3888.cone_layout('iso3888-1', W)
    lo1, hi1, _, _ = lane_of(cones, 0.0, 15.0)
    lo3, hi3, a3, b3 = lane_of(cones, 45.0, 70.0)
    lo5, hi5, a5, b5 = lane_of(cones, 95.0, 125.0)
    assert (a3, b3, a5, b5) == (45.0, 70.0, 95.0, 125.0)
    assert hi1 - lo1 == pytest.approx(1.1 * W + 0.25)
    assert hi3 - lo3 == pytest.approx(1.2 * W + 0.25)
    assert lo3 == pytest.approx(3.5)                           # side_lane_offset
    assert hi5 - lo5 == pytest.approx(1.3 * W + 0.25)
    assert lo5 == pytest.approx(lo1)
    assert np.max(np.diff(np.unique(cones[:, 0])[:5])) <= 3.0 + 1e-9


def test_reference_path_keeps_the_body_inside_every_lane():
    """The body (4.7 m, centred) along the path, turned by the path's slope, keeps clear of
    every lane boundary: the path is planned with a margin of 0.143 m (a third of lane 1's
    0.43 m free width in ISO 3888-2) using central-difference slopes at its 1 m points; the
    1 m segments' own slopes differ by up to |k| dx / 2 = 0.04 * 0.5 = 0.02 rad, which moves a
    body end 2.35 m from the CG by up to 0.047 m, so at least 0.143 - 0.047 = 0.096 m remain."""
    for test in ('iso3888-1', 'iso3888-2'):
        path, cones = iso3888.cone_layout(test, W)
        x = np.linspace(path[0, 0], path[-1, 0], 20001)
        y = np.interp(x, path[:, 0], path[:, 1])
        yaw = np.arctan(np.gradient(y, x))
        k = iso3888.gate_check(x, y, yaw, iso3888.lanes(test, W), cones, 2.35, 2.35, W)
        assert k['passed'], (test, k)
        assert k['minimum_clearance'] > 0.096


def straight(x, y, yaw=0.0):
    x = np.asarray(x, dtype=float)
    return x, np.full_like(x, y), np.full_like(x, yaw)


def test_gate_check_on_hand_made_paths():
    track = iso3888.lanes('iso3888-2', W)
    cones = iso3888.cones(track)
    front = rear = 2.35
    # along the centre of every lane, straight (jumping sideways where no lane is under the car)
    xs, ys = [], []
    for lane in track:
        x = np.linspace(lane.x_start - front, lane.x_end + rear, 200)
        xs.append(x)
        ys.append(np.full_like(x, 0.5 * (lane.y_low + lane.y_high)))
    x, y = np.concatenate(xs), np.concatenate(ys)
    k = iso3888.gate_check(x, y, np.zeros_like(x), track, cones, front, rear, W)
    assert k['passed']
    # by hand: the tightest lane is lane 1, (2.23 - 1.8)/2 = 0.215 m each side
    assert k['minimum_clearance'] == pytest.approx((1.1 * W + 0.25 - W) / 2, abs=1e-12)
    # straight on: lanes 3 and 5 missed
    k = iso3888.gate_check(*straight(np.linspace(-5, 66, 500), 0.0), track, cones, front, rear, W)
    assert k['lane_1_passed'] and not k['lane_3_passed'] and not k['passed']
    # a record that ends after lane 1 does not pass the lanes it never reached
    k = iso3888.gate_check(*straight(np.linspace(-5, 14, 100), 0.0), track, cones, front, rear, W)
    assert k['lane_1_passed'] and not k['lane_3_passed'] and not k['lane_5_passed']
    # lane 1 driven 0.225 m left of its centre: the left corners 0.010 m beyond the boundary
    k = iso3888.gate_check(*straight(np.linspace(-5, 12, 100), 0.225), track[:1], cones,
                           front, rear, W)
    assert not k['lane_1_passed']
    assert k['minimum_clearance'] == pytest.approx(-0.010, abs=1e-12)
    # the side clipping the cone at lane 1's end (12, 1.115) with every corner over the lane
    # inside it: CG at (12.5, 0.3), yaw 0.05 rad; in the body frame that cone is at
    # ly = 0.5 sin(0.05) + 0.815 cos(0.05) = 0.839 < 0.9 (inside the body), while the rear-left
    # corner is at y = 0.3 - 2.35 sin(0.05) + 0.9 cos(0.05) = 1.0815 < 1.115
    psi = 0.05
    assert 0.5 * math.sin(psi) + 0.815 * math.cos(psi) < 0.9
    assert 0.3 - 2.35 * math.sin(psi) + 0.9 * math.cos(psi) < 1.1 * W / 2 + 0.125
    k = iso3888.gate_check(np.array([12.5]), np.array([0.3]), np.array([psi]), track[:1], cones,
                           front, rear, W)
    assert k['minimum_clearance'] > 0.0 and not k['lane_1_passed']
    # the same pose 1 m further back is fine (the end cone is then ahead of the side's line)
    k = iso3888.gate_check(np.array([11.0]), np.array([0.0]), np.array([0.0]), track[:1], cones,
                           front, rear, W)
    assert k['lane_1_passed']


@pytest.mark.parametrize('direction', ['left', 'right'])
def test_default_car_passes_iso3888_2_at_60_kmh(direction):
    run = TESTS['iso3888-2'].simulate(DEFAULT, direction)[0]
    k = run.kpis
    assert run.run['speed'] == pytest.approx(60 / 3.6)
    assert k['entry_speed'] == pytest.approx(60 / 3.6, rel=1e-3)
    assert k['passed'] and k['lane_1_passed'] and k['lane_3_passed'] and k['lane_5_passed']
    assert k['minimum_clearance'] > 0.0
    # coasting (throttle released) over the 61 m
    assert k['exit_speed'] < k['entry_speed']
    # the highest entry speed passed: it passes, 1 km/h more does not
    o = iso3888._options('iso3888-2', DEFAULT, {})
    vmax = k['max_entry_speed']
    assert vmax >= 60 / 3.6
    for v, ok in ((vmax, True), (vmax + 1 / 3.6, False)):
        r, _ = iso3888.drive(DEFAULT, 'iso3888-2', direction, v, o)
        assert iso3888._evaluate_run(r, 'iso3888-2', DEFAULT, direction, o)['passed'] is ok
    # the body's corners seen from the series alone (yaw integrated from the yaw rate) agree
    s = run.series
    k2 = TESTS['iso3888-2'].evaluate(s, cg_to_front_axle=1.4, cg_to_rear_axle=1.4)
    assert k2['passed'] and k2['minimum_clearance'] == pytest.approx(k['minimum_clearance'],
                                                                     abs=0.005)


def test_iso3888_1_holds_speed_and_errors():
    run = TESTS['iso3888-1'].simulate(DEFAULT, 'left', search_speeds=(70 / 3.6, 90 / 3.6))[0]
    s = run.series
    assert np.allclose(s.speed, 80 / 3.6, rtol=1e-9)
    assert run.kpis['passed']
    with pytest.raises(ValueError, match='shorter than the wheelbase'):
        TESTS['iso3888-1'].simulate(DEFAULT, 'left', vehicle_length=2.0)
    with pytest.raises(ValueError, match="unknown option 'entry_speed'"):
        TESTS['iso3888-1'].simulate(DEFAULT, 'left', entry_speed=20.0)
    with pytest.raises(ValueError, match=r'missing signal\(s\) x, y'):
        TESTS['iso3888-1'].evaluate(Series(t=s.t, steering_wheel_angle=s.steering_wheel_angle,
                                           yaw_rate=s.yaw_rate, speed=s.speed,
                                           lateral_acceleration=s.lateral_acceleration),
                                    cg_to_front_axle=1.4, cg_to_rear_axle=1.4)


@pytest.mark.parametrize('config', ['analytic.yaml', 'default.yaml', 'complex.yaml',
                                    'power_assist.yaml'])
def test_every_config_passes_at_the_default_speeds(config):
    """The driver's loop is stable for every steering level (analytic to complex, with
    assist): each config passes ISO 3888-1 at 80 km/h and ISO 3888-2 at 60 km/h."""
    p = params.load(os.path.join(ROOT, 'config', config))
    for test in ('iso3888-1', 'iso3888-2'):
        o = iso3888._options(test, p, {})
        for direction in ('left', 'right'):
            run, _ = iso3888.drive(p, test, direction, o['speed'], o)
            assert iso3888._evaluate_run(run, test, p, direction, o)['passed'], (test, direction)
