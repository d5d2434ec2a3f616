"""simulation.realtime_priority: SCHED_FIFO for the node's threads, memory locked, or a clear
one-line warning and normal scheduling where the system does not permit it.

What the kernel did is read back from the kernel (sched_getscheduler, /proc/<pid>/task/*/sched),
not from vehicle_sim's own status.
"""
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXE = pathlib.Path(sys.executable).parent / 'vehicle_sim_node'

pytestmark = pytest.mark.skipif(not hasattr(os, 'sched_setscheduler'), reason='not Linux')

PROBE = r'''
import json, os, threading
from vehicle_sim.ros import pacing as realtime
out = {}
ready, done = threading.Event(), threading.Event()
def other():                      # a thread that exists before enter(): switched too
    ready.set(); done.wait()
    out['other_policy'] = os.sched_getscheduler(0)
t = threading.Thread(target=other); t.start(); ready.wait()
active, status = realtime.enter(7)
out.update(active=active, status=status, policy=os.sched_getscheduler(0),
           priority=os.sched_getparam(0).sched_priority)
done.set(); t.join()
realtime.leave()
out['policy_after'] = os.sched_getscheduler(0)
print(json.dumps(out))
'''


def test_enter_switches_every_thread_and_leave_switches_back():
    # a subprocess: mlockall(MCL_FUTURE) would lock all of pytest's memory for the session
    out = json.loads(subprocess.run([sys.executable, '-c', PROBE], capture_output=True,
                                    text=True, check=True, timeout=120).stdout)
    assert out['policy_after'] == os.SCHED_OTHER
    if out['active']:
        assert (out['policy'], out['priority']) == (os.SCHED_FIFO, 7)
        assert out['other_policy'] == os.SCHED_FIFO
        assert out['status'].startswith('SCHED_FIFO priority 7')
    else:   # not permitted here: normal scheduling, and a reason in one line
        assert out['policy'] == os.SCHED_OTHER
        assert '\n' not in out['status'] and 'normal scheduling' in out['status']


def thread_policies(pid: int) -> list[int]:
    out = []
    for task in pathlib.Path(f'/proc/{pid}/task').iterdir():
        try:
            text = (task / 'sched').read_text()
        except OSError:
            continue
        for line in text.splitlines():
            if line.startswith('policy'):
                out.append(int(line.split(':')[1]))
    return out


def test_node_runs_sched_fifo_where_permitted():
    permitted = json.loads(subprocess.run([sys.executable, '-c', PROBE], capture_output=True,
                                          text=True, check=True, timeout=120).stdout)['active']
    proc = subprocess.Popen([str(EXE), '--ros-args', '--params-file',
                             str(ROOT / 'config' / 'default.yaml'), '-p',
                             'simulation.realtime_priority:=10'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        policies = []
        while time.monotonic() < deadline and proc.poll() is None:
            policies = thread_policies(proc.pid)
            if os.SCHED_FIFO in policies:
                break
            time.sleep(0.2)
        time.sleep(1.0)
        policies = thread_policies(proc.pid)
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    if permitted:
        assert set(policies) == {os.SCHED_FIFO}, policies         # every thread
        assert 'simulation.realtime_priority: SCHED_FIFO priority 10' in err
    else:
        assert os.SCHED_FIFO not in policies
        assert 'normal scheduling' in err


def test_priority_must_be_whole():
    proc = subprocess.run([str(EXE), '--ros-args', '--params-file',
                           str(ROOT / 'config' / 'default.yaml'), '-p',
                           'simulation.realtime_priority:=10.5'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1] == (
        "vehicle_sim_node: error: parameter 'simulation.realtime_priority' = 10.5 must be a "
        'whole number')
