"""Vehicle level with nonlinear tyres: closed forms of the axle characteristics
against TYRES.md's worked example, small-slip equivalence with the linear car, the steady-state
circle to the limit against the load-transfer closed form, the steering going light before
the force limit, a sine with dwell that spins an oversteering car and not an understeering
one, finiteness everywhere, and the low-mu topic."""
import math
import pathlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle_sim import analysis as A
from vehicle_sim import axle_characteristics as AX
from vehicle_sim import model as M
from vehicle_sim import params

ROOT = pathlib.Path(__file__).resolve().parents[1]
LIMIT = params.load(str(ROOT / 'config' / 'limit_handling.yaml'))
DEFAULT = params.load(str(ROOT / 'config' / 'default.yaml'))


def tyres_md_car(**changes):
    """TYRES.md Sect. 3.3's example: set A, m 1500 kg, l 2.7 m, a 1.1 m, h 0.55 m, t 1.55 m,
    lambda_f 0.6, the tyres unscaled."""
    return LIMIT.replace(**{'vehicle.mass': 1500.0, 'vehicle.cg_to_front_axle': 1.1,
                            'vehicle.cg_to_rear_axle': 1.6, 'vehicle.cg_height': 0.55,
                            'vehicle.track_front': 1.55, 'vehicle.track_rear': 1.55,
                            'vehicle.load_transfer_share_front': 0.6,
                            'tyres.magic_formula.match_linear': False, **changes})


@pytest.mark.slow
def test_axle_closed_forms_against_tyres_md_example():
    # TYRES.md 3.3 table (its own evaluation; peaks to the printed 1 N / 0.1 deg)
    p = tyres_md_car()
    lim = AX.handling_limits(p, n=25001)
    # front: TYRES.md prints the peak as 8589 N at 11.4 deg, and 8590 N at 12 deg in its Sect. 4
    # table: the curve is flat there (8588.3 N at 11.4 deg, peak 8590.1 N at 11.9 deg here)
    assert lim['front']['force'] == pytest.approx(8589.5, abs=1.0)
    assert math.degrees(lim['front']['slip']) == pytest.approx(11.7, abs=0.3)
    assert lim['rear']['force'] == pytest.approx(6338.0, abs=1.0)
    assert math.degrees(lim['rear']['slip']) == pytest.approx(10.7, abs=0.05)
    front = AX.axle_tyres(p, 'front')
    assert front.load / 2 == pytest.approx(4360.0, abs=0.5)
    assert AX.axle_small_slip_stiffness(front) == pytest.approx(158.9e3, abs=60.0)  # 158.95
    # without load transfer (h = 0): 9305 N at 10.5 deg, 6701 N at 10.0 deg
    lim0 = AX.handling_limits(tyres_md_car(**{'vehicle.cg_height': 0.0}), n=25001)
    assert lim0['front']['force'] == pytest.approx(9305.0, abs=1.0)
    assert lim0['rear']['force'] == pytest.approx(6701.0, abs=1.0)
    # single-tyre closed forms against the tyre itself (Table 2.2: 10.7 deg peak, 10.2 deg t = 0
    # at 4850 N)
    assert math.degrees(AX.tyre_slip_at_peak(front, 4850.0)) == pytest.approx(10.7, abs=0.05)
    assert math.degrees(AX.tyre_trail_zero_slip(front, 4850.0)) == pytest.approx(10.2, abs=0.05)
    assert AX.tyre_peak_force(front, 4850.0) == pytest.approx(1.0489 * 4850.0, rel=1e-12)


@pytest.mark.slow
def test_kingpin_torque_table_of_tyres_md():
    # TYRES.md Sect. 4, steering-axis torque example (front axle with LLT, caster 20 mm):
    # FY_f, MZ_f and M_kp at 1, 4, 8 deg; M_kp with mu = 0.5
    p = tyres_md_car(**{'steering.caster_trail': 0.02})
    FY, MT = AX.axle_characteristic(AX.axle_tyres(p, 'front'), np.radians([1.0, 4.0, 8.0]))
    np.testing.assert_allclose(FY, [2644, 7026, 8415], atol=1.0)
    np.testing.assert_allclose(MT, [77, 162, 67], atol=0.6)
    np.testing.assert_allclose(0.02 * FY + MT, [130, 303, 235], atol=0.6)
    p5 = tyres_md_car(**{'steering.caster_trail': 0.02, 'road.friction': 0.5})
    FY, MT = AX.axle_characteristic(AX.axle_tyres(p5, 'front'), np.radians([1.0, 2.0, 4.0, 8.0]))
    np.testing.assert_allclose(0.02 * FY + MT, [114, 146, 110, 70], atol=0.6)


def steady(p, sw, seconds=8.0, speed=80 / 3.6):
    s = M.Simulator(p)
    s.reset(speed)
    s.set_inputs(steering_wheel_angle=sw, speed=speed)
    s.advance(int(seconds * 1000))
    return s.outputs()


@pytest.mark.parametrize('ay', [0.3, 0.9])
def test_small_slip_equals_the_linear_car(ay):
    # config/default.yaml's car, linear and magic_formula, steady circle at 80 km/h: 1 %
    v = 80 / 3.6
    sw = A.steering_wheel_angle_steady(DEFAULT, ay, v * v / ay)
    lin = steady(DEFAULT, sw)
    mf = steady(DEFAULT.replace(**{'tyres.model': 'magic_formula'}), sw)
    assert lin[M.Y_LAT_ACC] == pytest.approx(ay, rel=0.01)
    for i in (M.Y_YAW_RATE, M.Y_LAT_ACC, M.Y_SW_TORQUE, M.Y_FY_FRONT,
              M.Y_FY_REAR, M.Y_SLIP_FRONT, M.Y_SLIP_REAR, M.Y_ALIGNING_TORQUE):
        assert mf[i] == pytest.approx(lin[i], rel=0.01), M.OUTPUT_NAMES[i]
    # the sideslip is the small difference lR/R - alpha_R: 1 % of the rear slip angle (load
    # transfer lowers the axle stiffness to second order, 0.1 % at 0.9 m/s^2, TYRES.md 3.3)
    assert mf[M.Y_SIDESLIP] == pytest.approx(lin[M.Y_SIDESLIP], abs=0.01 * abs(lin[M.Y_SLIP_REAR]))


def test_small_slip_transient_equals_the_linear_car_with_the_same_relaxation():
    # force lag (linear) and slip lag (MF) are the same ODE for a linear tyre: a step steer
    # to 0.8 m/s^2 agrees within 1 % of the steady value at every instant
    p = DEFAULT.replace(**{'tyres.relaxation_length': 0.5})
    q = p.replace(**{'tyres.model': 'magic_formula'})
    Y = []
    for par in (p, q):
        s = M.Simulator(par)
        s.set_inputs(steering_wheel_angle=0.05)
        ys = []
        for _ in range(300):
            s.advance(10)
            ys.append(s.outputs())
        Y.append(np.array(ys))
    for i in (M.Y_YAW_RATE, M.Y_LAT_ACC, M.Y_SW_TORQUE):
        scale = abs(Y[0][-1, i])
        assert np.max(np.abs(Y[1][:, i] - Y[0][:, i])) < 0.01 * scale, M.OUTPUT_NAMES[i]


def ramp(p, rate=0.1, seconds=45.0, speed=80 / 3.6):
    """Steering-wheel ramp at constant speed command (ISO 4138 slowly increasing steer)."""
    s = M.Simulator(p)
    s.reset(speed)
    s.set_inputs(speed=speed)
    out = []
    for k in range(int(seconds * 100)):
        s.set_inputs(steering_wheel_angle=rate * k / 100.0)
        s.advance(10)
        out.append(s.outputs())
    return np.array(out)


@pytest.fixture(scope='module', params=[1.0, 0.5])
def limit_run(request):
    p = LIMIT.replace(**{'road.friction': request.param})
    return p, ramp(p, rate=0.1 * request.param, seconds=40.0)


def test_circle_to_the_limit_reaches_the_closed_form(limit_run):
    p, Y = limit_run
    lim = AX.handling_limits(p, n=5001)
    # the understeering car is limited by its front axle; its lateral acceleration saturates at
    # the closed form within 2 % (steer angle cos d ~ 0.99 and a little longitudinal transfer
    # from the speed controller's cornering drag are outside the closed form)
    assert lim['limiting_axle'] == 'front'
    ay = Y[:, M.Y_LAT_ACC]
    assert ay.max() == pytest.approx(lim['lateral_acceleration'], rel=0.02)
    assert ay.max() < p.road.friction * 1.08 * 9.81              # mu-bound
    assert not np.any(Y[:, M.Y_STATUS].astype(int) & M.STATUS_DIVERGED)


def test_steering_torque_peaks_before_lateral_acceleration(limit_run):
    p, Y = limit_run
    ay, MH = Y[:, M.Y_LAT_ACC], Y[:, M.Y_SW_TORQUE]
    i_mh, i_ay = int(np.argmax(MH)), int(np.argmax(ay))
    assert i_mh < i_ay
    assert ay[i_mh] < 0.9 * ay[i_ay]
    # where the trail derivation puts it: the quasi-static MS(ay) of the front axle with load
    # transfer peaks at that lateral acceleration. Measured on this ramp: 0.17 % (mu 1) and
    # 0.07 % (mu 0.5) below it, the simple level (no friction) alike; at half the ramp rate
    # 0.5 % and 0.2 %. The torque is flat at its peak, so a small difference in it (the ramp's
    # lag, friction) moves the peak's place much more than its value: 1 % asserted
    cf = AX.steering_torque_over_lateral_acceleration(p)
    ay_peak = cf['lateral_acceleration'][np.argmax(cf['aligning_torque'])]
    assert ay[i_mh] == pytest.approx(ay_peak, rel=0.01)


def sine_with_dwell(p, amplitude, speed=80 / 3.6):
    """FMVSS 126 shape: 0.7 Hz sine, dwell 0.5 s at its second peak; yaw-rate ratios at 1.0 s
    and 1.75 s after the end of steer, over the first yaw-rate peak (after the reversal)."""
    f = 0.7
    t_dwell0 = 0.75 / f
    t_end = t_dwell0 + 0.5 + 0.25 / f
    s = M.Simulator(p)
    s.reset(speed)
    s.set_inputs(speed=speed)
    t0 = 0.5
    ts, r, status = [], [], 0
    for k in range(int((t0 + t_end + 2.5) * 1000)):
        t = k / 1000.0 - t0
        if t < 0.0:
            sw = 0.0
        elif t < t_dwell0:
            sw = amplitude * math.sin(2 * math.pi * f * t)
        elif t < t_dwell0 + 0.5:
            sw = -amplitude
        elif t < t_end:
            sw = -amplitude * math.cos(2 * math.pi * f * (t - t_dwell0 - 0.5))
        else:
            sw = 0.0
        s.set_inputs(steering_wheel_angle=sw)
        s.advance(1)
        y = s.outputs()
        assert np.all(np.isfinite(y))
        status |= int(y[M.Y_STATUS])
        ts.append(t)
        r.append(y[M.Y_YAW_RATE])
    ts, r = np.array(ts), np.array(r)
    peak = np.max(np.abs(r[(ts > 0.5 / f) & (ts < t_end)]))
    ratio = [abs(np.interp(t_end + dt, ts, r)) / peak for dt in (1.0, 1.75)]
    return ratio, status


# oversteering at the limit: softer rear tyres and the rear taking 85 % of the load transfer
OVERSTEER = LIMIT.replace(**{'tyres.cornering_stiffness_rear': 150000.0,
                             'vehicle.load_transfer_share_front': 0.15})


@pytest.mark.parametrize('amplitude', [3.0, 4.5])
def test_sine_with_dwell_spins_an_oversteering_car_and_not_an_understeering_one(amplitude):
    # config/limit_handling.yaml is front-limited (65 % of the load transfer at the front)
    ratio_u, status_u = sine_with_dwell(LIMIT, amplitude)
    assert ratio_u[0] <= 0.35 and ratio_u[1] <= 0.20            # FMVSS 126 S5.2.1, S5.2.2
    assert not status_u & M.STATUS_DIVERGED
    ratio_o, status_o = sine_with_dwell(OVERSTEER, amplitude)
    assert ratio_o[0] > 0.35 or ratio_o[1] > 0.20
    assert status_o & M.STATUS_SPINNING                          # the status says so
    assert not status_o & M.STATUS_DIVERGED                      # and it is not "diverged"


@settings(max_examples=25, deadline=None)
@given(sw=st.floats(-8.0, 8.0), torque=st.floats(-40.0, 40.0), speed=st.floats(0.0, 60.0),
       v0=st.floats(0.0, 60.0), beta0=st.floats(-math.pi, math.pi), r0=st.floats(-3.0, 3.0),
       mu=st.floats(0.05, 1.5), torque_mode=st.booleans(), side=st.floats(-20000, 20000),
       model=st.sampled_from(['magic_formula', 'load_linear']))
def test_finite_everywhere(sw, torque, speed, v0, beta0, r0, mu, torque_mode, side, model):
    p = LIMIT.replace(**{'road.friction': mu, 'tyres.model': model,
                         'vehicle.lift_front': 0.5, 'vehicle.lift_rear': 0.8})
    s = M.Simulator(p)
    s.reset(v0)
    s.x[M.X_SIDESLIP], s.x[M.X_YAW_RATE] = beta0, r0              # e.g. sliding backwards
    s.set_inputs(speed=speed, side_force=side, mode=float(torque_mode),
                 steering_wheel_angle=sw, steering_wheel_torque=torque)
    for _ in range(20):
        s.advance(100)
        y = s.outputs()
        assert np.all(np.isfinite(y)) and np.all(np.isfinite(s.x))
    assert s.x[M.X_DIVERGED] == 0.0


def test_reversing_out_of_a_spin_to_standstill():
    s = M.Simulator(OVERSTEER.replace(**{'road.friction': 0.05}))
    s.reset(15.0)
    s.x[M.X_SIDESLIP], s.x[M.X_YAW_RATE] = 2.8, 1.5               # moving backwards, rotating
    s.set_inputs(speed=0.0, steering_wheel_angle=-2.0)
    for _ in range(600):                                           # 60 s: mu g = 0.5 m/s^2
        s.advance(100)
        assert np.all(np.isfinite(s.outputs()))
    assert s.x[M.X_SPEED] < 0.05 and s.x[M.X_DIVERGED] == 0.0


def test_linear_default_is_unchanged():
    assert DEFAULT.tyres.model == 'linear' and DEFAULT.road.friction == 1.0
    P = M.pack(DEFAULT)
    assert P[M.P_TYRE_MODEL] == 0.0


def test_analytic_level_is_rejected_with_nonlinear_tyres():
    with pytest.raises(params.ParameterError, match="'tyres.model'"):
        LIMIT.replace(**{'steering.model': 'analytic'})


def test_road_friction_topic_changes_mu_and_the_bag_rechecks(tmp_path):
    pytest.importorskip('rclpy')
    from vehicle_sim.bags.check import check
    from vehicle_sim.bags.reader import BagReader
    from vehicle_sim.ros.messages import Codec
    from vehicle_sim.bags.writer import Recorder
    from vehicle_sim.session import Session
    rec = Recorder(str(tmp_path / 'mu'))
    s = Session(LIMIT, codec=Codec(), recorder=rec)
    s.submit('steering_wheel_angle_cmd', 1.5, at_step=0)
    s.run_to(3000)
    ay_dry = s.sim.output('lateral_acceleration')
    assert s.submit('road_friction_cmd', 0.3) is None
    assert s.submit('road_friction_cmd', -1.0) is not None          # one-line rejection
    s.run_to(6000)
    assert s.params.road.friction == 0.3
    assert abs(s.sim.output('lateral_acceleration')) < 0.35 * 9.81 < ay_dry
    rec.close()
    with BagReader(str(tmp_path / 'mu')) as bag:
        result = check(bag)
    assert result.ok and all(x.max_error == 0.0 for x in result.signals)


@pytest.mark.slow
def test_characteristics_limit_plot(tmp_path, capsys):
    from vehicle_sim.characteristics import main
    out = tmp_path / 'limit.png'
    assert main(['--params', str(ROOT / 'config' / 'limit_handling.yaml'),
                 str(ROOT / 'config' / 'default.yaml'), '--speed-kmh', '80',
                 '--limit-plot', str(out), '--road-friction', '1.0', '0.5']) == 0
    assert out.stat().st_size > 10000
    assert 'default.yaml: not in --limit-plot' in capsys.readouterr().err


def test_axle_forces_from_loads_with_transfer_and_aero_lift():
    # the model's front and rear forces at a given state are the two-tyre axle of tyres.py at
    # the loads written out by hand: static, - m ax h / l, - lift v^2, +- lambda m ay h / t
    from vehicle_sim import tyres as T
    p = LIMIT.replace(**{'vehicle.lift_front': 0.6, 'vehicle.lift_rear': 0.9})
    P = M.pack(p)
    c = P[M.P_MF:M.P_MF + T.NPACK].reshape(-1, 1)
    v, ax, ay = 40.0, -3.0, 7.0
    x = M.initial_state(p, v)
    x[M.X_SLIP_FRONT_LAG], x[M.X_SLIP_REAR_LAG] = 0.05, 0.03
    x[M.X_LAT_ACC_LAG], x[M.X_LON_ACC_LAG] = ay, ax
    y = np.zeros(M.NY)
    M.outputs(x, M.inputs(speed=v), P, y)
    m, h, l, g = 1700.0, 0.55, 2.8, 9.81
    FzF = m * g * 1.4 / l - m * ax * h / l - 0.6 * v * v
    FzR = m * g * 1.4 / l + m * ax * h / l - 0.9 * v * v
    dF, dR = 0.65 * m * ay * h / 1.55, 0.35 * m * ay * h / 1.55
    FYF, _ = T.axle(0.05, FzF, dF, 1.0, P[M.P_LKY_F], P[M.P_LTR], c, 0, 0)
    FYR, _ = T.axle(0.03, FzR, dR, 1.0, P[M.P_LKY_R], P[M.P_LTR], c, 0, 0)
    assert y[M.Y_FY_FRONT] == pytest.approx(FYF, rel=1e-12)
    assert y[M.Y_FY_REAR] == pytest.approx(FYR, rel=1e-12)
    # lift lowers the loads, hence the forces (front lift: the steering goes light, Sect. 5.3)
    y0 = np.zeros(M.NY)
    M.outputs(x, M.inputs(speed=v), M.pack(LIMIT), y0)
    assert y[M.Y_FY_FRONT] < y0[M.Y_FY_FRONT] and y[M.Y_ALIGNING_TORQUE] < y0[M.Y_ALIGNING_TORQUE]
