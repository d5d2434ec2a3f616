#!/usr/bin/env python3
"""First start of vehicle_sim_node: wall time from launching the executable to the first /yaw_rate
message received over DDS (target: <= 2 s on a fresh install, after tools/bootstrap.sh).

    .venv/bin/python bench/first_start.py              # 3 starts with the cache bootstrap filled
    .venv/bin/python bench/first_start.py --cold       # also 1 start after deleting numba's cache
                                                       # (what a start cost before bootstrap filled
                                                       # it); the cache is filled again afterwards

The receiver (this process) has rclpy imported and its subscription created before the node is
launched, so the figure is the node's: interpreter start (including the ROS wheels' re-exec),
imports, numba cache load (or compile), parameters, DDS discovery, first publish. Run it from the
checkout whose .venv you want to measure (a fresh clone: `git clone`, `bash tools/bootstrap.sh`,
then this script from the clone).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import random
import signal
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 230)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import rclpy  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402


def first_message_s(node, exe: str, timeout: float = 120.0) -> float:
    got = []
    sub = node.create_subscription(Float64, '/yaw_rate', lambda m: got.append(time.monotonic()),
                                   QoSProfile(depth=10))
    t0 = time.monotonic()
    proc = subprocess.Popen([exe, '--ros-args', '--params-file', str(ROOT / 'config/default.yaml')],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        while not got and time.monotonic() - t0 < timeout and proc.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.01)
        if not got:
            raise SystemExit(f'no /yaw_rate within {timeout:g} s (exit {proc.poll()}): '
                             f'{proc.stderr.read() if proc.poll() is not None else ""}')
        return got[0] - t0
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        node.destroy_subscription(sub)
        time.sleep(0.5)     # let the node's DDS participant leave before the next start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=3, help='warm starts to time')
    ap.add_argument('--cold', action='store_true',
                    help='also time one start with numba cache deleted (refilled afterwards)')
    args = ap.parse_args()
    exe = str(pathlib.Path(sys.executable).parent / 'vehicle_sim_node')
    rclpy.init()
    node = rclpy.create_node('first_start_bench')
    try:
        if args.cold:
            for f in (ROOT / 'vehicle_sim').rglob('__pycache__/*.nb[ci]'):
                f.unlink()
            print(f'cold start (numba compiles): {first_message_s(node, exe):.2f} s to the first '
                  '/yaw_rate', flush=True)
        times = [first_message_s(node, exe) for _ in range(args.repeat)]
        print(f'start with the cache bootstrap fills: ' + ', '.join(f'{t:.2f}' for t in times)
              + f' s to the first /yaw_rate (best {min(times):.2f}, worst {max(times):.2f})')
    finally:
        node.destroy_node()
        rclpy.shutdown()
    if args.cold:
        subprocess.run([sys.executable, str(ROOT / 'tools/warm_numba_cache.py')], check=True)


if __name__ == '__main__':
    main()
