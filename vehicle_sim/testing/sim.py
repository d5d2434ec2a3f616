"""Simulators and controllers for closed-loop tests (the pytest plugin's machinery, no pytest).

* `private_domain()`: a ROS_DOMAIN_ID nobody else on this machine holds (a file lock per id).
* `RosContext(domain_id)`: an rclpy Context on that domain with an executor thread, for the
  test's own nodes (controllers, probes).
* `SimulatorProcess`: `vehicle_sim_node` as a subprocess on the domain, LOCALHOST discovery,
  params file + overrides, recording into a bag; `wait_until_publishing()`, `stop()` (SIGINT).
* `InProcessSimulator`: the same node class in this process, in its own Context.
* `PeriodController`: answers each control period with law(inputs) once one message of every
  input topic of that period arrived (the shape of a lockstep controller).
"""
from __future__ import annotations

import fcntl
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any, Callable, Iterable, Mapping

DOMAIN_RANGE = range(60, 102)     # 0..101 are safe on Linux; 41..47 are taken by other work
_LOCK_DIR = pathlib.Path(tempfile.gettempdir())


class _DomainLock:
    def __init__(self, domain_id: int, fh):
        self.domain_id, self._fh = domain_id, fh

    def release(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def private_domain(candidates: Iterable[int] = DOMAIN_RANGE) -> _DomainLock:
    """Lock and return a free ROS_DOMAIN_ID (held until .release() or process exit)."""
    for domain_id in candidates:
        fh = open(_LOCK_DIR / f'vehicle_sim_domain_{domain_id}.lock', 'a')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        return _DomainLock(domain_id, fh)
    raise RuntimeError(f'no free ROS_DOMAIN_ID in {candidates}')


def ros_env(domain_id: int | None, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment for a process on the private domain (None: the ROS_DOMAIN_ID the
    environment has, as for RosContext(None)), LOCALHOST discovery."""
    env = dict(os.environ if base is None else base)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    return env


class RosContext:
    """An rclpy Context on `domain_id` (None: ROS_DOMAIN_ID) and a SingleThreadedExecutor
    spinning in a thread. (rclpy's MultiThreadedExecutor busy-loops over its pending futures
    while messages stream in: a lockstep controller on it managed ~12 control periods per wall
    second on this 2-core machine, against ~1500 on the single-threaded one.)"""

    def __init__(self, domain_id: int | None = None):
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from ..ros import runtime
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.domain_id = domain_id
        self.context = runtime.init(context=Context(), domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list = []
        self.spin_errors: list[str] = []
        self._thread = threading.Thread(target=self._spin, daemon=True,
                                        name=f'vehicle_sim_testing_{domain_id}')
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except ExternalShutdownException:
                break
            except Exception as exc:  # noqa: BLE001 - a node removed while in its wait set:
                self.spin_errors.append(repr(exc))   # spin on (ending here starves the rest)

    def node(self, name: str, **kwargs):
        import rclpy
        node = rclpy.create_node(name, context=self.context, **kwargs)
        return self.add(node)

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def remove(self, node) -> None:
        if node in self.nodes:
            self.executor.remove_node(node)
            self.nodes.remove(node)
            node.destroy_node()

    def shutdown(self) -> None:
        for node in list(self.nodes):
            try:
                self.remove(node)
            except Exception:  # noqa: BLE001
                pass
        from ..ros import runtime
        runtime.shutdown(self.context)
        self._thread.join(timeout=5)


def wait_for(predicate: Callable[[], Any], timeout: float, what: str = 'condition',
             interval: float = 0.01):
    """Poll predicate() until truthy (returned) or timeout s (AssertionError naming `what`)."""
    end = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > end:
            raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')
        time.sleep(interval)


def _flat_overrides(overrides: Mapping[str, Any]) -> list[str]:
    args = []
    for name, value in overrides.items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, (list, tuple)):
            text = '[' + ', '.join(str(v) for v in value) + ']'
        elif isinstance(value, int):
            text = f'{float(value)!r}'
        else:
            text = str(value)
        args += ['-p', f'{name}:={text}']
    return args


def node_executable() -> list[str]:
    """The installed vehicle_sim_node next to this Python (what pip put in bin/)."""
    exe = pathlib.Path(sys.executable).parent / 'vehicle_sim_node'
    return [str(exe)] if exe.exists() else [sys.executable, '-m', 'vehicle_sim.ros.node']


class DiagnosticsProbe:
    """Keeps the latest /diagnostics status of one node (key -> value) and every message text."""

    def __init__(self, ros: RosContext, name_prefix: str = ''):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile
        self.values: dict[str, str] = {}
        self.messages: list[tuple[int, str]] = []   # (level, message)
        self.count = 0
        self._lock = threading.Lock()
        self.node = ros.node(f'vehicle_sim_testing_diag_{os.getpid()}_{id(self) % 100000}')

        def callback(msg):
            for status in msg.status:
                if name_prefix and not status.name.startswith(name_prefix):
                    continue
                with self._lock:
                    self.values = {kv.key: kv.value for kv in status.values}
                    self.messages.append((int.from_bytes(status.level, 'little')
                                          if isinstance(status.level, bytes) else
                                          int(status.level), status.message))
                    self.count += 1
        self.node.create_subscription(DiagnosticArray, '/diagnostics', callback,
                                      QoSProfile(depth=50))

    def value(self, key: str, default: str = '') -> str:
        with self._lock:
            return self.values.get(key, default)


class SimulatorProcess:
    """vehicle_sim_node as a subprocess on `ros`'s domain, recording into `bag_dir/bag_name`."""

    def __init__(self, ros: RosContext, params_file: str | os.PathLike, bag_dir: str | os.PathLike,
                 overrides: Mapping[str, Any] | None = None, bag_name: str = 'run',
                 namespace: str = '', record: bool = True, log_path=None):
        self.ros = ros
        self.bag = pathlib.Path(bag_dir) / bag_name
        values = {'record': record, 'record_dir': str(bag_dir), 'bag_name': bag_name}
        values.update(overrides or {})
        self.cmd = [*node_executable(), '--ros-args', '--params-file', str(params_file),
                    *_flat_overrides(values)]
        if namespace:
            self.cmd += ['-r', f'__ns:={namespace}']
        self.log_path = pathlib.Path(log_path or pathlib.Path(bag_dir) / f'{bag_name}.log')
        self._log = open(self.log_path, 'w')
        self.proc = subprocess.Popen(self.cmd, env=ros_env(ros.domain_id), stdout=self._log,
                                     stderr=subprocess.STDOUT, text=True)
        self.returncode: int | None = None
        self.diagnostics = DiagnosticsProbe(ros, (namespace.rstrip('/') + '/vehicle_sim')
                                            if namespace else '/vehicle_sim')

    def log(self) -> str:
        try:
            return self.log_path.read_text()
        except OSError:
            return ''

    def wait_until_publishing(self, timeout: float = 60.0) -> None:
        """Until its /diagnostics arrive (published in every mode, also while lockstep waits
        for controllers). AssertionError with the node's output if it exits or never does."""
        def up():
            if self.proc.poll() is not None:
                raise AssertionError(f'vehicle_sim_node exited with {self.proc.returncode}: '
                                     f'{self.log()[-2000:]}')
            return self.diagnostics.count > 0
        wait_for(up, timeout, 'vehicle_sim_node to publish /diagnostics')

    def stop(self, timeout: float = 30.0) -> int:
        """SIGINT, wait for the exit (the bag is closed then); returns the exit code."""
        if self.returncode is not None:
            return self.returncode
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            self.returncode = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.returncode = self.proc.wait()
        self._log.close()
        self.ros.remove(self.diagnostics.node)
        return self.returncode


class InProcessSimulator:
    """VehicleSimNode in this process, in `ros`'s context (same executor as the test's nodes)."""

    def __init__(self, ros: RosContext, params_file, bag_dir, overrides=None,
                 bag_name: str = 'run', record: bool = True):
        from rclpy.parameter import Parameter

        from ..ros.node import VehicleSimNode
        from ..params import flat_from_yaml_text, read_params_file
        self.ros = ros
        self.bag = pathlib.Path(bag_dir) / bag_name
        flat = flat_from_yaml_text(read_params_file(str(params_file)), source=str(params_file))
        flat.update({'record': record, 'record_dir': str(bag_dir), 'bag_name': bag_name})
        flat.update(overrides or {})
        plist = [Parameter(k, value=float(v) if isinstance(v, int) and not isinstance(v, bool)
                           else (list(v) if isinstance(v, tuple) else v))
                 for k, v in flat.items()]
        self.node = VehicleSimNode(context=ros.context, parameter_overrides=plist)
        ros.add(self.node)
        self.session = self.node.session
        self.node.start()
        self.returncode: int | None = None

    def wait_until_publishing(self, timeout: float = 60.0) -> None:
        wait_for(lambda: self.node._thread is not None and self.node._thread.is_alive(),
                 timeout, 'the in-process simulator')

    def stop(self, timeout: float = 30.0) -> int:
        if self.returncode is None:
            self.node.stop()
            self.ros.remove(self.node)
            self.returncode = 0 if self.node.error is None else 1
        return self.returncode


class PeriodController:
    """A controller node that answers every control period.

    inputs: output topics (relative names, std_msgs/Float64 or nav_msgs/Odometry by name
    'odom'); once one message of each arrived, law({topic: msg}) -> {command topic: value}
    is called and each value published as std_msgs/Float64. delay_s sleeps before answering
    (a slow controller); answers stop after `periods` (None: never)."""

    def __init__(self, ros: RosContext, name: str, inputs: Iterable[str],
                 law: Callable[[dict], Mapping[str, float]], outputs: Iterable[str],
                 delay_s: float = 0.0, periods: int | None = None):
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile
        from std_msgs.msg import Float64
        self._float = Float64
        self.inputs = tuple(inputs)
        self.law, self.delay_s, self.limit = law, delay_s, periods
        self.answered = 0
        self.stamps: list[float] = []     # /odom stamp of each answered period, when an input
        self._pending: dict[str, Any] = {}
        self._lock = threading.Lock()
        self.node = ros.node(name)
        qos = QoSProfile(depth=100)
        # subscriptions first: the simulator starts stepping once every command topic has a
        # publisher, and a period's outputs sent before this controller listens are missed
        for topic in self.inputs:
            cls = Odometry if topic.endswith('odom') else Float64
            self.node.create_subscription(cls, topic, self._callback(topic), qos)
        self.pubs = {t: self.node.create_publisher(Float64, t, qos) for t in outputs}

    def _callback(self, topic: str):
        def callback(msg):
            with self._lock:
                self._pending[topic] = msg
                if len(self._pending) < len(self.inputs):
                    return
                got, self._pending = self._pending, {}
            if self.limit is not None and self.answered >= self.limit:
                return
            if self.delay_s:
                time.sleep(self.delay_s)
            commands = self.law(got)
            odom = got.get('odom')
            if odom is not None:
                self.stamps.append(odom.header.stamp.sec + odom.header.stamp.nanosec * 1e-9)
            self.answered += 1       # before publishing: the simulator may step on at once
            for out, value in commands.items():
                self.pubs[out].publish(self._float(data=float(value)))
        return callback

    def connected(self) -> bool:
        return all(p.get_subscription_count() > 0 for p in self.pubs.values())


def bag_messages(path, exclude: Iterable[str] = ('/diagnostics',), until_ns: int | None = None):
    """[(topic, log_time_ns, cdr bytes)] of a bag in log-time order, without the topics that
    carry wall-clock measurements (/diagnostics), up to until_ns (inclusive)."""
    from ..bags.reader import BagReader
    skip = set(exclude)
    out = []
    with BagReader(str(path)) as bag:
        for m in bag.messages():
            if m.topic in skip or (until_ns is not None and m.log_time > until_ns):
                continue
            out.append((m.topic, m.log_time, bytes(m.data)))
    out.sort(key=lambda r: (r[1], r[0]))
    return out
