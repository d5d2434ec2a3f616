"""Input warnings are throttled per topic: a bad stream on one command topic must not hide the
first bad command on another (rclpy's own throttle is per call site, and every command topic's
callback comes from one factory).

The Throttle runs on a hand-driven clock here, so the expectations are exact: with a 1 s period
a key warns at t = 0, stays silent at 0.5 s and warns again at 1.0 s; another key warns at once.
"""
from __future__ import annotations

import pytest

from vehicle_sim.throttle import Throttle


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_one_clock_per_key():
    clock = Clock()
    th = Throttle(1.0, clock)
    assert th.message('speed_cmd', 'a') == 'a'
    clock.t += 0.5
    assert th.message('speed_cmd', 'b') is None            # same topic within the period
    assert th.message('steering_wheel_angle_cmd', 'c') == 'c'   # another topic: at once
    assert th.message('speed_cmd', 'd') is None
    clock.t += 0.5                                         # 1.0 s after the first: again
    assert th.message('speed_cmd', 'e') == 'e (2 more since the last warning)'
    clock.t += 1.0
    assert th.message('speed_cmd', 'f') == 'f'             # the count was reset by 'e'


def test_the_node_warns_once_for_each_bad_topic(ros, capfd):
    """Two command topics with a bad message each, back to back: both warnings reach the log
    (on the shared rclpy throttle the second was dropped)."""
    pytest.importorskip('rclpy')
    from test_node import overrides
    from vehicle_sim.ros.node import VehicleSimNode

    node = VehicleSimNode(context=ros.context, parameter_overrides=overrides())
    try:
        bad = b'\x00\x01\x00\x00\x9a\x99'          # 2 bytes of payload: no Float64
        node._command_callback('speed_cmd')(bad)
        node._command_callback('steering_wheel_angle_cmd')(bad)
        assert node.session.rejected['speed_cmd'] == 1
        assert node.session.rejected['steering_wheel_angle_cmd'] == 1
        err = capfd.readouterr().err
        assert 'input rejected: speed_cmd' in err, err
        assert 'input rejected: steering_wheel_angle_cmd' in err, err
    finally:
        node.destroy_node()
