#!/usr/bin/env python3
"""Node CPU per simulated second, old code beside new (alternating runs in one script).

    .venv/bin/python bench/node_cpu.py                          # this checkout only
    .venv/bin/python bench/node_cpu.py --tree old=/tmp/main --tree new=.   # side by side

Each tree is a directory holding a `vehicle_sim` package (e.g. `git archive main vehicle_sim |
tar -x -C /tmp/main`); its node runs as `python -m vehicle_sim.ros.node` (`vehicle_sim.node` in a
tree from before the ROS shell moved into vehicle_sim/ros/) with PYTHONPATH=<tree>, the
same config as bench/node.py (config/default.yaml, physics 1 kHz, publish 100 Hz, /clock on,
recording on unless --no-record). Per run, in this order, alternating the trees every repeat:

* free running (real_time_factor 0), only /diagnostics subscribed: simulated seconds per wall
  second, and node CPU seconds (utime + stime, /proc/<pid>/stat) per simulated second, between
  two /diagnostics messages; under load the CPU figure is the robust one;
* real time (real_time_factor 1), --subscribers none | clock | all: node CPU in % of one core
  over the run, the node-side publish jitter p99 from /diagnostics and, with `clock`, the p99
  of |interval between /clock arrivals - 10 ms| at this receiver. `all` subscribes to
  every output topic of the node (a listener that takes every message), `clock` to /clock only
  (as bench/node.py's receiver does, plus steering_wheel_angle), `none` to nothing but
  /diagnostics.

Prints one line per run and the medians per tree. CPU time is what to compare when the machine is
shared: wall-clock speed and jitter depend on what else runs.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 230)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
sys.path.insert(0, str(ROOT / 'bench'))

import rclpy  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

from node import Listener, cpu_seconds, stop_node  # noqa: E402  (bench/node.py)

def all_topics():
    from vehicle_sim.ros.node import VehicleSimNode
    from vehicle_sim.topics import OUTPUT_TOPICS
    out = {}
    for name, (topic, type_name) in OUTPUT_TOPICS.items():
        if name != 'diagnostics':
            out[topic if topic.startswith('/') else '/' + topic] = \
                VehicleSimNode._msg_class(type_name)
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import MarkerArray
    out.update({'/joint_states': JointState, '/vehicle_markers': MarkerArray})
    try:
        from tf2_msgs.msg import TFMessage
        out['/tf'] = TFMessage
    except ImportError:       # (the node publishes /tf only where tf2_msgs exists)
        pass
    return out


def start(tree: str, record: bool, bag_dir: str, rtf: float) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=tree)
    # (an older tree, compared side by side, has its node at vehicle_sim/node.py)
    module = 'vehicle_sim.ros.node' if (pathlib.Path(tree) / 'vehicle_sim' / 'ros' / 'node.py') \
        .exists() else 'vehicle_sim.node'
    cmd = [sys.executable, '-m', module, '--ros-args', '--params-file',
           str(ROOT / 'config' / 'default.yaml'), '-p', 'command_timeout:=0.0',
           '-p', 'publish_clock:=true', '-p', f'real_time_factor:={rtf}']
    if record:
        cmd += ['-p', 'record:=true', '-p', f'record_dir:={bag_dir}',
                '-p', f'bag_name:=b{time.monotonic_ns()}']
    # cwd = the tree: `python -m` puts the working directory first on sys.path
    return subprocess.Popen(cmd, env=env, cwd=tree, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def wait_diag(listener, proc, n=1, timeout=60.0):
    end = time.monotonic() + timeout
    while len(listener.diags) < n:
        if proc.poll() is not None:
            raise SystemExit(f'node exited: {proc.stderr.read()}')
        if time.monotonic() > end:
            raise SystemExit('no /diagnostics from the node')
        time.sleep(0.02)


def free_run(context, tree, duration, record, bag_dir):
    listener = Listener(context, fast_topics=False)
    proc = start(tree, record, bag_dir, 0.0)
    try:
        wait_diag(listener, proc, 2)
        listener.diags.clear()
        wait_diag(listener, proc, 1)
        c0 = cpu_seconds(proc.pid)
        _, d0 = listener.diags[-1]
        time.sleep(duration)
        n = len(listener.diags)
        wait_diag(listener, proc, n + 1)
        c1 = cpu_seconds(proc.pid)
        (w0, d0), (w1, d1) = listener.diags[0], listener.diags[-1]
        publishes, sim1 = int(d1['publishes']), float(d1['sim_time_s'])
    finally:
        code = stop_node(proc)
        listener.close()
    sim = float(d1['sim_time_s']) - float(d0['sim_time_s'])
    return {'speed': sim / (w1 - w0), 'cpu_per_sim_s': (c1 - c0) / sim,
            'all_published': publishes == int(round(sim1 * 100)) + 1, 'exit': code}


class Everything:
    """A subscriber to every output and live-view topic (counts messages)."""

    def __init__(self, context):
        from rclpy.executors import SingleThreadedExecutor
        import threading
        self.node = rclpy.create_node('vehicle_sim_bench_all', context=context)
        self.count = 0
        for topic, cls in all_topics().items():
            self.node.create_subscription(cls, topic, self._on, QoSProfile(depth=100))
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on(self, msg):
        self.count += 1

    def _spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.running = False
        self.thread.join()
        self.node.destroy_node()


def realtime_run(context, tree, duration, record, bag_dir, subscribers):
    listener = Listener(context, fast_topics=subscribers == 'clock')
    every = Everything(context) if subscribers == 'all' else None
    proc = start(tree, record, bag_dir, 1.0)
    try:
        wait_diag(listener, proc, 2)
        time.sleep(1.0)
        c0, w0 = cpu_seconds(proc.pid), time.monotonic()
        m0 = every.count if every else 0
        time.sleep(duration)
        c1, w1 = cpu_seconds(proc.pid), time.monotonic()
        m1 = every.count if every else 0
        with listener.lock:
            arrivals = [w for w, _ in listener.clock if w0 <= w <= w1]
        n = len(listener.diags)
        wait_diag(listener, proc, n + 1)
        diag = listener.diags[-1][1]
    finally:
        code = stop_node(proc)
        listener.close()
        if every:
            every.close()
    jitter = sorted(abs(b - a - 0.01) for a, b in zip(arrivals, arrivals[1:]))
    return {'cpu_pct': (c1 - c0) / (w1 - w0) * 100,
            'receiver_p99_ms': jitter[int(0.99 * (len(jitter) - 1))] * 1e3 if jitter else
            float('nan'),
            'node_p99_ms': float(diag.get('publish_jitter_p99_ms', 'nan')),
            'received_per_s': (m1 - m0) / (w1 - w0), 'exit': code}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--tree', action='append', metavar='LABEL=DIR',
                    help='a code tree to run (repeat for side by side); default: this checkout')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--free-duration', type=float, default=5.0)
    ap.add_argument('--rt-duration', type=float, default=10.0)
    ap.add_argument('--subscribers', choices=('none', 'clock', 'all'), default='clock')
    ap.add_argument('--no-record', action='store_true')
    ap.add_argument('--no-realtime', action='store_true')
    args = ap.parse_args()
    trees = [t.split('=', 1) for t in (args.tree or [f'this={ROOT}'])]
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context)
    bag_dir = tempfile.mkdtemp(prefix='vehicle_sim_bench_cpu_')
    results = {label: [] for label, _ in trees}
    print(f'command: {" ".join([os.path.relpath(sys.executable), *sys.argv])}')
    try:
        for r in range(args.repeats):
            for label, tree in (trees if r % 2 == 0 else trees[::-1]):
                fr = free_run(context, tree, args.free_duration, not args.no_record, bag_dir)
                rt = {} if args.no_realtime else realtime_run(
                    context, tree, args.rt_duration, not args.no_record, bag_dir,
                    args.subscribers)
                load = os.getloadavg()[0]
                results[label].append((fr, rt))
                print(f'{label:>6} run {r + 1}: free {fr["speed"]:6.1f}x, '
                      f'{fr["cpu_per_sim_s"] * 1e3:6.2f} ms CPU per sim s, all published '
                      f'{fr["all_published"]}'
                      + ('' if not rt else f'; real time CPU {rt["cpu_pct"]:5.2f} %, node p99 '
                         f'{rt["node_p99_ms"]:.3f} ms, /clock receiver p99 '
                         f'{rt["receiver_p99_ms"]:.3f} ms, received {rt["received_per_s"]:.0f}/s')
                      + f'; load {load:.2f}', flush=True)
                shutil.rmtree(bag_dir, ignore_errors=True)
                os.makedirs(bag_dir, exist_ok=True)
    finally:
        context.try_shutdown()
        shutil.rmtree(bag_dir, ignore_errors=True)
    print('medians:')
    for label, runs in results.items():
        med = lambda xs: statistics.median(xs) if xs else float('nan')   # noqa: E731
        line = (f'{label:>6}: free {med([f["speed"] for f, _ in runs]):.1f}x, '
                f'{med([f["cpu_per_sim_s"] for f, _ in runs]) * 1e3:.2f} ms CPU per sim s')
        if not args.no_realtime:
            line += (f'; real time CPU {med([r["cpu_pct"] for _, r in runs]):.2f} %, node p99 '
                     f'{med([r["node_p99_ms"] for _, r in runs]):.3f} ms, /clock receiver p99 '
                     f'{med([r["receiver_p99_ms"] for _, r in runs]):.3f} ms')
        print(line)


if __name__ == '__main__':
    main()
