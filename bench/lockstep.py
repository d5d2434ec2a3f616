#!/usr/bin/env python3
"""Benchmark of the lockstep round trip: control periods per wall second.

    .venv/bin/python bench/lockstep.py                  # 3000 periods at 100 Hz and at 1 kHz
    .venv/bin/python bench/lockstep.py --periods 1000   # quicker

Runs the installed `vehicle_sim_node` as a subprocess (simulation.sync lockstep,
real_time_factor 0, recording off and on; physics 1 kHz) on a private ROS_DOMAIN_ID, localhost
only, and a Python controller node in this process over DDS: it subscribes to `yaw_rate` and
answers every period with a steering_wheel_angle_cmd (rclpy's SingleThreadedExecutor, and
rclpy.experimental.EventsExecutor for comparison). One
round trip = the node publishes period k's outputs (every output topic, /clock), the controller
receives yaw_rate and publishes, the node receives it and steps the physics to k+1.

Figures: periods per wall second after the first 100 periods (discovery and warm-up), i.e. how
much faster than real time a lockstep test runs (100 Hz control: target >= 1000/s = 10x), and
the node's own mean/max wait for the answer (diagnostics). The machine may be shared: the
output says how many other processes were runnable (load average) when it ran.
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

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vehicle_sim.testing.sim import node_executable, private_domain, ros_env  # noqa: E402


def measure(domain: int, rate_hz: float, periods: int, record: bool, bag_dir: str,
            executor: str = 'single') -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64
    cmd = [*node_executable(), '--ros-args', '--params-file', str(ROOT / 'config' / 'default.yaml'),
           '-p', 'simulation.sync:=lockstep', '-p', 'real_time_factor:=0.0',
           '-p', f'publish_rate_hz:={rate_hz!r}', '-p', 'command_timeout:=0.0',
           '-p', f'record:={"true" if record else "false"}', '-p', f'record_dir:={bag_dir}',
           '-p', f'bag_name:=bench_{rate_hz:g}_{int(record)}']
    proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('bench_controller', context=ctx)
    qos = QoSProfile(depth=100)
    pub = node.create_publisher(Float64, 'steering_wheel_angle_cmd', qos)
    stamps: list[float] = []
    cmd_msg = Float64(data=0.01)
    diag = {}

    def on_yaw(msg):
        stamps.append(time.monotonic())
        pub.publish(cmd_msg)

    def on_diag(msg):
        for st in msg.status:
            diag.update({kv.key: kv.value for kv in st.values})
    node.create_subscription(Float64, 'yaw_rate', on_yaw, qos)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, QoSProfile(depth=10))
    if executor == 'events':
        from rclpy.experimental import EventsExecutor
        ex = EventsExecutor(context=ctx)
    else:
        ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    end = time.monotonic() + 120.0
    while len(stamps) < periods + 100 and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.1)
    n = len(stamps) - 100
    rate = n / (stamps[-1] - stamps[100]) if n > 1 else float('nan')
    t_end = time.monotonic() + 2.5          # one more diagnostics message
    before = diag.get('lockstep_periods')
    while time.monotonic() < t_end and diag.get('lockstep_periods') == before:
        ex.spin_once(timeout_sec=0.1)
    proc.send_signal(2)
    proc.wait(30)
    ex.shutdown()
    node.destroy_node()
    ctx.try_shutdown()
    return {'rate': rate, 'periods': n, 'wait_mean_ms': diag.get('lockstep_wait_mean_ms', '?'),
            'wait_max_ms': diag.get('lockstep_wait_max_ms', '?'),
            'timeouts': diag.get('lockstep_timeouts', '?')}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--periods', type=int, default=3000)
    args = ap.parse_args()
    lock = private_domain()
    bag_dir = tempfile.mkdtemp(prefix='vehicle_sim_bench_lockstep_')
    load = os.getloadavg()
    print(f'lockstep round trip, physics 1 kHz, Python controller over DDS; ROS_DOMAIN_ID '
          f'{lock.domain_id}; load average {load[0]:.2f} on {os.cpu_count()} cores'
          + (' (measured under load)' if load[0] > 0.5 * (os.cpu_count() or 1) else ''))
    print(f'{"control":>8} {"record":>6} {"controller executor":>20} {"periods/s":>10} '
          f'{"x real time":>11} {"wait mean ms":>12} {"wait max ms":>11} {"timeouts":>8}')
    try:
        for rate, record, executor in ((100.0, False, 'single'), (100.0, True, 'single'),
                                       (100.0, True, 'events'), (1000.0, False, 'single'),
                                       (1000.0, True, 'single'), (1000.0, True, 'events')):
            r = measure(lock.domain_id, rate, args.periods, record, bag_dir, executor)
            name = {'single': 'SingleThreaded', 'events': 'EventsExecutor'}[executor]
            print(f'{rate:>6g}Hz {str(record).lower():>6} {name:>20} {r["rate"]:>10.0f} '
                  f'{r["rate"] / rate:>11.1f} {r["wait_mean_ms"]:>12} {r["wait_max_ms"]:>11} '
                  f'{r["timeouts"]:>8}', flush=True)
    finally:
        shutil.rmtree(bag_dir, ignore_errors=True)
        lock.release()
    return 0


if __name__ == '__main__':
    sys.exit(main())
