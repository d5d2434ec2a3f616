#!/usr/bin/env python3
"""Cost of the autoware profile's reports per publish period, beside the node's own outputs.

    .venv/bin/python bench/autoware_reports.py [--frames 5000] [--repeats 5]

In one process, alternating every repeat: (a) the node's own outputs of one publish boundary
(vehicle_sim.ros.messages.Codec: build every output message and publish it), (b) the autoware
profile's reports of one boundary (vehicle_sim.ros.autoware.AutowareInterface.on_frame: eight
messages built and published), each with every publisher counted as subscribed, so both build
and publish everything (the node skips topics nobody subscribes). Publishing goes through real
rclpy publishers on a private domain with no reader matched, so DDS serialises and queues but
sends nothing: the figure is the node-side Python and rclpy cost. Prints microseconds per
boundary (median of the repeats) and the share of one core at 100 Hz.

The message packages come from a sourced ROS/Autoware install where there is one, else from the
tests' messages-only build (test/helpers_msg_packages.py, built and cached in the venv first).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import random
import statistics
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 230)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
sys.path.insert(0, str(ROOT))

PACKAGES = ('autoware_control_msgs', 'autoware_vehicle_msgs')


def _message_packages():
    """A context in which the Autoware message packages import."""
    import contextlib
    import importlib.util
    if all(importlib.util.find_spec(p) for p in PACKAGES):
        return contextlib.nullcontext()
    sys.path.insert(0, str(ROOT / 'test'))
    import helpers_msg_packages
    reason = helpers_msg_packages.unavailable(*PACKAGES)
    if reason:
        sys.exit(f'autoware_reports: {reason}')
    return helpers_msg_packages.build(*PACKAGES).imported()


class _Node:
    """What AutowareInterface needs of a VehicleSimNode: its session and output publishers on
    a real rclpy node."""

    def __init__(self, rclpy_node, session, outputs):
        self._node, self.session, self._outputs = rclpy_node, session, outputs

    def create_subscription(self, *args, **kwargs):
        return self._node.create_subscription(*args, **kwargs)

    def submit_drive(self, *args, **kwargs):
        pass


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--frames', type=int, default=5000, help='boundaries per repeat')
    ap.add_argument('--repeats', type=int, default=5)
    args = ap.parse_args(argv)
    import numpy as np
    from rclpy.qos import QoSProfile
    from vehicle_sim import model, params
    from vehicle_sim.ros import runtime
    from vehicle_sim.ros.messages import Codec
    from vehicle_sim.ros.publishers import OutputPublishers
    from vehicle_sim.session import OUTPUT_TOPICS, Session
    with _message_packages():
        from vehicle_sim.ros.autoware import AutowareInterface
        runtime.init(['autoware_reports'])
        from rclpy.node import Node
        rnode = Node('autoware_reports_bench')
        p = params.load(str(ROOT / 'config' / 'default.yaml'))
        session = Session(p)
        outputs = OutputPublishers(rnode, QoSProfile(depth=10))
        codec = Codec()
        sim = model.Simulator(p)
        sim.set_inputs(steering_wheel_angle=0.5)
        sim.advance(2000)
        y, u = sim.outputs(), sim.u
        for name, msg in codec.outputs(0, y, u, p):
            outputs.add(name, type(msg), OUTPUT_TOPICS[name][0])
        interface = AutowareInterface(_Node(rnode, session, outputs), QoSProfile(depth=10))
        for name in outputs.subscribed:
            outputs.subscribed[name] = True

        def native(k):
            for name, msg in codec.outputs(k * 10_000_000, y, u, p):
                outputs.publish(name, msg)

        def autoware(k):
            interface.on_frame(k * 10_000_000, y)
        results = {'native outputs': [], 'autoware reports': []}
        for _ in range(args.repeats):
            for label, fn in (('native outputs', native), ('autoware reports', autoware)):
                t0 = time.perf_counter()
                for k in range(args.frames):
                    fn(k)
                results[label].append((time.perf_counter() - t0) / args.frames * 1e6)
        for label, values in results.items():
            us = statistics.median(values)
            print(f'{label:17s} {us:7.1f} us per boundary (median of {args.repeats}; '
                  f'min {min(values):.1f}), {us * 100 * 1e-4:.2f} % of a core at 100 Hz')
        print(f'(numpy {np.__version__}; shared machine: compare the two lines, not runs)')
        rnode.destroy_node()
        runtime.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
