"""A bag that is still being recorded is detected and left alone.

Expected (from the issue): `vehicle_sim_bag recover` on a live bag refuses with one line and
does not touch its files; `info` says "being recorded" instead of suggesting recover; once the
recorder is gone (closed, or SIGKILLed: the kernel drops its flock) recover works as before.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest

from helpers_bag import F64, cdr_float64
from test_bag_cli import run_cli
from test_recorder import PY, ROOT, WRITER
from vehicle_sim.bags import lock as bag_lock
from vehicle_sim.bags.reader import BagError, BagReader
from vehicle_sim.bags.writer import Recorder


def _files(bag):
    return {p.name: (p.stat().st_ino, p.stat().st_size) for p in bag.iterdir()
            if p.suffix == '.mcap' or p.name.endswith('.tmp')}


@pytest.mark.slow
def test_live_writer_process_refused_then_recovered_after_sigkill(tmp_path):
    script = tmp_path / 'writer.py'
    script.write_text(WRITER.format(test_dir=str(ROOT / 'test' / 'bags')))
    bag, log = tmp_path / 'live', tmp_path / 'flushed.txt'
    proc = subprocess.Popen([PY, str(script), str(bag), str(log)], cwd=ROOT)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not (log.exists() and len(log.read_text().split()) >= 3):
            time.sleep(0.05)
        assert proc.poll() is None
        before = _files(bag)
        r = run_cli('recover', bag)
        lines = [line for line in r.stderr.splitlines() if line.strip()]
        assert r.returncode == 2 and len(lines) == 1, r.stderr
        assert 'being recorded' in lines[0] and f'process {proc.pid}' in lines[0], lines
        assert r.stdout == ''
        after = _files(bag)
        # same files, same inodes (not replaced); only the live writer made them grow
        assert set(after) == set(before) and all(after[n][0] == before[n][0] for n in before)
        assert not (bag / 'metadata.yaml').exists()
        r = run_cli('info', bag)
        assert r.returncode == 2 and 'being recorded' in r.stderr and 'recover' not in r.stderr
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    # the lock file is left behind, but nobody holds it any more
    assert (bag / bag_lock.LOCK_NAME).exists() and bag_lock.holder(str(bag)) is None
    r = run_cli('info', bag)
    assert r.returncode == 2 and 'recover' in r.stderr          # killed: recover is the advice
    r = run_cli('recover', bag)
    assert r.returncode == 0, r.stderr
    assert not (bag / bag_lock.LOCK_NAME).exists()
    with BagReader(str(bag)) as b:
        assert b.message_count > 0


def test_recorder_holds_the_lock_until_close(tmp_path):
    rec = Recorder(str(tmp_path / 'b'), fsync=False)
    rec.write('/a', F64, cdr_float64(1.0), 0)
    assert bag_lock.holder(str(tmp_path / 'b')) == f'process {os.getpid()}'
    with pytest.raises(BagError, match='being recorded'):
        BagReader(str(tmp_path / 'b'))
    with pytest.raises(BagError, match='being recorded'):       # a single file of the bag too
        BagReader(str(tmp_path / 'b' / 'b_0.mcap'))
    second = Recorder(str(tmp_path / 'b'), fsync=False)           # cannot write into it either
    assert second.error and 'already holds a bag' in second.error
    assert bag_lock.holder(str(tmp_path / 'b')) == f'process {os.getpid()}'   # still locked
    rec.close()
    assert not (tmp_path / 'b' / bag_lock.LOCK_NAME).exists()
    with BagReader(str(tmp_path / 'b')) as b:
        assert b.message_count == 1
