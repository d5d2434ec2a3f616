"""Test isolation for DDS, plus helpers shared by the node tests.

At import, before anything imports rclpy: every test session gets its own ROS_DOMAIN_ID (random
1..230 unless already set; each pytest-xdist worker a locked one of its own) and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, so parallel runs and other ROS programs on the machine
never see each other's traffic. Subprocesses inherit both.

Markers (pytest.ini), applied here at collection so they cannot go stale: `ros` on every test
that needs a DDS graph (see `_needs_ros`); `slow` is set by hand on tests of more than ~5 s, and
the terminal summary lists unmarked tests that took longer.
"""
from __future__ import annotations

import os
import random

if os.environ.get('PYTEST_XDIST_WORKER'):
    # a pytest-xdist worker inherits the controller's ROS_DOMAIN_ID: each worker needs its own,
    # else one worker's nodes would answer the other's probes. A locked id (held until this
    # worker exits) cannot collide with the plugin fixtures' ids or another run's workers.
    from vehicle_sim.testing.sim import private_domain
    _WORKER_DOMAIN = private_domain()
    os.environ['ROS_DOMAIN_ID'] = str(_WORKER_DOMAIN.domain_id)
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 230)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import inspect  # noqa: E402
import math  # noqa: E402
import pathlib  # noqa: E402
import sys  # noqa: E402
import types  # noqa: E402

import pytest  # noqa: E402

from vehicle_sim.testing.sim import RosContext, wait_for  # noqa: E402,F401 - tests import it

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config'


def stability_factor(p) -> float:
    """5.42: K = m (CR lR - CF lF) / (CF CR l^2), s^2/m^2, the front axle's stiffness in series
    with the steering compliance (5.27, 5.28), derived here."""
    m, lF, lR = p.vehicle.mass, p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
    l = lF + lR
    s = p.steering
    r = s.caster_trail + s.pneumatic_trail
    CS = 1.0 / (1.0 / s.axle_stiffness + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2
                                                * s.assist_ratio))            # 5.27
    CF = 1.0 / (1.0 / p.tyres.cornering_stiffness_front + r / CS)             # 5.28
    CR = p.tyres.cornering_stiffness_rear
    return m * (CR * lR - CF * lF) / (CF * CR * l * l)                         # 5.42


def critical_speed(p) -> float:
    """5.42: v_crit = sqrt(-1/K) of an oversteering car (K < 0), m/s; inf for K >= 0."""
    K = stability_factor(p)
    return math.sqrt(-1.0 / K) if K < 0.0 else math.inf


def steady_state(p, v: float, *, sw_angle: float | None = None, sw_torque: float | None = None):
    """Closed forms of steady cornering (shared/PHYSICS.md 5.21-5.28, 5.42, 5.45), derived here.

    Returns (yaw_rate, sideslip, steering_wheel_angle, steering_wheel_torque) for either a held
    steering-wheel angle or a held steering-wheel torque, at speed v.
    """
    m, lF, lR = p.vehicle.mass, p.vehicle.cg_to_front_axle, p.vehicle.cg_to_rear_axle
    l = lF + lR
    s = p.steering
    r = s.caster_trail + s.pneumatic_trail
    CR = p.tyres.cornering_stiffness_rear
    K = stability_factor(p)
    gain = v / (s.ratio * l * (1.0 + K * v * v))                               # 5.45
    # steady state: FYF lF = FYR lR (5.13), FYF + FYR = m v yaw_rate (5.12, 5.16)
    # so FYF = m v yaw_rate lR / l; MS = r FYF (5.21); MH = MS / (iS AS) (5.22)
    torque_per_yaw_rate = r * m * v * lR / (l * s.ratio * s.assist_ratio)
    if sw_angle is not None:
        yaw_rate = gain * sw_angle
    else:
        yaw_rate = sw_torque / torque_per_yaw_rate
    # rear slip (5.9, 5.4): FYR = CR (-beta + lR yaw_rate / v) = m v yaw_rate lF / l
    beta = lR * yaw_rate / v - m * v * yaw_rate * lF / (l * CR)
    return yaw_rate, beta, yaw_rate / gain, yaw_rate * torque_per_yaw_rate


# Steady states reached after the tests' 8-10 s of simulation time at 80 km/h: the slowest
# mode (free control: -5.0 1/s; wheel held: -9.2 1/s) has decayed by e^-40 or more, and the
# model meets these closed forms to rounding (measured offline, default and analytic levels,
# angle and torque mode: at most 2.5e-14 relative, sideslip). 1e-9 is that with headroom for
# other platforms' last bits, and bag_check's RTOL.
CLOSE_REL = 1e-9


def close(actual: float, expected: float, rel: float = CLOSE_REL) -> bool:
    return math.isfinite(actual) and abs(actual - expected) <= rel * abs(expected)


class Probe:
    """A test node: keeps the last message (and a count) of each subscribed topic, and publishes.

    Spun by `RosRunner` in a background thread; read its fields from the test thread."""

    def __init__(self, node, topics: dict[str, type], depth: int = 1, deep=('applied_inputs',)):
        from rclpy.qos import QoSProfile
        self.node = node
        self.last: dict[str, object] = {}
        self.count: dict[str, int] = {t: 0 for t in topics}
        self.history: dict[str, list] = {t: [] for t in topics}
        self.keep_history: set[str] = set()
        self._pubs = {}
        for topic, cls in topics.items():
            node.create_subscription(cls, topic, self._callback(topic),
                                     QoSProfile(depth=1000 if topic in deep else depth))

    def _callback(self, topic):
        def callback(msg):
            self.last[topic] = msg
            self.count[topic] += 1
            if topic in self.keep_history:
                self.history[topic].append(msg)
        return callback

    def publish(self, topic: str, msg) -> None:
        pub = self._pubs.get(topic)
        if pub is None:
            from rclpy.qos import QoSProfile
            pub = self._pubs[topic] = self.node.create_publisher(type(msg), topic,
                                                                 QoSProfile(depth=10))
        pub.publish(msg)

    def connected(self, topic: str) -> bool:
        pub = self._pubs.get(topic)
        return pub is not None and pub.get_subscription_count() > 0


class RosRunner(RosContext):
    """An rclpy context on this session's ROS_DOMAIN_ID, its executor spinning in a thread."""

    def probe(self, name: str, topics: dict[str, type], depth: int = 1) -> Probe:
        return Probe(self.node(name), topics, depth)


@pytest.fixture(scope='module')
def ros():
    runner = RosRunner()
    yield runner
    runner.shutdown()


# --- markers ------------------------------------------------------------------------------------
# A test needs a DDS graph when it (or a fixture it uses, or a function of the test modules
# either calls) names one of these, or runs the node's executable, a command with ROS arguments
# or the lane-keeping example (a closed loop over DDS).
_ROS_FIXTURES = frozenset({'ros', 'vehicle_sim_node', 'vehicle_sim_inprocess', 'vehicle_sim_ros'})
_ROS_NAMES = frozenset({'RosContext', 'RosRunner', 'SimulatorProcess', 'InProcessSimulator',
                        'create_node', 'ros2_launch'})
_ROS_STRINGS = ('vehicle_sim_node', '--ros-args', 'lane_keeping')
SLOW_SECONDS = 5.0


def _names_ros(value) -> bool:
    return isinstance(value, (str, pathlib.PurePath)) and any(s in str(value) for s in _ROS_STRINGS)


def _needs_ros(func, seen: set) -> bool:
    """Whether `func` (a test or fixture function) names a ROS graph, directly, in a nested
    function, or through a module-level function or constant of the test's own files."""
    func = inspect.unwrap(func)
    code = getattr(func, '__code__', None)
    if code is None or code in seen:
        return False
    seen.add(code)
    module_globals = getattr(func, '__globals__', {})
    stack = [code]
    while stack:
        c = stack.pop()
        if _ROS_NAMES.intersection(c.co_names):
            return True
        for const in c.co_consts:
            if isinstance(const, types.CodeType):
                stack.append(const)
            elif _names_ros(const):
                return True
        for name in c.co_names:
            value = module_globals.get(name)
            if _names_ros(value):
                return True
            if inspect.isfunction(value) and _is_test_code(value) and _needs_ros(value, seen):
                return True
    return False


def _is_test_code(func) -> bool:
    path = getattr(sys.modules.get(func.__module__), '__file__', None) or ''
    return pathlib.Path(path).resolve().is_relative_to(ROOT / 'test')


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker('ros'):
            continue
        fixtures = getattr(item, '_fixtureinfo', None)
        funcs = [getattr(item, 'function', None)]
        if fixtures is not None:
            funcs += [d.func for defs in fixtures.name2fixturedefs.values() for d in defs]
        seen: set = set()
        if _ROS_FIXTURES.intersection(item.fixturenames) or any(
                f is not None and _needs_ros(f, seen) for f in funcs):
            item.add_marker(pytest.mark.ros)


def pytest_terminal_summary(terminalreporter):
    """List the tests that took more than SLOW_SECONDS without the `slow` marker (timings are
    noisy on a busy machine: a hint for where the marker belongs, not a failure)."""
    unmarked = []
    for report in terminalreporter.stats.get('passed', []) + terminalreporter.stats.get('failed', []):
        if report.when == 'call' and report.duration > SLOW_SECONDS and 'slow' not in report.keywords:
            unmarked.append((report.duration, report.nodeid))
    if unmarked:
        terminalreporter.write_sep('-', f'over {SLOW_SECONDS:g} s without the slow marker')
        for duration, nodeid in sorted(unmarked, reverse=True):
            terminalreporter.write_line(f'{duration:7.1f} s  {nodeid}')
