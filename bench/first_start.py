#!/usr/bin/env python3
"""First start of vehicle_sim_node: wall time from launching the executable to the first /yaw_rate
message received over DDS (target: <= 2 s after an install: bootstrap, colcon build, pip).

    .venv/bin/python bench/first_start.py              # 3 starts with the cache bootstrap filled
    .venv/bin/python bench/first_start.py --cold       # also 1 start after deleting numba's cache
                                                       # (what a start cost before bootstrap filled
                                                       # it); the cache is filled again afterwards
    .venv/bin/python bench/first_start.py --colcon     # colcon build of a copy of the sources into
                                                       # a temp dir (setup.py's install hook
                                                       # compiles the kernels there), then the
                                                       # installed node, no params file, 3 starts
    .venv/bin/python bench/first_start.py --pip        # pip install . into a scratch venv (this
                                                       # venv's packages on its path): one start
                                                       # as installed (numba compiles, the node
                                                       # says so), then vehicle_sim_compile once,
                                                       # then 3 starts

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
import shutil
import signal
import subprocess
import sys
import sysconfig
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 230)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
NOT_SOURCES = ('.git', '.venv', 'build', 'install', 'log', 'bags', 'results', 'out',
               '.pytest_cache', '.hypothesis')      # at the top only: vehicle_sim/bags is source
EVERYWHERE = shutil.ignore_patterns('__pycache__', '*.egg-info')


def not_sources(folder: str, names: list[str]) -> set[str]:
    top = {n for n in names if n in NOT_SOURCES} if pathlib.Path(folder) == ROOT else set()
    return top | EVERYWHERE(folder, names)

import rclpy  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402


def first_message_s(node, cmd: list[str], env=None, said: list | None = None,
                    timeout: float = 180.0) -> tuple[float, float]:
    """(seconds from launching cmd to the first /yaw_rate, the node's CPU seconds: start, first
    periods, stop; a figure load does not stretch as it does wall time); said gets the node's
    log lines."""
    got = []
    sub = node.create_subscription(Float64, '/yaw_rate', lambda m: got.append(time.monotonic()),
                                   QoSProfile(depth=10))
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=tempfile.gettempdir())
    try:
        while not got and time.monotonic() - t0 < timeout and proc.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.01)
        if not got:
            raise SystemExit(f'no /yaw_rate within {timeout:g} s (exit {proc.poll()}): '
                             f'{proc.stderr.read() if proc.poll() is not None else ""}')
        wall = got[0] - t0
    finally:
        cpu = float('nan')
        if proc.returncode is None:          # not reaped yet: its resource usage is ours to read
            proc.send_signal(signal.SIGINT)
            err = proc.stderr.read()
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
            cpu = usage.ru_utime + usage.ru_stime
        else:
            err = proc.stderr.read()
        if said is not None:
            said += err.splitlines()
        node.destroy_subscription(sub)
        time.sleep(0.5)     # let the node's DDS participant leave before the next start
    return wall, cpu


def colcon_install(work: pathlib.Path) -> tuple[pathlib.Path, dict]:
    """colcon build of a copy of the sources (as test_colcon.py does); (the installed node, the
    environment after sourcing install/local_setup.sh)."""
    src = work / 'src' / 'vehicle_sim'
    shutil.copytree(ROOT, src, ignore=not_sources)
    colcon = pathlib.Path(sys.executable).parent / 'colcon'
    t0 = time.monotonic()
    subprocess.run([str(colcon), '--log-base', str(work / 'log'), 'build', '--base-paths',
                    str(work / 'src'), '--build-base', str(work / 'build'), '--install-base',
                    str(work / 'install')], cwd=work, check=True, stdout=subprocess.DEVNULL)
    print(f'colcon build (kernels compiled by the install hook): {time.monotonic() - t0:.1f} s',
          flush=True)
    out = subprocess.run(['bash', '-c', f'. "{work}/install/local_setup.sh" && env -0'],
                         capture_output=True, check=True).stdout.decode()
    env = dict(item.split('=', 1) for item in out.split('\0') if '=' in item)
    return work / 'install/vehicle_sim/lib/vehicle_sim/vehicle_sim_node', env


def pip_install(work: pathlib.Path) -> pathlib.Path:
    """`pip install .` into a scratch venv that sees this venv's packages (a .pth file), so only
    vehicle_sim itself is new; returns the scratch venv's bin/."""
    venv = work / 'venv'
    subprocess.run([sys.executable, '-m', 'venv', str(venv)], check=True)
    site = pathlib.Path(subprocess.run(
        [str(venv / 'bin/python'), '-c', 'import sysconfig; print(sysconfig.get_paths()["purelib"])'],
        capture_output=True, text=True, check=True).stdout.strip())
    (site / 'vehicle_sim_deps.pth').write_text(sysconfig.get_paths()['purelib'] + '\n')
    src = work / 'src'
    shutil.copytree(ROOT, src, ignore=not_sources)
    t0 = time.monotonic()
    subprocess.run([str(venv / 'bin/python'), '-m', 'pip', 'install', '--quiet', '--no-deps',
                    str(src)], check=True)
    print(f'pip install .: {time.monotonic() - t0:.1f} s', flush=True)
    return venv / 'bin'


def report(label: str, runs: list[tuple[float, float]]) -> None:
    times = [wall for wall, _ in runs]
    print(f'{label}: ' + ', '.join(f'{t:.2f}' for t in times)
          + f' s to the first /yaw_rate (best {min(times):.2f}, worst {max(times):.2f}); node CPU '
          + ', '.join(f'{c:.2f}' for _, c in runs) + ' s', flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=3, help='warm starts to time')
    ap.add_argument('--cold', action='store_true',
                    help='also time one start with numba cache deleted (refilled afterwards)')
    ap.add_argument('--colcon', action='store_true', help='after a colcon build (no params file)')
    ap.add_argument('--pip', action='store_true', help='after pip install . (no params file)')
    args = ap.parse_args()
    exe = str(pathlib.Path(sys.executable).parent / 'vehicle_sim_node')
    bench_cmd = [exe, '--ros-args', '--params-file', str(ROOT / 'config/default.yaml')]
    rclpy.init()
    node = rclpy.create_node('first_start_bench')
    try:
        if args.colcon or args.pip:
            with tempfile.TemporaryDirectory(prefix='first_start_') as tmp:
                if args.colcon:
                    installed, env = colcon_install(pathlib.Path(tmp) / 'colcon')
                    said: list[str] = []
                    times, reference = [], []
                    for _ in range(args.repeat):    # alternating with this venv's node: same load
                        times.append(first_message_s(node, [str(installed)], env, said))
                        reference.append(first_message_s(node, bench_cmd))
                    compiled = any('compiling the model' in line for line in said)
                    report('after colcon build, no params file'
                           + (' (the node compiled!)' if compiled else ''), times)
                    report('   alternating with: this venv, bootstrap\'s cache, default.yaml',
                           reference)
                if args.pip:
                    bin_dir = pip_install(pathlib.Path(tmp) / 'pip')
                    said = []
                    first, first_cpu = first_message_s(node, [str(bin_dir / 'vehicle_sim_node')],
                                                       None, said)
                    compiling = [line for line in said if 'kernels' in line]
                    print(f'after pip install, first start: {first:.2f} s (node CPU {first_cpu:.2f}'
                          ' s); the node said: '
                          + (' | '.join(compiling) or 'nothing about kernels'), flush=True)
                    for f in bin_dir.parent.rglob('vehicle_sim/model/__pycache__/*.nb[ci]'):
                        f.unlink()      # as installed again: the one-time command's turn
                    t0 = time.monotonic()
                    subprocess.run([str(bin_dir / 'vehicle_sim_compile')], check=True)
                    print(f'vehicle_sim_compile: {time.monotonic() - t0:.1f} s', flush=True)
                    report('after pip install + vehicle_sim_compile, no params file',
                           [first_message_s(node, [str(bin_dir / 'vehicle_sim_node')])
                            for _ in range(args.repeat)])
            return
        if args.cold:
            for f in (ROOT / 'vehicle_sim').rglob('__pycache__/*.nb[ci]'):
                f.unlink()
            wall, cpu = first_message_s(node, bench_cmd)
            print(f'cold start (numba compiles): {wall:.2f} s to the first /yaw_rate (node CPU '
                  f'{cpu:.2f} s)', flush=True)
        report('start with the cache bootstrap fills',
               [first_message_s(node, bench_cmd) for _ in range(args.repeat)])
    finally:
        node.destroy_node()
        rclpy.shutdown()
    if args.cold:
        subprocess.run([sys.executable, str(ROOT / 'tools/warm_numba_cache.py')], check=True)


if __name__ == '__main__':
    main()
