"""Helpers for closed-loop tests: wait on simulation time and steady states, read the bag,
KPIs on it (vehicle_sim.standard_tests.kpis step-response measures; the standard-test KPIs of
vehicle_sim.standard_tests work on the same arrays)."""
from __future__ import annotations

import threading
import time
from typing import Sequence

import numpy as np


def read_bag(path, topics: Sequence[str] | None = None) -> dict[str, tuple[np.ndarray, dict]]:
    """topic -> (t in s, {field: array}) of a recorded bag (std_msgs/Float64 has field 'data')."""
    from ..bags.reader import BagReader
    with BagReader(str(path)) as bag:
        names = list(topics) if topics is not None else [
            t for t in bag.topics if t != '/diagnostics']
        tables = bag.tables(names)
    return {name: (tab.times * 1e-9, dict(tab.columns)) for name, tab in tables.items()}


def steady_value(t: np.ndarray, y: np.ndarray, window: float) -> tuple[float, float]:
    """(mean, peak-to-peak) of y over the last `window` seconds of t."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    tail = y[t >= t[-1] - window]
    return float(tail.mean()), float(tail.max() - tail.min())


class _Follower:
    def __init__(self, ros, topic: str):
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64
        self.values: list[tuple[float, float]] = []
        self.clock = -1.0
        self._lock = threading.Lock()
        self.node = ros.node(f'vehicle_sim_testing_follow_{id(self) % 100000}')

        def on_value(msg):
            with self._lock:
                self.values.append((self.clock, msg.data))

        def on_clock(msg):
            self.clock = msg.clock.sec + msg.clock.nanosec * 1e-9
        self.node.create_subscription(Clock, '/clock', on_clock, QoSProfile(depth=100))
        if topic:
            self.node.create_subscription(Float64, topic, on_value, QoSProfile(depth=100))


def wait_for_sim_time(ros, t: float, timeout: float = 120.0) -> float:
    """Block until /clock reaches t seconds; returns the sim time seen."""
    f = _Follower(ros, '')
    try:
        end = time.monotonic() + timeout
        while f.clock < t:
            if time.monotonic() > end:
                raise AssertionError(f'sim time {f.clock:.3f} s did not reach {t:g} s within '
                                     f'{timeout:g} s of wall time')
            time.sleep(0.01)
        return f.clock
    finally:
        ros.remove(f.node)


def wait_for_steady_state(ros, topic: str, tolerance: float, window: float = 2.0,
                          timeout: float = 120.0) -> float:
    """Block until the Float64 `topic` varied less than `tolerance` (peak to peak) over the
    last `window` seconds of sim time; returns its mean over that window."""
    f = _Follower(ros, topic)
    try:
        end = time.monotonic() + timeout
        while True:
            with f._lock:
                vals = list(f.values)
            if vals and vals[-1][0] - vals[0][0] >= window:
                t = np.array([v[0] for v in vals])
                mean, p2p = steady_value(t, np.array([v[1] for v in vals]), window)
                if p2p < tolerance:
                    return mean
            if time.monotonic() > end:
                raise AssertionError(f'{topic} not steady within {tolerance:g} over {window:g} s '
                                     f'after {timeout:g} s of wall time')
            time.sleep(0.02)
    finally:
        ros.remove(f.node)


def step_response_kpis(bag, prefix: str = '', step_time: float | None = None):
    """kpis.step_response_measures (TA 63 %, 90 %, peak time, overshoot: the one definition the
    characteristics, sweeps and standard tests use) on a bag's steering_wheel_angle and
    yaw_rate."""
    from ..standard_tests import kpis
    data = read_bag(bag, [f'{prefix}/steering_wheel_angle', f'{prefix}/yaw_rate'])
    t, sw = data[f'{prefix}/steering_wheel_angle']
    _, yaw = data[f'{prefix}/yaw_rate']
    return kpis.step_response_measures(t, sw['data'], yaw['data'], step_time=step_time)


def run_status(bag, prefix: str = '', linear_tyres: bool = True) -> tuple[str, str]:
    """(status, message) of a recorded run in the standard tests' vocabulary
    (vehicle_sim.standard_tests.validity): 'diverged' or 'unstable' where the model's status
    bits (the bag's `status` topic, or-ed over the run) say the run has no answer, else 'ok'
    with what the model flagged (beyond the linear range, spun). A controller test asserts
    `run_status(bag)[0] == 'ok'` before it trusts any number of the run."""
    from ..standard_tests import validity
    topic = f'{prefix}/status'
    data = read_bag(bag, [topic])
    if topic not in data:
        raise AssertionError(f'{bag}: no {topic} topic: not a vehicle_sim bag')
    return validity.model_status(validity.bits_of(data[topic][1]['data']), linear_tyres)
