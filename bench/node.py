#!/usr/bin/env python3
"""Benchmark of vehicle_sim_node at physics 1 kHz / publish 100 Hz.

    .venv/bin/python bench/node.py                 # 60 s real-time run, recording on, + 10 s free run
    .venv/bin/python bench/node.py --duration 10   # a quick check
    .venv/bin/python bench/node.py --runs 4 --duration 60 --free-duration 0
                                    # the jitter acceptance: 4 one-minute runs, recording on
    .venv/bin/python bench/node.py --duration 30 -p bag_compression:=lz4 -p bag_chunk_duration:=0.5
                                    # any node parameter for the real-time runs (repeatable)
    .venv/bin/python bench/node.py --params-file config/limit_handling.yaml -p tyres.model:=linear
                                    # another car (e.g. Magic Formula tyres against linear)

Runs the installed `vehicle_sim_node` as a subprocess (its own ROS_DOMAIN_ID, localhost only) and
measures from a separate process, over DDS, as a client would:

* real-time factor: simulation time advanced (/clock stamps) over wall time between the first
  and the last /clock received (target 1.0, limit +-0.1 %);
* publish-period jitter: |interval between consecutive /clock arrivals - 10 ms|, p99 (limit 1 ms);
  measured at the receiver, so it includes DDS delivery and the receiver's own scheduling; and
  the node's own figure (its publish instants, diagnostics key publish_jitter_p99_ms);
* command latency: a steering_wheel_angle_cmd with a fresh value is published every ~50 ms at a
  random phase; latency = first steering_wheel_angle output carrying that value minus the
  publish time; p50 (limit one publish period + 1 ms = 11 ms);
* node CPU: utime + stime of the node process from /proc/<pid>/stat over the run, in % of one
  core (limit 15 %, with recording on); of it, per thread (/proc/<pid>/task/<tid>): the executor
  (main thread), the pacing loop, the recorder's writer (chunk CRC, compression, writes, fsync),
  Fast DDS's threads and the rest (thread_cpu_seconds);
* with --eps-command on: the receiver answers every torsion_bar_torque (the EPS controller's
  sensor, subscribed in every run) with an eps_motor_torque_cmd (an EPS controller at
  the 100 Hz output rate, a new value each period, so the node applies and records a new input
  every period); `alternate` runs without and with it in turn,
  for the target "node at 1 kHz with EPS input within 1 point of CPU";
* with --floor: before each real-time run, the same receiver and command loop against a minimal
  rclpy process that does nothing but sleep to an absolute 10 ms schedule and publish /clock
  (floor_publisher below). Its receiver jitter is what this machine's scheduler and DDS allow
  with no simulation at all: the floor under the node's figure;
* free-running (real_time_factor 0): simulation seconds per wall second from the node's 1 Hz
  diagnostics (limit >= 50), and that every 10 ms output period of simulation time was published
  (the node's `publishes` counter against its simulation time). Only /diagnostics is subscribed
  there: a Python receiver of every output at 100x real time would compete for the 2 cores.
"""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 230)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

PERIOD = 0.01
CLK_TCK = os.sysconf('SC_CLK_TCK')


def exe() -> str:
    here = pathlib.Path(sys.executable).parent / 'vehicle_sim_node'
    return str(here) if here.exists() else (shutil.which('vehicle_sim_node') or str(here))


def cpu_seconds(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as fh:
        fields = fh.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK     # utime, stime


def thread_cpu_seconds(pid: int) -> dict[str, float]:
    """CPU time of the node's threads by kind: 'executor' (the main thread, which spins the
    executor: subscriptions, services, parameters), 'pacing' (the simulation loop, named so by
    the node), 'bag_writer' (the recorder's, one per open file), 'dds' (Fast DDS's own threads,
    named dds.*) and 'other' (rclpy's and Python's rest)."""
    totals = {'executor': 0.0, 'pacing': 0.0, 'bag_writer': 0.0, 'dds': 0.0, 'other': 0.0}
    for task in pathlib.Path(f'/proc/{pid}/task').iterdir():
        try:
            comm = (task / 'comm').read_text().strip()
            fields = (task / 'stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        kind = 'executor' if task.name == str(pid) else comm if comm in totals else \
            'dds' if comm.startswith('dds.') else 'other'
        totals[kind] += (int(fields[11]) + int(fields[12])) / CLK_TCK
    return totals


class Listener:
    def __init__(self, context, fast_topics: bool = True):
        self.node = rclpy.create_node('vehicle_sim_bench', context=context)
        qos = QoSProfile(depth=1000)
        self.clock: list[tuple[float, int]] = []
        self.angle: list[tuple[float, float]] = []
        self.diag = None
        self.lock = threading.Lock()
        if fast_topics:
            self.node.create_subscription(Clock, '/clock', self._on_clock, qos)
            self.node.create_subscription(Float64, 'steering_wheel_angle', self._on_angle, qos)
            # what an EPS controller reads (in every run, so that only the command differs)
            self.node.create_subscription(JointState, 'torsion_bar_torque',
                                          self._on_torsion_bar_torque, qos)
        self.diags: list[tuple[float, dict]] = []
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.pub = self.node.create_publisher(Float64, 'steering_wheel_angle_cmd', 10)
        self.eps_pub = self.node.create_publisher(Float64, 'eps_motor_torque_cmd', 10)
        self.eps_command = False      # answer every torsion_bar_torque with a motor torque command
        self._eps_msg = Float64()
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def _on_clock(self, msg):
        now = time.monotonic()
        t_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        with self.lock:
            self.clock.append((now, t_ns))

    def _on_torsion_bar_torque(self, msg):
        if self.eps_command:          # a small torque, new each period (N m at the motor)
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self._eps_msg.data = 0.2 * math.sin(2.0 * math.pi * 0.5 * t)
            self.eps_pub.publish(self._eps_msg)

    def _on_angle(self, msg):
        now = time.monotonic()
        with self.lock:
            self.angle.append((now, msg.data))

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.endswith(': simulation'):
                self.diag = {kv.key: kv.value for kv in status.values}
                self.diags.append((time.monotonic(), self.diag))

    def reset(self):
        with self.lock:
            self.clock.clear()
            self.angle.clear()

    def close(self):
        self.running = False
        self.thread.join()
        self.node.destroy_node()


PARAMS_FILE = [str(ROOT / 'config' / 'default.yaml')]   # --params-file


def start_node(*args: str) -> subprocess.Popen:
    cmd = [exe(), '--ros-args', '--params-file', PARAMS_FILE[0],
           '-p', 'command_timeout:=0.0', '-p', 'publish_clock:=true', *args]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def wait_clock(listener: Listener, proc: subprocess.Popen, timeout=30.0, diag=False):
    end = time.monotonic() + timeout
    while (not listener.diags if diag else not listener.clock) \
            or listener.pub.get_subscription_count() == 0:
        if proc.poll() is not None:
            raise SystemExit(f'node exited: {proc.stderr.read()}')
        if time.monotonic() > end:
            raise SystemExit('no /clock from the node')
        time.sleep(0.05)


def stop_node(proc: subprocess.Popen) -> int:
    proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def floor_publisher() -> None:
    """The jitter floor (--floor): sleep to an absolute 10 ms schedule, publish /clock, nothing
    else (a steering_wheel_angle_cmd subscription, unused, so wait_clock sees a peer)."""
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('vehicle_sim_bench_floor')
    pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    node.create_subscription(Float64, 'steering_wheel_angle_cmd', lambda msg: None, 10)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin)
    spinner.start()
    t0, k, msg = time.monotonic(), 0, Clock()
    while not stop.is_set():
        k += 1
        remaining = t0 + k * PERIOD - time.monotonic()
        if remaining > 0:
            time.sleep(remaining)
        msg.clock.sec, msg.clock.nanosec = divmod(k * 10_000_000, 1_000_000_000)
        pub.publish(msg)
    # leave the graph cleanly: after an os._exit here, the next node run lost ~4 % of its
    # command-latency matches (a vanished DDS peer stays matched until its lease expires)
    spinner.join()
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()


def realtime_run(listener: Listener, duration: float, record: bool, bag_dir: str,
                 realtime_priority: int = 0, params: tuple = (), bag_name: str = 'bench',
                 floor: bool = False) -> dict:
    args = ['-p', 'real_time_factor:=1.0',
            '-p', f'simulation.realtime_priority:={float(realtime_priority)}']
    if record:
        args += ['-p', 'record:=true', '-p', f'record_dir:={bag_dir}', '-p', f'bag_name:={bag_name}']
    for p in params:
        args += ['-p', p]
    listener.reset()          # no message of an earlier run may count as this one's start
    listener.diags.clear()
    proc = subprocess.Popen([sys.executable, __file__, '--floor-publisher'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) \
        if floor else start_node(*args)
    try:
        wait_clock(listener, proc, diag=not floor)  # the node: its own /diagnostics, not a /clock
        time.sleep(1.0)                             # let discovery and start-up settle
        listener.reset()
        cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
        tcpu0 = thread_cpu_seconds(proc.pid)
        sent: list[tuple[float, float]] = []
        rng = random.Random(1)
        i = 0
        end = wall0 + duration
        while time.monotonic() < end:
            i += 1
            value = 0.001 * (i % 400 + 1) * (1 if i % 2 else -1)
            listener.pub.publish(Float64(data=value))
            sent.append((time.monotonic(), value))
            time.sleep(0.05 + rng.uniform(0.0, PERIOD))
        time.sleep(0.1)
        cpu1, wall1 = cpu_seconds(proc.pid), time.monotonic()
        tcpu1 = thread_cpu_seconds(proc.pid)
        diag = listener.diag or {}
    finally:
        code = stop_node(proc)
    with listener.lock:
        clock = np.array(listener.clock, dtype=float)
        angle = list(listener.angle)
    wall, sim = clock[:, 0], clock[:, 1] * 1e-9
    rtf = (sim[-1] - sim[0]) / (wall[-1] - wall[0])
    intervals = np.diff(wall)
    jitter = np.abs(intervals - PERIOD)
    latencies = []
    j = 0
    for t_sent, value in sent:
        while j < len(angle) and angle[j][0] < t_sent:
            j += 1
        for t_out, data in angle[j:j + 100]:
            if data == value:
                latencies.append(t_out - t_sent)
                break
    lat = np.array(latencies)
    return {
        'duration_s': wall[-1] - wall[0], 'clock_msgs': len(clock),
        'rtf': rtf, 'rtf_error_pct': (rtf - 1.0) * 100,
        'jitter_p50_ms': np.percentile(jitter, 50) * 1e3,
        'jitter_p99_ms': np.percentile(jitter, 99) * 1e3, 'jitter_max_ms': jitter.max() * 1e3,
        'latency_p50_ms': np.percentile(lat, 50) * 1e3 if len(lat) else float('nan'),
        'latency_p99_ms': np.percentile(lat, 99) * 1e3 if len(lat) else float('nan'),
        'latency_n': f'{len(lat)}/{len(sent)}',
        'cpu_pct': (cpu1 - cpu0) / (wall1 - wall0) * 100,
        'thread_cpu_pct': {k: (tcpu1[k] - tcpu0[k]) / (wall1 - wall0) * 100 for k in tcpu0},
        'bag_bytes': sum(f.stat().st_size for f in pathlib.Path(bag_dir, bag_name).glob('*.mcap'))
        if record and not floor else 0,
        'node_jitter_p99_ms': diag.get('publish_jitter_p99_ms', '?'),
        'node_jitter_max_ms': diag.get('publish_jitter_max_ms', '?'),
        'node_overruns': diag.get('overruns', '?'), 'node_max_lag_ms': diag.get('max_lag_ms', '?'),
        'recording': diag.get('recording', '?'), 'recorder_error': diag.get('recorder_error', ''),
        'exit_code': code,
    }


def free_run(context, duration: float) -> dict:
    """Only /diagnostics (1 Hz wall) is subscribed: a receiver of every output at 50x real time
    would compete with the node for the CPU and lag behind it."""
    listener = Listener(context, fast_topics=False)
    proc = start_node('-p', 'real_time_factor:=0.0')
    try:
        wait_clock(listener, proc, diag=True)
        listener.diags.clear()
        time.sleep(duration)
        deadline = time.monotonic() + 3
        while len(listener.diags) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        diags = list(listener.diags)
    finally:
        code = stop_node(proc)
        listener.close()
    (w0, d0), (w1, d1) = diags[0], diags[-1]
    sim0, sim1 = float(d0['sim_time_s']), float(d1['sim_time_s'])
    publishes = int(d1['publishes'])
    return {
        'speed_x_real_time': (sim1 - sim0) / (w1 - w0),
        'publishes': publishes, 'expected_publishes': int(round(sim1 * 100)) + 1,
        'exit_code': code,
    }


def report(rt: dict, record: bool) -> None:
    ok = lambda cond: 'ok' if cond else 'FAIL'   # noqa: E731
    print(f"real time, physics 1 kHz / publish 100 Hz, recording "
          f"{'on' if record else 'off'} ({rt['recording']}), {rt['duration_s']:.1f} s, load "
          f"average {rt['load']:.2f}:")
    print(f"  real-time factor         {rt['rtf']:.6f}  ({rt['rtf_error_pct']:+.4f} %)   "
          f"limit +-0.1 %   {ok(abs(rt['rtf_error_pct']) <= 0.1)}")
    print(f"  publish jitter p99       {rt['jitter_p99_ms']:.3f} ms (p50 {rt['jitter_p50_ms']:.3f},"
          f" max {rt['jitter_max_ms']:.3f}), /clock arrivals at this receiver   limit 1 ms   "
          f"{ok(rt['jitter_p99_ms'] <= 1.0)}")
    print(f"  node-side jitter p99     {rt['node_jitter_p99_ms']} ms (max {rt['node_jitter_max_ms']}),"
          f" the node's own publish instants (diagnostics)   limit 1 ms   "
          f"{ok(float(rt['node_jitter_p99_ms']) <= 1.0)}")
    print(f"  command latency p50      {rt['latency_p50_ms']:.3f} ms (p99 "
          f"{rt['latency_p99_ms']:.3f}, n {rt['latency_n']})   limit 11 ms   "
          f"{ok(rt['latency_p50_ms'] <= 11.0)}")
    print(f"  node CPU                 {rt['cpu_pct']:.2f} % of one core   limit 15 %   "
          f"{ok(rt['cpu_pct'] <= 15.0)}")
    print('  of it, by thread         ' + ', '.join(f'{k} {v:.2f} %'
                                                   for k, v in rt['thread_cpu_pct'].items()))
    if record:
        print(f"  bag                      {rt['bag_bytes'] / 1024:.0f} KiB")
    print(f"  node overruns {rt['node_overruns']}, max lag {rt['node_max_lag_ms']} ms, "
          f"recorder error '{rt['recorder_error']}', exit code {rt['exit_code']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='real-time run, wall seconds')
    ap.add_argument('--runs', type=int, default=1, help='real-time runs, one node each')
    ap.add_argument('--free-duration', type=float, default=10.0,
                    help='free-running (real_time_factor 0) run, wall seconds; 0 = none')
    ap.add_argument('--no-record', action='store_true', help='real-time run without recording')
    ap.add_argument('--realtime-priority', type=int, default=0, metavar='N',
                    help='simulation.realtime_priority of the node (SCHED_FIFO N; 0 = off)')
    ap.add_argument('--eps-command', choices=('off', 'on', 'alternate'), default='off',
                    help='answer every /clock with eps_motor_torque_cmd (alternate: off, on, ...)')
    ap.add_argument('--floor', action='store_true',
                    help='before each real-time run, measure the jitter floor (floor_publisher)')
    ap.add_argument('--floor-publisher', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('-p', '--param', action='append', default=[], metavar='NAME:=VALUE',
                    help='a node parameter for the real-time runs (repeatable)')
    ap.add_argument('--params-file', default=PARAMS_FILE[0],
                    help="the node's parameter file (e.g. config/limit_handling.yaml for MF tyres)")
    args = ap.parse_args()
    if args.floor_publisher:
        return floor_publisher()
    PARAMS_FILE[0] = args.params_file
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context)
    listener = Listener(context)
    bag_dir = tempfile.mkdtemp(prefix='vehicle_sim_bench_')
    runs, floors = [], []
    try:
        print(f'command: {" ".join([os.path.relpath(sys.executable), *sys.argv])}')
        print(f'machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}; '
              f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}')
        print(f'node parameters: {os.path.relpath(PARAMS_FILE[0], ROOT)} {" ".join(args.param)}')
        for i in range(args.runs):
            if args.floor:
                fl = realtime_run(listener, args.duration, False, bag_dir, floor=True)
                fl['load'] = os.getloadavg()[0]
                floors.append(fl)
                print(f"run {i + 1}/{args.runs}: floor (sleep + publish /clock only): receiver "
                      f"jitter p99 {fl['jitter_p99_ms']:.3f} ms, CPU {fl['cpu_pct']:.2f} %, "
                      f"load average {fl['load']:.2f}", flush=True)
            listener.eps_command = args.eps_command == 'on' or \
                (args.eps_command == 'alternate' and i % 2 == 1)
            rt = realtime_run(listener, args.duration, not args.no_record, bag_dir,
                              args.realtime_priority, tuple(args.param), bag_name=f'bench{i}')
            rt['load'] = os.getloadavg()[0]
            rt['eps_command'] = listener.eps_command
            runs.append(rt)
            if args.runs > 1:
                print(f"run {i + 1}/{args.runs}{' (EPS command)' if rt['eps_command'] else ''}: "
                      f"receiver publish jitter p99 "
                      f"{rt['jitter_p99_ms']:.3f} ms, node side {rt['node_jitter_p99_ms']} ms, "
                      f"node CPU {rt['cpu_pct']:.2f} %, load average {rt['load']:.2f}",
                      flush=True)
        listener.close()
        fr = free_run(context, args.free_duration) if args.free_duration > 0 else None
    finally:
        context.try_shutdown()
        shutil.rmtree(bag_dir, ignore_errors=True)
    for rt in runs:
        report(rt, not args.no_record)
    if args.runs > 1:
        met = sum(rt['jitter_p99_ms'] <= 1.0 for rt in runs)
        p99s = ', '.join(f"{rt['jitter_p99_ms']:.3f}" for rt in runs)
        print(f'receiver publish jitter p99 per run: {p99s} ms; <= 1 ms in {met} of {len(runs)}')
    if args.eps_command == 'alternate':
        for flag in (False, True):
            cpus = [rt['cpu_pct'] for rt in runs if rt['eps_command'] == flag]
            print(f"node CPU {'with' if flag else 'without'} the EPS command every period: "
                  + ', '.join(f'{c:.2f}' for c in cpus)
                  + (f' % (median {np.median(cpus):.2f} %)' if cpus else ''))
    if floors:
        p99s = ', '.join(f"{fl['jitter_p99_ms']:.3f}" for fl in floors)
        met = sum(fl['jitter_p99_ms'] <= 1.0 for fl in floors)
        print(f'floor (no simulation) receiver jitter p99 per run: {p99s} ms; <= 1 ms in {met} '
              f'of {len(floors)}')
    if fr is None:
        return
    ok = lambda cond: 'ok' if cond else 'FAIL'   # noqa: E731
    print(f"free running (real_time_factor 0), {args.free_duration:g} s:")
    print(f"  speed                    {fr['speed_x_real_time']:.1f} x real time   limit >= 50x   "
          f"{ok(fr['speed_x_real_time'] >= 50)}")
    print(f"  outputs published        {fr['publishes']} of {fr['expected_publishes']} 10 ms "
          f"periods of simulation time   {ok(fr['publishes'] == fr['expected_publishes'])}")
    print(f"  exit code {fr['exit_code']}")


if __name__ == '__main__':
    main()
