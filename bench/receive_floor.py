#!/usr/bin/env python3
"""What receiving a command every period costs any rclpy process on this machine (the EPS input's
"node at 1 kHz with EPS input within 1 point of CPU").

    .venv/bin/python bench/receive_floor.py [--runs 6] [--duration 15] [--rate 100]

A subscriber process that does nothing else: one raw std_msgs/Float64 subscription on
eps_motor_torque_cmd, a callback that does nothing, spun as the node spins (EventsExecutor,
spin_once with a timeout). This process publishes to it at --rate Hz, sleeping to an absolute
schedule as a controller would, in every other run; the subscriber's CPU time (/proc/<pid>/stat)
over each run, with and without the messages. The difference is the floor under the node's
figure: the DDS receive thread's and the executor thread's wake-ups per message, with no
simulation, no recording, no validation. No asserts: this prints.
"""
from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import time

os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 230)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
CLK_TCK = os.sysconf('SC_CLK_TCK')
TOPIC = 'eps_motor_torque_cmd'


def cpu_seconds(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as fh:
        fields = fh.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK     # utime, stime


def subscriber() -> None:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import Float64
    rclpy.init()
    node = rclpy.create_node('receive_floor_subscriber')
    node.create_subscription(Float64, TOPIC, lambda msg: None, 100, raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    while True:
        executor.spin_once(timeout_sec=0.05)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--runs', type=int, default=6, help='runs, without and with messages in turn')
    ap.add_argument('--duration', type=float, default=15.0, help='seconds per run')
    ap.add_argument('--rate', type=float, default=100.0, help='messages per second')
    ap.add_argument('--subscriber', action='store_true', help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.subscriber:
        subscriber()
        return 0
    import rclpy
    from std_msgs.msg import Float64
    rclpy.init()
    node = rclpy.create_node('receive_floor_publisher')
    pub = node.create_publisher(Float64, TOPIC, 100)
    proc = subprocess.Popen([sys.executable, __file__, '--subscriber'])
    try:
        while pub.get_subscription_count() == 0:
            time.sleep(0.05)
        time.sleep(2.0)                            # discovery and start-up settle
        print(f'subscriber CPU, {a.rate:g} Float64 messages a second or none, {a.duration:g} s '
              f'runs, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}')
        pct: dict[bool, list[float]] = {False: [], True: []}
        msg = Float64()
        for i in range(a.runs):
            on = i % 2 == 1
            c0 = cpu_seconds(proc.pid)
            t0 = due = time.monotonic()
            while due < t0 + a.duration:
                due += 1.0 / a.rate
                if on:
                    msg.data = due
                    pub.publish(msg)
                time.sleep(max(0.0, due - time.monotonic()))
            pct[on].append((cpu_seconds(proc.pid) - c0) / (time.monotonic() - t0) * 100)
            print(f"  run {i + 1}: {'with' if on else 'without'} messages: "
                  f"{pct[on][-1]:.2f} % of one core", flush=True)
    finally:
        proc.kill()
        proc.wait()
        node.destroy_node()
        rclpy.shutdown()
    if pct[True] and pct[False]:
        diff = statistics.median(pct[True]) - statistics.median(pct[False])
        print(f'receiving {a.rate:g} messages a second costs this subscriber {diff:+.2f} points '
              f'of one core (medians), {diff / a.rate * 1e4:.0f} us per message')
    return 0


if __name__ == '__main__':
    sys.exit(main())
