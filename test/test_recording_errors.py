"""An unusable recording target or a full disk is never silent.

Expected behaviour (from the issue, not from the code): a bad target at start-up ends the node
with exit code 2 and one line naming it, unless record_failure_action is continue; then, and for
any failure while running, the node logs one ERROR (console and /rosout) and every /diagnostics
status is ERROR with the reason, worded once ('recording stopped:' not doubled).
"""
from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import threading

import pytest

from conftest import CONFIG, wait_for

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from test_node import overrides  # noqa: E402
from test_recorder import _FillingDisk  # noqa: E402
from vehicle_sim.ros.node import RecordingError, VehicleSimNode  # noqa: E402
from vehicle_sim.bags.writer import Recorder  # noqa: E402

EXE = pathlib.Path(sys.executable).parent / 'vehicle_sim_node'
ERROR = 40        # rcl_interfaces/msg/Log level ERROR
DIAG_ERROR = b'\x02'


def _existing_bag(tmp_path) -> pathlib.Path:
    rec = Recorder(str(tmp_path / 'taken'), fsync=False)
    rec.write_metadata('x', {'a': 'b'})
    rec.close()
    return tmp_path / 'taken'


def _targets(tmp_path):
    ro = tmp_path / 'readonly'
    ro.mkdir()
    ro.chmod(0o500)
    cases = [('proc', {'record_dir': '/proc/nope', 'bag_name': 'run'}, '/proc/nope')]
    if os.geteuid() != 0:       # root writes into a 0500 directory anyway
        cases.append(('readonly', {'record_dir': str(ro), 'bag_name': 'run'}, str(ro)))
    bag = _existing_bag(tmp_path)
    cases.append(('existing', {'record_dir': str(tmp_path), 'bag_name': 'taken'}, str(bag)))
    return cases


def test_bad_target_at_startup_raises_one_line(ros, tmp_path):
    for name, extra, where in _targets(tmp_path):
        with pytest.raises(RecordingError) as info:
            VehicleSimNode(context=ros.context,
                           parameter_overrides=overrides(record=True, **extra))
        text = str(info.value)
        assert where in text and '\n' not in text and 'record_failure_action' in text, name


def test_refused_start_leaves_no_node_behind(ros, tmp_path):
    """A refused start destroys the half-built node at once. Before, it lived until garbage
    collection (here: as long as the exception is kept), stayed in the graph, and its late
    destruction unregistered the /rosout logger a later 'vehicle_sim' in the same
    process was using (that node's ERROR then never reached /rosout)."""
    probe = ros.probe('probe_refused', {})
    with pytest.raises(RecordingError) as info:
        VehicleSimNode(context=ros.context, parameter_overrides=overrides(
            record=True, record_dir='/proc/nope', bag_name='run'))
    assert info.value is not None           # the exception (and its traceback) still alive
    wait_for(lambda: ('vehicle_sim', '/') not in probe.node.get_node_names_and_namespaces(),
             10, "the refused node's graph entry to go")


@pytest.mark.skipif(not EXE.exists(), reason='vehicle_sim_node not installed')
def test_bad_target_at_startup_exits_2_with_one_line(tmp_path):
    procs = []
    for name, extra, where in _targets(tmp_path):
        args = [f'{k}:={v}' for k, v in extra.items()]
        cmd = [str(EXE), '--ros-args', '--params-file', str(CONFIG / 'default.yaml'),
               '-p', 'record:=true', *sum((['-p', a] for a in args), [])]
        procs.append((name, where, subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                                    stderr=subprocess.PIPE, text=True)))
    for name, where, proc in procs:
        out, err = proc.communicate(timeout=60)
        lines = [line for line in err.splitlines() if line.strip()]
        assert proc.returncode == 2, (name, err)
        assert len(lines) == 1 and lines[0].startswith('vehicle_sim_node: error: '), (name, err)
        assert where in lines[0] and 'recording to' not in out + err, (name, err)


def _diag(probe):
    d = probe.last.get('/diagnostics')
    return d.status[0] if d is not None and d.status else None


def _errors(probe, node_name='vehicle_sim'):
    return [m for m in probe.history['/rosout'] if m.level == ERROR and m.name == node_name]


def test_bad_target_with_continue_is_error_in_log_and_every_status(ros, tmp_path):
    node = VehicleSimNode(context=ros.context, parameter_overrides=overrides(
        record=True, record_dir='/proc/nope', bag_name='run', record_failure_action='continue'))
    ros.add(node)
    probe = ros.probe('probe_rec_err', {'/diagnostics': DiagnosticArray, '/clock': Clock})
    try:
        node.start()
        wait_for(lambda: probe.count['/diagnostics'] >= 3, 30)
        st = _diag(probe)
        values = {kv.key: kv.value for kv in st.values}
        assert st.level == DIAG_ERROR and '/proc/nope' in st.message, st
        assert '/proc/nope' in values['recorder_error'] and values['recording'] == 'false'
        assert st.message.count('recording stopped') == 1
    finally:
        node.stop()
        ros.remove(node)
        ros.remove(probe.node)


def test_full_disk_logged_once_at_error_and_worded_once(ros, tmp_path, monkeypatch):
    full = threading.Event()
    monkeypatch.setattr(Recorder, '_open', staticmethod(lambda path: _FillingDisk(path, full)))
    # the probe listens on /rosout before the node exists, so it sees the node's ERROR
    probe = ros.probe('probe_full', {'/diagnostics': DiagnosticArray, '/rosout': Log},
                      depth=100)
    probe.keep_history.add('/rosout')
    node = VehicleSimNode(context=ros.context, parameter_overrides=overrides(
        record=True, record_dir=str(tmp_path), bag_name='run', bag_chunk_duration=0.05))
    ros.add(node)
    try:
        node.start()
        wait_for(lambda: probe.count['/diagnostics'] >= 1, 30)
        assert _diag(probe).level != DIAG_ERROR
        full.set()
        wait_for(lambda: (_diag(probe) is not None and _diag(probe).level == DIAG_ERROR), 30)
        n = probe.count['/diagnostics']
        wait_for(lambda: probe.count['/diagnostics'] >= n + 2, 30)   # it stays ERROR
        st = _diag(probe)
        assert st.level == DIAG_ERROR and 'No space left on device' in st.message
        assert st.message.count('recording stopped') == 1, st.message
        wait_for(lambda: _errors(probe), 10)
        errors = _errors(probe)
        assert len(errors) == 1 and 'No space left on device' in errors[0].msg, errors
        assert errors[0].msg.count('recording stopped') == 1
    finally:
        node.stop()
        ros.remove(node)
        ros.remove(probe.node)
