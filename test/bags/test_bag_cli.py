"""vehicle_sim_bag commands: info, export, recover, clean errors, play and record over DDS."""
from __future__ import annotations

import csv
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import threading

import pytest

from conftest import wait_for
from helpers_bag import F64, cdr_float64, simulated_bag
from vehicle_sim.bags.cli import main
from vehicle_sim.bags.reader import BagReader
from vehicle_sim.bags.writer import Recorder

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(sys.executable).parent


EXE = BIN / 'vehicle_sim_bag'


def run_cli(*args, timeout=120):
    """The installed vehicle_sim_bag executable (the module if it is not installed)."""
    cmd = [str(EXE)] if EXE.exists() else [sys.executable, '-m', 'vehicle_sim.bags.cli']
    return subprocess.run(cmd + [str(a) for a in args], capture_output=True, text=True,
                          cwd=ROOT, timeout=timeout)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('cli') / 'run'
    info = simulated_bag(str(path), seconds=2.0)
    return path, info


def test_info(bag, capsys):
    path, info = bag
    assert main(['info', str(path)]) == 0
    out = capsys.readouterr().out
    assert 'duration:  2.000 s' in out
    assert f'messages:  {info["messages"]}' in out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith('/yaw_rate '))
    assert 'std_msgs/msg/Float64' in line and ' 201 ' in line and '100.0 Hz' in line
    assert 'steering.model=simple' in out and 'vehicle.mass=1700' in out
    assert 'physics rate 1000.0 Hz' in out


def test_info_of_a_non_vehicle_sim_bag(tmp_path, capsys):
    rec = Recorder(str(tmp_path / 'g'))
    rec.write('/chatter', F64, cdr_float64(1.0), 5)
    rec.close()
    assert main(['info', str(tmp_path / 'g')]) == 0
    assert 'not a vehicle_sim bag' in capsys.readouterr().out


def test_export_csv(bag, tmp_path):
    path, info = bag
    r = run_cli('export', path, '--csv', tmp_path / 'csv')
    assert r.returncode == 0, r.stderr
    with open(tmp_path / 'csv' / 'yaw_rate.csv', newline='') as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 201
    assert [float(r['data']) for r in rows] == info['outputs']['yaw_rate'].tolist()
    assert rows[10]['log_time_ns'] == '100000000' and float(rows[10]['time_s']) == 0.1
    with open(tmp_path / 'csv' / 'applied_inputs.csv', newline='') as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]['k'] == '0' and float(rows[0]['speed']) == 22.0
    assert {'mode', 'steering_wheel_angle', 'steering_wheel_torque', 'yaw_moment'} <= set(rows[0])
    # --topics selects, with or without the leading slash
    r = run_cli('export', path, '--csv', tmp_path / 'one', '--topics', 'sideslip_angle')
    assert r.returncode == 0 and os.listdir(tmp_path / 'one') == ['sideslip_angle.csv']


# ----------------------------------------------------------------- clean errors

def _one_line_error(r):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in r.stderr, r.stderr
    assert lines[0].startswith('vehicle_sim_bag ')
    return lines[0]


@pytest.mark.slow
def test_clean_errors_for_missing_corrupt_truncated_and_foreign_files(bag, tmp_path, capsys):
    path, _ = bag
    mcap = path / 'run_0.mcap'
    data = mcap.read_bytes()
    cases = {}
    cases['missing'] = tmp_path / 'nope'
    (tmp_path / 'empty.mcap').write_bytes(b'')
    cases['empty'] = tmp_path / 'empty.mcap'
    (tmp_path / 'text.mcap').write_text('hello, not a bag\n' * 10)
    cases['not mcap'] = tmp_path / 'text.mcap'
    (tmp_path / 'half.mcap').write_bytes(data[:len(data) // 2])
    cases['truncated'] = tmp_path / 'half.mcap'
    (tmp_path / 'nofooter.mcap').write_bytes(data[:-5])
    cases['cut footer'] = tmp_path / 'nofooter.mcap'
    # flip bytes inside the first chunk's compressed payload
    from vehicle_sim.bags.reader import McapFile
    f = McapFile(str(mcap))
    c = f.chunks[0]
    f.close()
    bad = bytearray(data)
    mid = c.offset + c.length // 2
    bad[mid:mid + 16] = bytes(16)
    (tmp_path / 'corrupt.mcap').write_bytes(bytes(bad))
    cases['corrupt chunk'] = tmp_path / 'corrupt.mcap'
    bad = bytearray(data)
    bad[-30:-22] = (10**12).to_bytes(8, 'little')     # summary offset beyond the file
    (tmp_path / 'badsummary.mcap').write_bytes(bytes(bad))
    cases['bad summary offset'] = tmp_path / 'badsummary.mcap'
    (tmp_path / 'emptydir').mkdir()
    cases['dir without bag'] = tmp_path / 'emptydir'
    d = tmp_path / 'badmeta'
    shutil.copytree(path, d)
    (d / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    cases['bad metadata.yaml'] = d
    d = tmp_path / 'lostfile'
    shutil.copytree(path, d)
    (d / 'run_0.mcap').unlink()
    cases['file listed in metadata.yaml missing'] = d
    for name, p in cases.items():
        for cmd in (['info', p], ['check', p], ['export', p, '--csv', tmp_path / 'x']):
            code = main([str(a) for a in cmd])       # in-process: an escaping exception fails
            out = capsys.readouterr()
            line = _one_line_error(subprocess.CompletedProcess(cmd, code, out.out, out.err))
            assert str(p) in line, (name, line)
    # the installed executable, as a user runs it
    assert 'recover' in _one_line_error(run_cli('check', tmp_path / 'half.mcap'))
    assert 'no such file' in _one_line_error(run_cli('info', tmp_path / 'nope'))


# ----------------------------------------------------------------- recover

@pytest.mark.slow
def test_recover_command_on_an_unfinished_bag(tmp_path):
    """A writer that never closed: complete chunks come back, metadata.yaml is written."""
    bag = tmp_path / 'unfinished'
    rec = Recorder(str(bag), chunk_size=2048, fsync=False)
    rec.write_metadata('vehicle_sim', {'a': '1'})
    for i in range(2000):
        rec.write('/a', F64, cdr_float64(float(i)), i * 1_000_000)
    w = rec._writer
    w.drain()                          # the closed chunks are in the file
    flushed = w.message_count          # messages in closed chunks (the open one is lost)
    assert 0 < flushed < 2000
    rec._writer._fh.close()        # as if killed: no summary, no metadata.yaml
    rec._writer = None
    os.close(rec._lock_fd)         # the kernel drops a killed process's lock (the file stays)
    rec._lock_fd = None
    assert not (bag / 'metadata.yaml').exists()
    r = run_cli('check', bag)
    assert 'recover' in _one_line_error(r)
    r = run_cli('recover', bag)
    assert r.returncode == 0, r.stderr
    assert 'rewritten' in r.stdout and 'metadata.yaml: written' in r.stdout
    with BagReader(str(bag)) as b:
        assert b.message_count == flushed
        vals = b.tables(['/a'])['/a'].columns['data'].tolist()
    assert vals == [float(i) for i in range(flushed)]
    r = run_cli('info', bag)
    assert r.returncode == 0 and f'messages:  {flushed}' in r.stdout


# ----------------------------------------------------------------- play and record over DDS

rclpy = None


def _need_ros():
    global rclpy
    rclpy = pytest.importorskip('rclpy')


def test_play_republishes_in_time_with_remap_and_clock(bag, ros):
    _need_ros()
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64
    path, info = bag
    probe = ros.probe('play_probe', {'/replayed_yaw_rate': Float64, '/clock': Clock}, depth=1000)
    probe.keep_history |= {'/replayed_yaw_rate', '/clock'}
    r = run_cli('play', path, '--rate', '2', '--topics', 'yaw_rate', '--clock', '50',
                '--remap', 'yaw_rate:=replayed_yaw_rate', '--wait-for-subscribers', '20',
                '--delay', '1.0', timeout=60)
    assert r.returncode == 0, r.stderr
    assert 'published 201 messages' in r.stderr
    wait_for(lambda: probe.count['/replayed_yaw_rate'] >= 201, 10)
    got = [m.data for m in probe.history['/replayed_yaw_rate']]
    assert got == info['outputs']['yaw_rate'].tolist()
    # the clock follows the bag's time, not the wall's: 2 s of bag at 50 Hz of /clock (how
    # fast --rate 2 plays is wall time: bench/bag.py prints it)
    clocks = [c.clock.sec + c.clock.nanosec * 1e-9 for c in probe.history['/clock']]
    assert clocks and clocks == sorted(clocks) and clocks[-1] == pytest.approx(2.0, abs=0.05)
    ros.remove(probe.node)


def test_record_subscribes_raw_and_writes_the_same_format(tmp_path, ros):
    _need_ros()
    from std_msgs.msg import Float64
    from vehicle_sim import msg_definitions
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile
    out = tmp_path / 'rec'
    proc = subprocess.Popen([sys.executable, '-m', 'vehicle_sim.bags.cli', 'record', '-o',
                             str(out), '/rec_test', 'rec_other'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    lines = []
    subscribed = threading.Event()

    def read_stderr():
        for line in proc.stderr:
            lines.append(line)
            if line.startswith('record: subscribed to /rec_test'):
                subscribed.set()
    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    node = rclpy.create_node('rec_pub', context=ros.context)
    ros.add(node)
    # reliable (the default) with room for all 100 messages: none leaves the history unacknowledged
    pub = node.create_publisher(Float64, '/rec_test', QoSProfile(depth=100))
    try:
        # the recorder subscribes once it saw this publisher, so its reader is matched to it from
        # the start; publish once this writer is matched to that reader too (not a graph count)
        assert subscribed.wait(20), 'recorder never subscribed'
        wait_for(lambda: pub.get_subscription_count() > 0, 20, 'the recorder matched')
        for i in range(100):
            pub.publish(Float64(data=i * 0.5))
        # every message reached the recorder before it is stopped (it writes what it received)
        assert pub.wait_for_all_acked(Duration(seconds=20)), 'recorder did not acknowledge'
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=20)
        reader.join(timeout=20)
        ros.remove(node)
    err = ''.join(lines)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err
    with BagReader(str(out)) as b:
        t = b.topics['/rec_test']
        assert t.type == 'std_msgs/msg/Float64' and t.count == 100
        assert t.type_hash == msg_definitions.type_hash('std_msgs/msg/Float64')
        assert 'reliability: reliable' in t.offered_qos_profiles
        tab = b.tables(['/rec_test'])['/rec_test']
        assert tab.columns['data'].tolist() == [i * 0.5 for i in range(100)]
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([out], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        vals = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    assert vals == [i * 0.5 for i in range(100)]
    assert 'never saw a publisher on /rec_other' in err


NODE = BIN / 'vehicle_sim_node'
MANEUVER = BIN / 'vehicle_sim_maneuver'


@pytest.mark.skipif(not NODE.exists() or not MANEUVER.exists(), reason='executables missing')
def test_commands_played_into_a_fresh_simulator_reproduce_the_outputs(tmp_path, ros):
    """Offline step steer -> bag; play its command stream into a live node that records;
    the live run reaches the same steady state and its own bag checks exactly."""
    _need_ros()
    params_file = ROOT / 'config' / 'default.yaml'
    r = subprocess.run([str(MANEUVER), 'step_steer', '--amplitude-deg', '20', '--speed-kmh',
                        '80', '--start-time', '0.5', '--duration', '4', '--offline', '--params',
                        str(params_file), '-o', str(tmp_path / 'offline')],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    node = subprocess.Popen([str(NODE), '--ros-args', '--params-file', str(params_file),
                             '-p', 'command_timeout:=0.0', '-p', 'record:=true',
                             '-p', f'record_dir:={tmp_path}', '-p', 'bag_name:=live'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64
    probe = ros.probe('live_probe', {'/steering_wheel_angle': Float64, '/clock': Clock})
    try:
        # play waits for the node's command subscriptions (--wait-for-subscribers), so no sleep
        # for the node to come up
        p = run_cli('play', tmp_path / 'offline', '--topics', 'speed_cmd',
                    'steering_wheel_angle_cmd', '--wait-for-subscribers', '20', '--delay', '1',
                    timeout=60)
        assert p.returncode == 0, p.stderr
        with BagReader(str(tmp_path / 'offline')) as off:
            last = off.tables(['/steering_wheel_angle_cmd'])[
                '/steering_wheel_angle_cmd'].columns['data'][-1]

        def sim_time():
            c = probe.last.get('/clock')
            return c.clock.sec + c.clock.nanosec * 1e-9 if c else -1.0
        # the last command applied, then 3 s of simulation time for the steady state (the
        # slowest wheel-held mode at 80 km/h decays at 9.2 1/s: e^-27 after 3 s)
        wait_for(lambda: probe.last.get('/steering_wheel_angle') is not None
                 and probe.last['/steering_wheel_angle'].data == last, 30)
        t_applied = sim_time()
        wait_for(lambda: sim_time() >= t_applied + 3.0, 30)
        ros.remove(probe.node)
    finally:
        node.send_signal(signal.SIGINT)
        _, err = node.communicate(timeout=20)
    assert node.returncode == 0, err
    with BagReader(str(tmp_path / 'offline')) as off, BagReader(str(tmp_path / 'live')) as live:
        want = off.tables(['/steering_wheel_angle_cmd'])['/steering_wheel_angle_cmd']
        got = live.tables(['/steering_wheel_angle_cmd'])['/steering_wheel_angle_cmd']
        # the commands arrived in order with their values (the node's command QoS is depth 10,
        # so a loaded machine may drop some of the 100 Hz ramp; the steady state does not care)
        sent, seen = want.columns['data'].tolist(), got.columns['data'].tolist()
        it = iter(sent)
        assert all(v in it for v in seen), 'not an ordered subsequence'
        assert seen[-1] == sent[-1] and len(seen) >= len(sent) // 2
        y_off = off.tables(['/yaw_rate'])['/yaw_rate'].columns['data'][-1]
        y_live = live.tables(['/yaw_rate'])['/yaw_rate'].columns['data'][-1]
    assert y_live == pytest.approx(y_off, rel=1e-6)
    c = run_cli('check', tmp_path / 'live')
    assert c.returncode == 0, c.stdout + c.stderr


def test_export_of_messages_whose_layout_varies(tmp_path):
    """/diagnostics messages differ in size (their strings): decoded one by one."""
    ref = ROOT / 'bags' / 'ref_free_control_release'
    r = run_cli('export', ref, '--csv', tmp_path / 'x')
    assert r.returncode == 0, r.stderr
    with open(tmp_path / 'x' / 'diagnostics.csv', newline='') as fh:
        rows = list(csv.DictReader(fh))
    assert rows and rows[0]['status[0].name'] == 'vehicle_sim'
    assert rows[0]['header.stamp.sec'] == '0'
    with BagReader(str(ref)) as b:
        assert len(rows) == b.topics['/diagnostics'].count


@pytest.mark.slow
def test_randomly_damaged_files_give_a_result_or_a_one_line_error(bag, tmp_path, capsys):
    import random
    path, _ = bag
    src = (path / 'run_0.mcap').read_bytes()
    rng = random.Random(1234)
    for i in range(60):
        b = bytearray(src)
        kind = i % 3
        if kind == 0:
            for _ in range(rng.randint(1, 8)):
                b[rng.randrange(len(b))] = rng.randrange(256)
        elif kind == 1:
            b = b[:rng.randrange(len(b))]
        else:
            p = rng.randrange(len(b))
            b[p:p + 32] = bytes(rng.randrange(256) for _ in range(32))
        f = tmp_path / f'f{i}.mcap'
        f.write_bytes(bytes(b))
        for cmd in (['info', f], ['check', f], ['recover', f], ['check', f]):
            code = main([str(a) for a in cmd])
            err = capsys.readouterr().err
            assert code in (0, 1, 2), (cmd, code)
            if code == 2:
                assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err, err


def test_bag_layer_loads_no_ros():
    """Every bag command but play and record runs without ROS: importing the bag layer (its
    CLI included) loads neither rclpy nor vehicle_sim.ros; play and record are found by name."""
    code = ('import sys, vehicle_sim.bags.cli, vehicle_sim.bags.check, vehicle_sim.bags.recover\n'
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'"
            " or m.startswith('vehicle_sim.ros')))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '[]'
    import importlib

    from vehicle_sim.bags.cli import ROS_COMMANDS
    assert sorted(ROS_COMMANDS) == ['play', 'record']
    for target in ROS_COMMANDS.values():
        module, func = target.split(':')
        assert callable(getattr(importlib.import_module(module), func))
