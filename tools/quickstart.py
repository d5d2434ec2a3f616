"""The README's main job: the simulator over ROS 2, an 80 km/h step steer, a bag, the closed forms.

1. starts `vehicle_sim_node` on config/default.yaml with recording on (its own ROS domain),
2. drives it with `vehicle_sim_maneuver step_steer --speed-kmh 80 --amplitude-deg 30`,
3. stops the node with SIGINT (the bag is finalised),
4. reads the bag back and prints the steady yaw rate, sideslip angle and steering-wheel torque and the
   response times beside the closed forms (vehicle_sim.analysis),
5. re-simulates the bag with `vehicle_sim_bag check`.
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

ROOT = pathlib.Path(__file__).resolve().parent.parent
BIN = pathlib.Path(sys.executable).parent
SPEED_KMH = 80.0
AMPLITUDE_DEG = 30.0


def read_float_topics(bag_dir: pathlib.Path, topics: tuple[str, ...]) -> dict[str, tuple[list, list]]:
    """(time s, value) series of std_msgs/Float64 topics, decoded with mcap-ros2-support."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    series = {t: ([], []) for t in topics}
    for path in sorted(bag_dir.glob('*.mcap')):
        with open(path, 'rb') as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for _, channel, message, decoded in reader.iter_decoded_messages(
                    topics=['/' + t for t in topics]):
                t, v = series[channel.topic.lstrip('/')]
                t.append(message.log_time * 1e-9)
                v.append(decoded.data)
    return series


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--params', default=str(ROOT / 'config' / 'default.yaml'))
    ap.add_argument('--bag', default=str(ROOT / 'bags' / 'quickstart_step_steer_80kmh'))
    args = ap.parse_args()

    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 230)))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    bag = pathlib.Path(args.bag)
    if bag.exists():
        shutil.rmtree(bag)
    bag.parent.mkdir(parents=True, exist_ok=True)

    print(f'vehicle_sim quick start (ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]}): {args.params}, '
          f'step steer {AMPLITUDE_DEG:g} deg at {SPEED_KMH:g} km/h, recording to {bag}')
    node = subprocess.Popen(
        [str(BIN / 'vehicle_sim_node'), '--ros-args', '--params-file', args.params,
         '-p', 'record:=true', '-p', f'record_dir:={bag.parent}', '-p', f'bag_name:={bag.name}'],
        env=env, cwd=ROOT)
    try:
        maneuver = subprocess.run(
            [str(BIN / 'vehicle_sim_maneuver'), 'step_steer', '--speed-kmh', str(SPEED_KMH),
             '--amplitude-deg', str(AMPLITUDE_DEG), '--params', args.params],
            env=env, cwd=ROOT, timeout=120)
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node_rc = node.wait(timeout=30)
        except subprocess.TimeoutExpired:
            node.kill()
            node_rc = node.wait()
    if maneuver.returncode != 0 or node_rc != 0:
        print(f'quick start failed: maneuver exit {maneuver.returncode}, node exit {node_rc}',
              file=sys.stderr)
        return 1

    from vehicle_sim import analysis, params

    p = params.load(args.params)
    v = SPEED_KMH / 3.6
    delta_h = math.radians(AMPLITUDE_DEG)
    s = read_float_topics(bag, ('yaw_rate', 'sideslip_angle', 'steering_wheel_torque',
                                'steering_wheel_angle'))
    t_end = s['yaw_rate'][0][-1]

    def steady(name: str) -> float:
        t, y = s[name]
        tail = [yi for ti, yi in zip(t, y) if ti > t_end - 1.0]
        return sum(tail) / len(tail)

    rows = [
        ('yaw rate', 'rad/s', steady('yaw_rate'), analysis.yaw_gain(p, v) * delta_h),
        ('sideslip angle', 'rad', steady('sideslip_angle'), analysis.sideslip_gain(p, v) * delta_h),
        ('steering-wheel torque', 'N m', steady('steering_wheel_torque'),
         analysis.steering_torque_gain(p, v) * delta_h),
    ]
    print(f'\nread back from the bag: steady state after the step ({p.steering.model} steering '
          'model) vs closed form (5.45, 5.21/5.22, 5.51):')
    print(f'  {"signal":24s} {"unit":6s} {"recorded":>12s} {"closed form":>12s} {"error":>9s}')
    for name, unit, rec, ref in rows:
        print(f'  {name:24s} {unit:6s} {rec:12.6f} {ref:12.6f} {100 * (rec - ref) / ref:8.4f} %')
    # both topics are published at the same stamps: align them on time
    angle_at = dict(zip(*s['steering_wheel_angle']))
    t_yaw, yaw = s['yaw_rate']
    common = [i for i, ti in enumerate(t_yaw) if ti in angle_at]
    measured = analysis.step_response_measures([t_yaw[i] for i in common],
                                               [angle_at[t_yaw[i]] for i in common],
                                               [yaw[i] for i in common])
    ideal = analysis.step_response(p, v)
    print('\nyaw-rate step response [s]: this run (its steering ramp and level) vs an ideal step '
          'at the analytic level')
    for key in ('response_time_63', 'response_time_90', 'peak_time', 'overshoot'):
        rec, ref = getattr(measured, key), getattr(ideal, key)
        fmt = (lambda x: 'n/a' if x is None else f'{x:.4f}')
        print(f'  {key:18s} {fmt(rec):>10s} {fmt(ref):>10s}')

    print(f'\nre-simulating the bag: vehicle_sim_bag check {bag}')
    check = subprocess.run([str(BIN / 'vehicle_sim_bag'), 'check', str(bag)], cwd=ROOT)
    return check.returncode


if __name__ == '__main__':
    sys.exit(main())
