#!/usr/bin/env python3
"""Node CPU with recording off and on, every output published at 1 kHz.

    .venv/bin/python bench/recording_cpu.py [--seconds 20]

Starts the installed `vehicle_sim_node` (config/default.yaml, physics 1 kHz, publish_rate_hz
1000, real time) twice in its own ROS domain, localhost only: once without, once with recording.
Node CPU = utime + stime from /proc/<pid>/stat over a window after start-up, in % of one core.
With recording it also counts the messages per output topic in the bag (all equal = none lost).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
NODE = pathlib.Path(sys.executable).parent / 'vehicle_sim_node'


def cpu_seconds(pid: int) -> float:
    fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run(record: bool, seconds: float, env: dict) -> tuple[float, dict]:
    bag_root = tempfile.mkdtemp(prefix='vehicle_sim_bench_')
    node = subprocess.Popen(
        [str(NODE), '--ros-args', '--params-file', str(ROOT / 'config' / 'default.yaml'),
         '-p', 'publish_rate_hz:=1000.0', '-p', f'record:={str(record).lower()}',
         '-p', f'record_dir:={bag_root}', '-p', 'bag_name:=bench'],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(8.0)                     # start-up: numba cache, discovery
        c0, t0 = cpu_seconds(node.pid), time.monotonic()
        time.sleep(seconds)
        c1, t1 = cpu_seconds(node.pid), time.monotonic()
    finally:
        node.send_signal(signal.SIGINT)
        node.wait(30)
    counts = {}
    if record:
        from mcap.reader import make_reader
        for path in pathlib.Path(bag_root, 'bench').glob('*.mcap'):
            with open(path, 'rb') as fh:
                summary = make_reader(fh).get_summary()
            for cid, n in summary.statistics.channel_message_counts.items():
                topic = summary.channels[cid].topic
                counts[topic] = counts.get(topic, 0) + n
    shutil.rmtree(bag_root, ignore_errors=True)
    return 100.0 * (c1 - c0) / (t1 - t0), counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=20.0, help='measuring window, wall seconds')
    args = ap.parse_args()
    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 230)))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    print(f'command: {os.path.relpath(sys.executable)} {" ".join(sys.argv)}; '
          f'load average {os.getloadavg()[0]:.2f}')
    off, _ = run(False, args.seconds, env)
    on, counts = run(True, args.seconds, env)
    outputs = {t: n for t, n in counts.items() if t in ('/yaw_rate', '/sideslip_angle', '/odom',
                                                       '/imu', '/steering/joint_states')}
    print(f'node CPU, every output at 1 kHz: {off:.1f} % of one core without recording, '
          f'{on:.1f} % with: {on - off:+.1f} points ({100.0 * (on - off) / off:+.0f} %)')
    print(f'recorded: {sum(counts.values())} messages; per output topic {outputs} '
          f"({'all equal: none lost' if len(set(outputs.values())) == 1 else 'UNEQUAL'})")


if __name__ == '__main__':
    main()
