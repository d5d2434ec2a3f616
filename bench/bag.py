#!/usr/bin/env python3
"""Bag benchmarks: writer throughput, check time of a long bag, recording overhead in the loop.

    .venv/bin/python bench/bag.py            # the figures of docs/bags.md
    .venv/bin/python bench/bag.py --quick    # smaller sizes, a smoke run

1. Writer throughput (offline): Recorder.write of pre-serialised messages, (a) Float64 only,
   (b) the node's per-frame mix (5 Float64, Odometry, Imu, JointState as vehicle_sim.ros.messages
   serialises them), zstd chunks, fsync per chunk. Target >= 100,000 messages/s.
2. check of a 10-minute bag at 100 Hz: a Session run (1 kHz physics, an input change every 2 s,
   every output topic) written by the Recorder, then `vehicle_sim_bag check` on it, timed in
   process and as the installed command (interpreter start and numba cache load included).
   Target <= 10 s.
3. Recording overhead in the step loop, offline proxy for the live 1 kHz case: a Session at
   1 kHz publishing, once publishing serialised messages only, once also recording them;
   reports the extra CPU time of recording and that every published message is in the bag.
4. play pacing: `vehicle_sim_bag play --rate 2` of a 10 s bag (yaw_rate at 100 Hz), wall time
   from the first to the last message against the ideal 5 s (test_bag_cli checks what is
   played, in bag time; how fast is this figure).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vehicle_sim import model, params as prm  # noqa: E402
from vehicle_sim.bags.writer import Recorder  # noqa: E402


def _frame_messages():
    """(topic, type, cdr) of one publish frame, serialised like the node does."""
    from rclpy.serialization import serialize_message

    from vehicle_sim.ros.messages import Codec
    p = prm.load(str(ROOT / 'config' / 'default.yaml'))
    y = np.linspace(0.1, 2.0, model.NY)
    codec = Codec()
    names = {'odom': '/odom', 'imu': '/imu', 'joint_states': '/steering/joint_states'}
    out = []
    for name, msg in codec.outputs(0, y, np.zeros(model.NU), p):
        out.append((names.get(name, '/' + name), _type_of(msg), serialize_message(msg)))
    return out


def _type_of(msg) -> str:
    mod = type(msg).__module__.split('.')[0]
    return f'{mod}/msg/{type(msg).__name__}'


def recorder_at(rev: str):
    """The Recorder class of vehicle_sim/bags/writer.py (vehicle_sim/recorder.py before the bag
    layer became a subpackage) at git revision rev, loaded as a module of its package, so its
    relative imports resolve to today's modules."""
    import importlib.util
    for path, package in (('vehicle_sim/bags/writer.py', 'vehicle_sim.bags'),
                          ('vehicle_sim/recorder.py', 'vehicle_sim')):
        proc = subprocess.run(['git', '-C', str(ROOT), 'show', f'{rev}:{path}'],
                              capture_output=True, text=True)
        if proc.returncode == 0:
            break
    else:
        raise SystemExit(f'{rev}: no vehicle_sim/bags/writer.py or vehicle_sim/recorder.py')
    name = f'{package}._recorder_' + ''.join(c if c.isalnum() else '_' for c in rev)
    mod = importlib.util.module_from_spec(importlib.util.spec_from_loader(name, loader=None))
    mod.__package__ = package
    exec(compile(proc.stdout, f'{rev}:{path}', 'exec'), mod.__dict__)   # noqa: S102
    sys.modules[name] = mod
    return mod.Recorder


def bench_writer(tmp: str, n_float: int, n_frames: int, recorder=Recorder, label='') -> None:
    from helpers_bag import cdr_float64
    tmp = tempfile.mkdtemp(dir=tmp)
    bag = os.path.join(tmp, 'w_float')
    data = [cdr_float64(i * 0.001) for i in range(1000)]
    rec = recorder(bag)
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(n_float):
        rec.write('/yaw_rate', 'std_msgs/msg/Float64', data[i % 1000], i * 1_000_000)
    rec.close()
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    size = sum(os.path.getsize(f) for f in rec.files)
    print(f'writer{label}, Float64 only:      {n_float / dt:>10,.0f} messages/s wall, '
          f'{n_float / cpu:,.0f} per CPU second ({n_float:,} messages in {dt:.2f} s, '
          f'{size / 2**20:.1f} MiB on disk)')
    try:
        frame = _frame_messages()
    except ImportError:
        print('writer, node frame mix:    skipped (rclpy not available)')
        return
    bag = os.path.join(tmp, 'w_mix')
    rec = recorder(bag)
    t0, c0 = time.perf_counter(), time.process_time()
    n = 0
    for i in range(n_frames):
        t = i * 10_000_000
        for topic, typ, cdr in frame:
            rec.write(topic, typ, cdr, t)
        n += len(frame)
    rec.close()
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    size = sum(os.path.getsize(f) for f in rec.files)
    avg = sum(len(c) for _, _, c in frame) / len(frame)
    print(f'writer{label}, node frame mix:    {n / dt:>10,.0f} messages/s wall, '
          f'{n / cpu:,.0f} per CPU second ({n:,} messages of {avg:.0f} B average in '
          f'{dt:.2f} s, {n * avg / dt / 2**20:.1f} MiB/s in, {size / 2**20:.1f} MiB on disk)')
    assert rec.error is None


def make_long_bag(path: str, minutes: float, rate_hz: float) -> tuple[int, float]:
    """A Session run (all output topics) into a bag; returns (messages, seconds)."""
    from vehicle_sim.ros.messages import Codec
    from vehicle_sim.session import Session
    p = prm.load(str(ROOT / 'config' / 'default.yaml')).replace(publish_rate_hz=rate_hz,
                                                                 command_timeout=0.0)
    rec = Recorder(path)
    s = Session(p, codec=Codec(), recorder=rec)
    rng = np.random.default_rng(7)
    n = int(minutes * 60 * p.simulation.physics_rate_hz)
    every = int(2 * p.simulation.physics_rate_hz)
    t0 = time.perf_counter()
    s.submit('speed_cmd', 22.0, at_step=0)
    for k in range(0, n, every):
        if (k // every) % 7 == 5:
            s.submit('steering_wheel_torque_cmd', float(rng.uniform(-3, 3)), at_step=k)
        else:
            s.submit('steering_wheel_angle_cmd', float(rng.uniform(-0.5, 0.5)), at_step=k)
        s.run_to(min(n, k + every))
    rec.close()
    assert rec.error is None and not s.recorder_error, rec.error or s.recorder_error
    return rec.messages_written, time.perf_counter() - t0


def bench_check(tmp: str, minutes: float, rate_hz: float) -> None:
    from vehicle_sim.bags.check import check
    from vehicle_sim.bags.reader import BagReader
    bag = os.path.join(tmp, 'long')
    try:
        msgs, dt = make_long_bag(bag, minutes, rate_hz)
    except ImportError:
        print('check: skipped (rclpy not available to serialise the messages)')
        return
    size = sum(os.path.getsize(os.path.join(bag, f)) for f in os.listdir(bag))
    print(f'long bag: {minutes:g} min at {rate_hz:g} Hz, {msgs:,} messages, '
          f'{size / 2**20:.1f} MiB, written in {dt:.1f} s')
    t0 = time.perf_counter()
    with BagReader(bag) as b:
        result = check(b)
    dt = time.perf_counter() - t0
    print(f'check, in process:         {dt:6.2f} s  ({len(result.signals)} signals, '
          f'{"identical" if result.ok else "MISMATCH"}, max error '
          f'{max(s.max_error for s in result.signals):.3g})')
    exe = pathlib.Path(sys.executable).parent / 'vehicle_sim_bag'
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'vehicle_sim.bags.cli']
    t0 = time.perf_counter()
    r = subprocess.run(cmd + ['check', bag], capture_output=True, text=True)
    dt = time.perf_counter() - t0
    print(f'check, `vehicle_sim_bag check` command: {dt:6.2f} s wall, exit {r.returncode} '
          f'(target <= 10 s)')


def bench_play(tmp: str, seconds: float, rate: float = 2.0) -> None:
    """Wall time of play --rate over a bag of `seconds` (the pacing test_bag_cli leaves out)."""
    try:
        import rclpy  # noqa: F401
    except ImportError:
        print('play: skipped (rclpy not available)')
        return
    from helpers_bag import simulated_bag
    bag = os.path.join(tmp, 'play')
    simulated_bag(bag, seconds=seconds)
    exe = pathlib.Path(sys.executable).parent / 'vehicle_sim_bag'
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'vehicle_sim.bags.cli']
    t0 = time.perf_counter()
    r = subprocess.run(cmd + ['play', bag, '--rate', f'{rate:g}', '--topics', 'yaw_rate',
                              '--delay', '0'], capture_output=True, text=True)
    dt = time.perf_counter() - t0
    print(f'play --rate {rate:g} of a {seconds:g} s bag: {dt:6.2f} s wall incl. start-up, exit '
          f'{r.returncode} (ideal {seconds / rate:g} s)')


def bench_overhead(tmp: str, seconds: float) -> None:
    """CPU time of a 1 kHz-publishing Session with and without the recorder."""
    try:
        from rclpy.serialization import serialize_message

        from vehicle_sim.ros.messages import Codec
        from vehicle_sim.session import Session
    except ImportError:
        print('recording overhead: skipped (rclpy not available)')
        return
    p = prm.load(str(ROOT / 'config' / 'default.yaml')).replace(publish_rate_hz=1000.0,
                                                                 command_timeout=0.0)
    n = int(seconds * 1000)
    published: dict[str, int] = {}

    def publish(name, msg):          # what rclpy publish costs at least: one serialisation
        published[name] = published.get(name, 0) + 1
        if not isinstance(msg, bytes):
            serialize_message(msg)

    def run(recorder):
        s = Session(p, codec=Codec(), recorder=recorder, publish=publish)
        s.submit('speed_cmd', 22.0, at_step=0)
        s.submit('steering_wheel_angle_cmd', 0.2, at_step=100)
        c0 = time.process_time()
        s.run_to(n)
        return time.process_time() - c0

    run(None)                                   # warm up numba and the codec
    base = min(run(None) for _ in range(2))
    from vehicle_sim.bags.reader import BagReader
    from vehicle_sim.topics import TOPICS
    times = []
    for i in range(2):
        published.clear()
        rec = Recorder(os.path.join(tmp, f'ovh{i}'))
        times.append(run(rec))
        rec.close()
    withrec = min(times)
    with BagReader(os.path.join(tmp, 'ovh1')) as bag:
        lost = {name: n - bag.topics.get(TOPICS[name][0] if TOPICS[name][0].startswith('/')
                                         else '/' + TOPICS[name][0]).count
                for name, n in published.items() if name != 'clock'}
    total = sum(n for name, n in published.items() if name != 'clock')
    print(f'recording overhead, Session publishing at 1 kHz for {seconds:g} s sim time: '
          f'{base:.2f} s CPU without, {withrec:.2f} s with the recorder '
          f'(+{100 * (withrec - base) / base:.1f} % of a loop whose publish only serialises; '
          f'{1e6 * (withrec - base) / total:.2f} us CPU per recorded message); {total:,} '
          f'messages published (/clock aside), {sum(lost.values())} missing from the bag')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--quick', action='store_true', help='small sizes (smoke test)')
    ap.add_argument('--minutes', type=float, default=10.0)
    ap.add_argument('--rate', type=float, default=100.0, help='publish rate of the long bag')
    ap.add_argument('--old', metavar='REV',
                    help='writer only: this tree and the Recorder of git revision REV, '
                         'alternating, --repeat rounds')
    ap.add_argument('--repeat', type=int, default=3, help='rounds of --old')
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / 'test' / 'bags'))
    tmp = tempfile.mkdtemp(prefix='vehicle_sim_bench_')
    try:
        print(f'python {sys.version.split()[0]}, {os.cpu_count()} cores, bench/bag.py'
              f'{" --quick" if args.quick else ""}')
        sizes = (200_000, 10_000) if args.quick else (2_000_000, 100_000)
        if args.old:
            old = recorder_at(args.old)
            for r in range(args.repeat):
                bench_writer(tmp, *sizes, label=' (this tree)')
                bench_writer(tmp, *sizes, recorder=old, label=f' ({args.old})')
            print(f'load average {os.getloadavg()[0]:.2f}')
            return 0
        bench_writer(tmp, *sizes)
        bench_check(tmp, 0.5 if args.quick else args.minutes, args.rate)
        bench_overhead(tmp, 5.0 if args.quick else 30.0)
        bench_play(tmp, 10.0)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
