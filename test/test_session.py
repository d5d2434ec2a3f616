"""Session (no DDS): boundary order, validation, timeout, parameters, reset, recording hook."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from conftest import CONFIG, close, steady_state
from vehicle_sim import model, params
from vehicle_sim.session import Session
from vehicle_sim.session_params import decimation_of, params_yaml

P = params.load(str(CONFIG / 'default.yaml'))


class FakeRecorder:
    def __init__(self, fail_after: int | None = None):
        self.records, self.metadata = [], []
        self.fail_after = fail_after
        self.error = None

    def write(self, topic, type_name, cdr, log_time_ns):
        if self.fail_after is not None and len(self.records) >= self.fail_after:
            raise OSError('disk full')
        self.records.append((topic, type_name, cdr, log_time_ns))

    def write_metadata(self, name, data):
        assert all(isinstance(k, str) and isinstance(v, str) for k, v in data.items())
        self.metadata.append((name, dict(data)))


class FakeCodec:
    """Messages as plain tuples; 'serialised' with repr, so the test sees what went where."""

    def outputs(self, t_ns, y, u, p):
        return [('yaw_rate', ('f64', float(y[model.Y_YAW_RATE]))),
                ('odom', ('odom', t_ns, float(y[model.Y_POS_X])))]

    def applied_inputs(self, k, u):
        return ('applied', [float(k)] + [float(v) for v in u])

    def clock(self, t_ns):
        return ('clock', t_ns)

    def command(self, name, value):
        return ('cmd', name, value)

    def diagnostics(self, t_ns, name, level, message, values):
        return ('diag', t_ns, level, message, dict(values))

    def serialize(self, msg):
        return repr(msg).encode()


def make(p=P, **kw):
    frames = []
    s = Session(p, on_frame=lambda k, t, y, u: frames.append((k, t, y.copy(), u.copy())), **kw)
    return s, frames


def test_publish_decimation_and_stamps():
    s, frames = make()
    assert s.decimation == 10 and s.h_ns == 1_000_000
    s.run_to(100)
    assert [f[0] for f in frames] == list(range(0, 101, 10))
    assert [f[1] for f in frames] == [k * 1_000_000 for k in range(0, 101, 10)]
    assert s.k == 100 and s.next_publish_step() == 110


@pytest.mark.parametrize('name,value', [
    ('steering_wheel_angle_cmd', math.nan), ('steering_wheel_angle_cmd', math.inf),
    ('steering_wheel_torque_cmd', -math.inf), ('rear_steer_angle_cmd', math.nan),
    ('speed_cmd', -0.1), ('speed_cmd', 100.5), ('speed_cmd', 'fast'),
    ('disturbance', (math.nan, 0.0)),
    ('disturbance', (0.0, 2e5)), ('steering_wheel_torque_cmd', True)])
def test_bad_commands_never_reach_the_state(name, value):
    s, _ = make()
    s.run_to(50)
    u_before, x_before = s.u.copy(), s.x.copy()
    reason = s.submit(name, value)
    assert reason and '\n' not in reason and name.split('_cmd')[0].split('_')[0] in reason
    s.run_to(100)
    assert np.array_equal(s.u, u_before)
    assert np.all(np.isfinite(s.x))
    assert s.rejected[name] == 1 and s.rejected_total == 1 and s.last_rejection == reason
    level, message, values = s.diagnostics()
    assert level >= 1 and 'rejected' in message
    assert dict(values)[f'rejected.{name}'] == '1'
    del x_before


def test_limits_come_from_parameters():
    # finite commands beyond the limit saturate at it, counted, never rejected
    s, _ = make(P.replace(**{'steering.max_wheel_angle': 1.0, 'steering.max_wheel_torque': 5.0}))
    assert s.submit('steering_wheel_angle_cmd', 1.0) is None and s.saturated[
        'steering_wheel_angle_cmd'] == 0
    assert s.submit('steering_wheel_angle_cmd', 1.01) is None
    s.run_to(10)
    assert s.u[model.U_SW_ANGLE] == 1.0 and s.saturated['steering_wheel_angle_cmd'] == 1
    assert 'steering.max_wheel_angle' in s.last_saturation
    assert s.submit('steering_wheel_torque_cmd', -5.0) is None
    assert s.submit('steering_wheel_torque_cmd', -5.5) is None
    s.run_to(20)
    assert s.u[model.U_SW_TORQUE] == -5.0 and 'steering.max_wheel_torque' in s.last_saturation
    assert s.submit('rear_steer_angle_cmd', 0.3) is None
    s.run_to(30)
    assert s.u[model.U_REAR_STEER] == 0.2 and s.rejected_total == 0
    level, message, values = s.diagnostics()
    assert level == 1 and '3 input(s) saturated' in message
    assert dict(values)['saturated_inputs'] == '3'
    level, message, _ = s.diagnostics()
    assert 'saturated' not in message          # reported once per status period


def test_command_applied_at_its_boundary_and_recorded():
    rec = FakeRecorder()
    s, frames = make(codec=FakeCodec(), recorder=rec)
    s.submit('steering_wheel_angle_cmd', 0.1, at_step=25)
    s.submit('speed_cmd', 20.0, at_step=25)
    s.run_to(24)
    assert s.u[model.U_SW_ANGLE] == 0.0
    s.run_to(30)
    assert s.u[model.U_SW_ANGLE] == 0.1 and s.u[model.U_SPEED] == 20.0
    # the state after step 25 reached the commanded angle (the wheel moves within the step)
    assert frames[-1][0] == 30 and frames[-1][2][model.Y_SW_ANGLE] == 0.1
    applied = [r for r in rec.records if r[0] == '/applied_inputs']
    assert [r[3] for r in applied] == [0, 25_000_000]      # the first boundary and the change
    data = eval(applied[1][2].decode())[1]                  # noqa: S307 - FakeCodec repr
    assert data[0] == 25 and data[1 + model.U_SW_ANGLE] == 0.1 and data[1 + model.U_SPEED] == 20
    cmds = [r for r in rec.records if r[0] == '/steering_wheel_angle_cmd']
    assert cmds == [('/steering_wheel_angle_cmd', 'std_msgs/msg/Float64',
                     repr(('cmd', 'steering_wheel_angle_cmd', 0.1)).encode(), 25_000_000)]
    outs = [r[3] for r in rec.records if r[0] == '/yaw_rate']
    assert outs == [k * 1_000_000 for k in range(0, 31, 10)]
    assert rec.metadata[0][0] == 'vehicle_sim'
    meta = rec.metadata[0][1]
    assert meta['start_step'] == '0' and meta['physics_rate_hz'] == '1000.0'
    assert json.loads(meta['initial_state'])[model.X_SPEED] == pytest.approx(80 / 3.6)
    reloaded = params.from_flat(params.flat_from_yaml_text(meta['params_yaml']))
    assert reloaded == P


def test_latest_command_wins_and_mode_follows():
    s, _ = make()
    s.submit('steering_wheel_angle_cmd', 0.1)
    s.submit('steering_wheel_torque_cmd', 2.0)
    s.run_to(1)
    assert s.u[model.U_MODE] == model.MODE_TORQUE and s.u[model.U_SW_TORQUE] == 2.0
    s.submit('steering_wheel_angle_cmd', 0.2)
    s.run_to(2)
    assert s.u[model.U_MODE] == model.MODE_ANGLE and s.u[model.U_SW_ANGLE] == 0.2


def test_late_command_goes_to_next_boundary():
    s, _ = make()
    s.run_to(40)
    s.submit('steering_wheel_angle_cmd', 0.1, at_step=12)     # arrived "late": apply at 41
    s.run_to(40)
    assert s.u[model.U_SW_ANGLE] == 0.0
    s.run_to(41)
    assert s.u[model.U_SW_ANGLE] == 0.1


def test_block_runs_equal_step_by_step():
    """Running a whole publish period in one model.run call gives the same bits."""
    a, fa = make()
    b, fb = make()
    for s in (a, b):
        s.submit('steering_wheel_angle_cmd', 0.3, at_step=7)
        s.submit('steering_wheel_torque_cmd', 1.0, at_step=333)
    a.run_to(1000)
    for k in range(1, 1001):
        b.run_to(k)
    assert np.array_equal(a.x, b.x)
    assert all(np.array_equal(x[2], y[2]) for x, y in zip(fa, fb))


def test_timeout_release_and_hold():
    p = P.replace(command_timeout=0.05, timeout_action='release')
    s, _ = make(p)
    s.submit('steering_wheel_angle_cmd', 0.2, at_step=10)
    s.run_to(59)
    assert s.u[model.U_MODE] == model.MODE_ANGLE and not s.timed_out
    s.run_to(60)
    assert s.timed_out and s.timeouts == 1
    assert s.u[model.U_MODE] == model.MODE_TORQUE and s.u[model.U_SW_TORQUE] == 0.0
    s.submit('steering_wheel_angle_cmd', 0.1)
    s.run_to(61)
    assert not s.timed_out and s.u[model.U_MODE] == model.MODE_ANGLE
    h, _ = make(P.replace(command_timeout=0.05, timeout_action='hold'))
    h.submit('steering_wheel_angle_cmd', 0.2)
    h.run_to(200)
    assert h.timed_out and h.u[model.U_MODE] == model.MODE_ANGLE and h.u[model.U_SW_ANGLE] == 0.2
    n, _ = make(P.replace(command_timeout=0.0, timeout_action='release'))
    n.submit('steering_wheel_angle_cmd', 0.2)
    n.run_to(5000)
    assert not n.timed_out


def test_param_change_next_step_or_rejected_with_reason():
    rec = FakeRecorder()
    s, frames = make(codec=FakeCodec(), recorder=rec)
    s.run_to(100)
    assert s.set_params({'vehicle.mass': 1800}) is None
    assert s.params.vehicle.mass == 1700.0          # not yet: at the next boundary
    s.run_to(101)
    assert s.params.vehicle.mass == 1800.0
    assert s.sim.P[model.P_MASS] == 1800.0
    assert rec.metadata[-1][0] == 'vehicle_sim.params_change'
    assert rec.metadata[-1][1]['step'] == '101'
    assert 'mass: 1800.0' in rec.metadata[-1][1]['params_yaml']
    for bad, word in [({'vehicle.mass': -1.0}, 'vehicle.mass'),
                      ({'steering.model': 'quantum'}, 'steering.model'),
                      ({'steering.caster_trail': 0.0, 'steering.pneumatic_trail': 0.0}, 'trail'),
                      ({'simulation.physics_rate_hz': 500.0}, 'startup'),
                      ({'publish_rate_hz': 300.0}, 'publish_rate_hz'),
                      ({'no.such': 1.0}, 'unknown')]:
        reason = s.set_params(bad)
        assert reason and word in reason and '\n' not in reason
    assert s.params.vehicle.mass == 1800.0 and s.param_changes == 1
    assert s.set_params({'publish_rate_hz': 50.0}) is None
    s.run_to(300)
    assert s.decimation == 20 and [f[0] for f in frames][-2:] == [280, 300]


def test_reset_keeps_time_monotonic():
    rec = FakeRecorder()
    s, frames = make(codec=FakeCodec(), recorder=rec)
    s.submit('steering_wheel_angle_cmd', 0.3)
    s.run_to(2000)
    assert abs(s.x[model.X_YAW_RATE]) > 0.05
    s.request_reset()
    s.run_to(2001)
    assert s.k == 2001 and s.resets == 1
    assert s.u[model.U_SW_ANGLE] == 0.0 and abs(s.x[model.X_YAW_RATE]) < 1e-12
    assert rec.metadata[-1][0] == 'vehicle_sim.reset' and rec.metadata[-1][1]['step'] == '2001'
    times = [r[3] for r in rec.records]
    assert times == sorted(times)
    applied = [r[3] for r in rec.records if r[0] == '/applied_inputs']
    assert applied[-1] == 2_001_000_000


def test_recorder_failure_keeps_simulating():
    rec = FakeRecorder(fail_after=5)
    s, frames = make(codec=FakeCodec(), recorder=rec)
    s.run_to(1000)
    assert s.k == 1000 and len(frames) == 101
    assert s.recorder is None and 'disk full' in s.recorder_error
    level, message, values = s.diagnostics()
    assert level == 2 and 'disk full' in message and dict(values)['recording'] == 'false'
    rec2 = FakeRecorder()
    s2, _ = make(codec=FakeCodec(), recorder=rec2)
    rec2.error = 'cannot write: no space left'
    s2.run_to(100)
    assert s2.recorder_error == 'recording stopped: cannot write: no space left'   # worded once


def test_publish_callback_gets_bytes_when_recording():
    got = []
    s = Session(P, codec=FakeCodec(), recorder=FakeRecorder(),
                publish=lambda name, m: got.append((name, m)))
    s.run_to(10)
    names = [n for n, _ in got]
    # /clock first at a publish boundary (a use_sim_time node's clock reaches t_k first)
    assert names == ['applied_inputs', 'clock', 'yaw_rate', 'odom', 'clock', 'yaw_rate', 'odom']
    assert isinstance(got[2][1], bytes) and got[1][1] == ('clock', 0)
    got.clear()
    s = Session(P.replace(publish_clock=False), codec=FakeCodec(),
                publish=lambda name, m: got.append((name, m)))
    s.run_to(0)
    assert [n for n, _ in got] == ['applied_inputs', 'yaw_rate', 'odom']
    assert got[1][1] == ('f64', 0.0)


def test_diagnostics_message():
    got = []
    s = Session(P, codec=FakeCodec(), publish=lambda name, m: got.append((name, m)))
    s.run_to(500)
    s.publish_diagnostics({'real_time_factor': '1.0000'})
    name, (_, t_ns, level, message, values) = got[-1]
    assert name == 'diagnostics' and t_ns == 500_000_000 and level == 0 and message == 'ok'
    for key in ('sim_time_s', 'rejected_inputs', 'status', 'mode', 'recorder_error',
                'real_time_factor', 'command_timed_out'):
        assert key in values


def test_invalid_rates_rejected():
    with pytest.raises(params.ParameterError, match='publish_rate_hz'):
        decimation_of(P.replace(publish_rate_hz=300.0))
    with pytest.raises(params.ParameterError, match='physics_rate_hz'):
        Session(P.replace(**{'simulation.physics_rate_hz': 999.0}))


def test_params_yaml_is_a_ros_params_file():
    text = params_yaml(params.load(str(CONFIG / 'complex.yaml')))
    doc = yaml.safe_load(text)
    assert 'ros__parameters' in doc['vehicle_sim']
    assert params.from_flat(params.flat_from_yaml_text(text)) == \
        params.load(str(CONFIG / 'complex.yaml'))


@pytest.mark.parametrize('config', ['default.yaml', 'analytic.yaml'])
def test_steady_state_closed_forms_offline(config):
    p = params.load(str(CONFIG / config))
    v = 80 / 3.6
    s, frames = make(p)
    s.submit('steering_wheel_angle_cmd', math.radians(30))
    s.run_to(8000)
    y = frames[-1][2]
    yaw_rate, beta, _, torque = steady_state(p, v, sw_angle=math.radians(30))
    assert close(y[model.Y_YAW_RATE], yaw_rate)
    assert close(y[model.Y_SIDESLIP], beta)
    assert close(y[model.Y_SW_TORQUE], torque)


def test_outputs_are_stamped_with_the_time_of_their_own_state(tmp_path):
    """A steering-wheel angle command applied at the boundary t_c = 0.5 s moves the wheel
    within the next physics step (angle mode: the wheel follows its command over one step h),
    so the output stamped t_c still shows 0 rad and the next one, t_c + 10 ms at 100 Hz, the
    command. Every output of a frame carries that frame's stamp; the first frame is t = 0.
    A stamp off by one publish period either way breaks the first or the second equality."""
    from vehicle_sim.bags.reader import BagReader
    from vehicle_sim.ros.messages import Codec
    from vehicle_sim.bags.writer import Recorder
    p = params.load(str(CONFIG / 'default.yaml'))
    assert decimation_of(p) == 10 and p.simulation.physics_rate_hz == 1000.0
    rec = Recorder(str(tmp_path / 'bag'))
    s = Session(p, codec=Codec(), recorder=rec)
    assert s.submit('steering_wheel_angle_cmd', 0.1, at_step=500) is None
    s.run_to(1000)
    s.close()
    rec.close()
    with BagReader(str(tmp_path / 'bag')) as bag:
        data = bag.tables(['/steering_wheel_angle', '/odom', '/yaw_rate'])
    sw = data['/steering_wheel_angle']
    t = np.asarray(sw.times, dtype=np.int64)
    angle = np.asarray(sw.columns['data'])
    assert t[0] == 0 and np.all(np.diff(t) == 10_000_000)
    i = int(np.nonzero(t == 500_000_000)[0][0])
    assert angle[i] == 0.0 and angle[i + 1] == 0.1
    odom = data['/odom']
    stamps = (np.asarray(odom.columns['header.stamp.sec'], dtype=np.int64) * 10**9
              + np.asarray(odom.columns['header.stamp.nanosec'], dtype=np.int64))
    assert np.array_equal(stamps, np.asarray(odom.times, dtype=np.int64))
    assert np.array_equal(np.asarray(odom.times), t)
    assert np.array_equal(np.asarray(data['/yaw_rate'].times), t)
