"""vehicle_sim_maneuver: drive the simulator through a named manoeuvre (vehicle_sim/maneuvers.py).

Live (default): publishes std_msgs/msg/Float64 on the relative topics speed_cmd and
steering_wheel_angle_cmd or steering_wheel_torque_cmd (SI units) at --publish-rate-hz. It waits
until the simulator is up (its odom is arriving and it subscribes to the command topics), then
times the profile in simulation time when /clock is published (so real_time_factor 0 works) and
in wall-clock time otherwise. The profile starts once the car has reached the manoeuvre speed.
Exits 0 when the manoeuvre is done, printing the final outputs (beside the closed forms when
--params names the simulator's params file).

Offline (--offline --params FILE -o BAG): the same manoeuvre, commands and rate, run in-process
through vehicle_sim.session.Session as fast as possible, recorded (vehicle_sim.ros.offline.run_into_bag)
into the bag format the node writes. No DDS.

Bad options give a one-line error and exit code 2; a simulator that does not appear exits 1; a
run that diverged or went unstable (status bits above critical speed, diverged, unstable in free
control) prints its summary and exits 3. The summary says whether and when the run left the
linear range (|ay| > 4 m/s^2). Offline runs start at the manoeuvre's speed unless
--from-initial-speed.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any, Callable, Optional, Sequence

from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, UInt32

from .. import analysis, maneuvers, model
from ..cli import ArgumentParser, error, run
from ..constants import DEG, KMH
from ..errors import NoResult, UsageError
from ..input_limits import MAX_SPEED
from ..maneuvers import ANGLE, TORQUE, Command, Maneuver, ManeuverError, Runner
from ..params import Params, load
from . import runtime
from .offline import run_into_bag

PROG = 'vehicle_sim_maneuver'
EXIT_UNSTABLE = 3            # the manoeuvre ran, but diverged or went unstable
PUBLISH_RATE_HZ = 100.0      # commands per second (simulation time when /clock is there)
WAIT_TIMEOUT = 30.0          # s (wall clock) for the simulator to appear or to go on publishing
DISCOVERY_GRACE = 0.5        # s (wall clock) between seeing the simulator and starting
STEADY_MARGIN = 1.0          # s: final values count as steady this long after the last change
STEERING_TOPIC = {ANGLE: 'steering_wheel_angle_cmd', TORQUE: 'steering_wheel_torque_cmd'}
# human-facing variants of SI options: (suffix, factor to SI, unit label); angle mode only for deg
HUMAN_UNITS = {'command': ('-deg', DEG, 'deg'),
               'command/s': ('-deg-s', DEG, 'deg/s'),
               'm/s': ('-kmh', KMH, 'km/h')}
SUMMARY_SIGNALS = ('yaw_rate', 'sideslip_angle', 'steering_wheel_torque', 'steering_wheel_angle')


def _flag(name: str) -> str:
    return '--' + name.replace('_', '-')


def _parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog=PROG, description='Drive vehicle_sim through a manoeuvre (SI units; '
                     '-deg and -kmh variants for people). Topics are relative: use '
                     '--ros-args -r __ns:=/car1 for a namespaced car.')
    sub = parser.add_subparsers(dest='maneuver', metavar='MANEUVER', required=True)
    for mtype in maneuvers.MANEUVERS.values():
        p = sub.add_parser(mtype.name, help=f'{mtype.standard}: {mtype.doc}',
                           description=f'{mtype.standard}: {mtype.doc}.')
        for option in mtype.all_options:
            if option.name == 'mode':
                p.add_argument('--mode', choices=mtype.modes, default=mtype.modes[0],
                               help=option.doc + f' (default {mtype.modes[0]})')
                continue
            group = p.add_mutually_exclusive_group()
            unit = option.unit.replace('command', 'rad or N m')
            default = mtype.default(option, ANGLE)
            shown = '' if default is None or isinstance(option.default, dict) \
                else f' (default {default:g})'
            group.add_argument(_flag(option.name), type=float, metavar=unit.replace(' ', '_'),
                               help=f'{option.doc} [{unit}]' + shown)
            if option.unit in HUMAN_UNITS:
                suffix, _, label = HUMAN_UNITS[option.unit]
                group.add_argument(_flag(option.name) + suffix, type=float, metavar=label,
                                   dest=option.name + suffix.replace('-', '_'),
                                   help=f'the same in {label}')
        p.add_argument('--publish-rate-hz', type=float, default=PUBLISH_RATE_HZ, metavar='Hz',
                       help=f'command rate, Hz (default {PUBLISH_RATE_HZ:g})')
        p.add_argument('--wait-timeout', type=float, default=WAIT_TIMEOUT, metavar='s',
                       help=f'wall-clock seconds to wait for the simulator (default '
                            f'{WAIT_TIMEOUT:g})')
        p.add_argument('--params', metavar='FILE', action='append',
                       help="the simulator's params file(s): closed forms in the summary; "
                            'required with --offline')
        p.add_argument('--offline', action='store_true',
                       help='run in-process without ROS as fast as possible, into a bag')
        p.add_argument('-o', '--output', metavar='BAG', help='bag directory (with --offline)')
        p.add_argument('--from-initial-speed', action='store_true',
                       help='offline: start at the params file\'s simulation.initial_speed and '
                            'reach the manoeuvre speed first (default: start at the manoeuvre '
                            'speed)')
    return parser


def parse(argv: Sequence[str]) -> tuple[Maneuver, argparse.Namespace]:
    """Options (without ROS arguments) -> the manoeuvre and the run options; UsageError if bad."""
    args = _parser().parse_args(list(argv))
    mtype = maneuvers.MANEUVERS[args.maneuver]
    given = {'mode': args.mode}
    for option in mtype.all_options[1:]:
        value = getattr(args, option.name)
        if option.unit in HUMAN_UNITS:
            suffix, factor, label = HUMAN_UNITS[option.unit]
            human = getattr(args, option.name + suffix.replace('-', '_'))
            if human is not None:
                if label.startswith('deg') and args.mode != ANGLE:
                    raise UsageError(f'{_flag(option.name)}{suffix} is for angle mode; in torque '
                                     f'mode give {_flag(option.name)} in '
                                     f'{option.unit_for(TORQUE)}')
                value = human * factor
        given[option.name] = value
    try:
        maneuver = mtype.build(given)
    except ManeuverError as exc:
        raise UsageError(str(exc)) from None
    if not (math.isfinite(args.publish_rate_hz) and args.publish_rate_hz > 0):
        raise UsageError(f'--publish-rate-hz = {args.publish_rate_hz:g} must be > 0')
    if not (math.isfinite(args.wait_timeout) and args.wait_timeout > 0):
        raise UsageError(f'--wait-timeout = {args.wait_timeout:g} must be > 0')
    if maneuver.speed > MAX_SPEED:
        raise UsageError(f'{maneuver.name}: option \'speed\' = {maneuver.speed:g} m/s is above the '
                         f'simulator\'s {MAX_SPEED:g} m/s')
    if args.offline and not (args.params and args.output):
        raise UsageError('--offline needs --params FILE and -o BAG')
    if args.output and not args.offline:
        raise UsageError('-o BAG is for --offline runs (the node records live runs itself)')
    if args.from_initial_speed and not args.offline:
        raise UsageError('--from-initial-speed is for --offline runs (a live car has its speed)')
    return maneuver, args


def commands(command: Command) -> list[tuple[str, float]]:
    """The (topic, value) pairs to send for one command: the speed first."""
    return [('speed_cmd', command.speed), (STEERING_TOPIC[command.mode], command.value)]


def closed_form(params: Params, speed: float, command: Command) -> Optional[dict]:
    """Steady yaw rate, sideslip, steering-wheel torque and angle for a constant command.

    The closed forms of the analytic steering level (vehicle_sim.analysis: 5.45, sideslip gain,
    5.51); None where the car has no stable steady state, and at or below
    vehicle.kinematic_speed, where the simulator blends in the kinematic model.
    """
    gain = analysis.yaw_gain(params, speed)
    sideslip_gain = analysis.sideslip_gain(params, speed)
    torque_gain = analysis.steering_torque_gain(params, speed)
    # (each None above the critical speed, where the car has no steady state)
    if gain is None or sideslip_gain is None or torque_gain is None \
            or speed <= params.vehicle.kinematic_speed:
        return None
    if command.mode == ANGLE:
        angle = command.value
    else:
        angle = command.value / torque_gain
    return {'yaw_rate': gain * angle,
            'sideslip_angle': sideslip_gain * angle,
            'steering_wheel_torque': torque_gain * angle,
            'steering_wheel_angle': angle}


def summary(maneuver: Maneuver, final: dict, params: Optional[Params]) -> str:
    """Final simulated values beside the steady-state closed forms, as printable lines."""
    command = maneuver.command(maneuver.duration)
    unit = maneuvers.COMMAND_UNITS[command.mode]
    lines = [f'{maneuver.name} at {maneuver.speed:.4g} m/s ({maneuver.speed * 3.6:.4g} km/h), '
             f'final command: {command.mode} {command.value:.6g} {unit}']
    steady = maneuver.constant_after + STEADY_MARGIN <= maneuver.duration
    expected = closed_form(params, maneuver.speed, command) if params and steady else None
    if params is None:
        note = 'closed forms need --params FILE'
    elif not steady:
        note = 'the command was still changing: final values are not steady, no closed forms'
    elif expected is None:
        note = 'no stable linear steady state at this speed (above the critical speed, or ' \
               'at or below vehicle.kinematic_speed): no closed forms'
    else:
        note = 'closed forms: analytic steering level (5.45, 5.51, sideslip gain; ' \
               'vehicle_sim.analysis)'
    header = f"{'signal':<30}{'simulated':>14}"
    lines.append(header if expected is None else f"{header}{'closed form':>14}{'deviation':>11}")
    for name in SUMMARY_SIGNALS:
        label = f'{name} [{model.OUTPUT_UNITS[model.OUTPUT_NAMES.index(name)]}]'
        row = f'{label:<30}{final[name]:>14.6g}'
        if expected is not None:
            ref = expected[name]
            dev = f'{100 * (final[name] - ref) / abs(ref):+.3f} %' if ref != 0.0 else ''
            row += f'{ref:>14.6g}{dev:>11}'
        lines.append(row)
    lines.append(note)
    lines += run_notes(final, params is None or params.tyres.model == 'linear')
    return '\n'.join(lines)


def run_notes(final: dict, linear_tyres: bool = True) -> list[str]:
    """Whether the run left the linear range, and whether it went unstable (status bits). The
    linear range is a linear-tyre car's limit of validity only: a Magic Formula car is modelled
    beyond it, so its runs get no linear-range note (the bit is set all the same)."""
    seen = int(final.get('status_seen') or 0)
    out = []
    left = final.get('left_linear_range_at')
    if not linear_tyres:
        pass
    elif left is not None:
        out.append(f'left the linear range (|ay| > {model.LINEAR_RANGE_LAT_ACC:g} m/s^2) '
                   f'{left:.3f} s after the profile started: the linear model is not valid '
                   'beyond it')
    elif 'status_seen' in final:
        out.append(f'stayed in the linear range (|ay| <= {model.LINEAR_RANGE_LAT_ACC:g} m/s^2)')
    bad = [text for bit, text in model.STATUS_NAMES.items() if seen & bit & model.STATUS_UNSTABLE]
    if bad:
        out.append('the run went unstable: ' + ', '.join(bad))
    return out


def unstable(final: dict) -> bool:
    return bool(int(final.get('status_seen') or 0) & model.STATUS_UNSTABLE)


# ----- offline -----------------------------------------------------------------------------

def run_offline(maneuver: Maneuver, params: Params, bag: str, rate_hz: float,
                from_initial_speed: bool = False) -> dict:
    """Run the manoeuvre through a Session into a bag; returns the final outputs by name
    (plus 'status_seen', the OR of every status, and 'left_linear_range_at', s or None).

    The car starts at the manoeuvre's speed (simulation.initial_speed replaced) unless
    from_initial_speed.

    Commands go in at every 1/rate_hz of simulation time, applied at that step boundary;
    /diagnostics are recorded once per simulated second.
    """
    if not from_initial_speed:      # start at the manoeuvre's speed, not at 80 km/h
        params = params.replace(**{'simulation.initial_speed': maneuver.speed})
    rate = params.simulation.physics_rate_hz
    steps = round(rate / rate_hz)
    if steps < 1 or abs(steps * rate_hz - rate) > 1e-9 * rate:
        raise UsageError(f'--publish-rate-hz = {rate_hz:g} must divide '
                         f'simulation.physics_rate_hz = {rate:g}')
    runner = Runner(maneuver)

    def drive(session):
        k = 0
        y = session.outputs
        while (command := runner.command(
                k * session.h_ns * 1e-9, float(session.x[model.X_SPEED]),
                (y[model.Y_SW_ANGLE], y[model.Y_SW_TORQUE]))) is not None:
            yield k, list(commands(command))
            k += steps

    session = run_into_bag(params, bag, drive)
    final = dict(zip(model.OUTPUT_NAMES, session.outputs))
    left = session.left_linear_range_at
    final.update(status_seen=session.status_seen, left_linear_range_at=None if left is None
                 else left - (runner.start or 0.0))      # s since the profile started
    return final


# ----- live --------------------------------------------------------------------------------

def run_live(maneuver: Maneuver, rate_hz: float, wait_timeout: float, argv: Sequence[str]) -> dict:
    """Publish the manoeuvre to a running simulator; returns its final outputs by name."""
    with runtime.running(argv, signals=True):
        node = ManeuverPublisher(maneuver, rate_hz, wait_timeout)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while node.result is None:
            executor.spin_once(timeout_sec=0.1)
            node.check_timeout()
        executor.shutdown()
        node.destroy_node()
        if isinstance(node.result, Exception):
            raise node.result
        return node.result


class ManeuverPublisher(Node):
    """Publishes a manoeuvre's commands once the simulator is up, timed by its /clock if any."""

    def __init__(self, maneuver: Maneuver, rate_hz: float, wait_timeout: float):
        super().__init__('vehicle_sim_maneuver')
        self.runner = Runner(maneuver)
        self.period = 1.0 / rate_hz
        self.wait_timeout = wait_timeout
        # final outputs or an Exception: the spin loop ends
        self.result: dict[str, Any] | Exception | None = None
        self.speed: float | None = None             # m/s, from odom
        self.final: dict[str, float] = {}           # latest SUMMARY_SIGNALS values
        self.sim_time: float | None = None          # s, from /clock
        self.ready_since: float | None = None       # wall time at which the simulator was up
        self.clock_source: str | None = None        # 'sim' or 'wall' once the profile started
        self.wall_start = 0.0
        self.next_tick: float | None = None
        self.ended: float | None = None     # wall time at which the profile's duration was over
        self.last_heard = time.monotonic()
        self.pubs = {name: self.create_publisher(Float64, name, 10)
                     for name in ('speed_cmd', *STEERING_TOPIC.values())}
        self.create_subscription(Odometry, 'odom', self._on_odom, 10)
        self.create_subscription(Clock, '/clock', self._on_clock, 10)
        self.status_seen = 0
        self.left_linear_range_at: float | None = None    # s of the profile
        self.create_subscription(UInt32, 'status', self._on_status, 10)
        for name in SUMMARY_SIGNALS:
            self.create_subscription(Float64, name, self._keep_final(name), 10)
        self.create_timer(self.period, self._on_wall_timer)
        self.create_timer(0.02, self._poll_ready)

    def _keep_final(self, name: str) -> Callable[[Float64], None]:
        """The callback that keeps the latest value of SUMMARY_SIGNALS' `name`."""
        def keep(msg: Float64) -> None:
            self.final[name] = msg.data
        return keep

    def _on_odom(self, msg):
        twist = msg.twist.twist.linear
        self.speed = math.hypot(twist.x, twist.y)
        self.last_heard = time.monotonic()

    def _on_status(self, msg):
        if self.runner.start is None:
            return                          # before the profile: not part of the run
        self.status_seen |= msg.data
        if msg.data & model.STATUS_BEYOND_LINEAR_RANGE and self.left_linear_range_at is None:
            now = self.sim_time if self.clock_source == 'sim' else \
                time.monotonic() - self.wall_start
            self.left_linear_range_at = now - self.runner.start

    def _on_clock(self, msg):
        self.sim_time = msg.clock.sec + 1e-9 * msg.clock.nanosec
        if self.clock_source == 'sim':
            self._tick(self.sim_time)

    def _on_wall_timer(self):
        if self.clock_source == 'wall':
            self._tick(time.monotonic() - self.wall_start)

    def _poll_ready(self):
        """Up = odom arrives and every command topic has a subscriber. Then, for DISCOVERY_GRACE,
        send the profile's t = 0 command (so the simulator's side of discovery completes before
        anything that matters is sent), and time the profile by /clock if it has appeared."""
        if self.clock_source is not None:
            return
        if self.ready_since is None:
            if self.speed is not None and all(p.get_subscription_count() > 0
                                              for p in self.pubs.values()):
                self.ready_since = time.monotonic()
            return
        if time.monotonic() - self.ready_since < DISCOVERY_GRACE:
            self._publish(self.runner.maneuver.command(0.0))
        elif self.sim_time is not None:
            self.clock_source = 'sim'
            self.get_logger().info('simulator up: timing the manoeuvre in simulation time '
                                   '(/clock)')
        else:
            self.clock_source = 'wall'
            self.wall_start = time.monotonic()
            self.get_logger().info('simulator up, no /clock: timing the manoeuvre in wall-clock '
                                   'time')
            self._tick(0.0)

    def _publish(self, command: Command):
        for name, value in commands(command):
            self.pubs[name].publish(Float64(data=float(value)))

    def _tick(self, now: float):
        """Publish the command for time `now` if a publish period has passed."""
        if self.next_tick is not None and now < self.next_tick:
            return
        self.next_tick = now + self.period
        assert self.speed is not None, 'the profile is timed once odom arrived (_poll_ready)'
        if self.ended is None and self.runner.start is not None \
                and now - self.runner.start > self.runner.maneuver.duration:
            self.ended = time.monotonic()
        command = self.runner.command(now, self.speed, (self.final.get('steering_wheel_angle'),
                                                         self.final.get('steering_wheel_torque')))
        if command is None:
            missing = [n for n in SUMMARY_SIGNALS if n not in self.final]
            self.result = NoResult(f'no {missing[0]} received from the simulator') \
                if missing else dict(self.final, status_seen=self.status_seen,
                                     left_linear_range_at=self.left_linear_range_at)
            return
        self._publish(command)

    def check_timeout(self):
        if self.result is not None:
            return
        now = time.monotonic()
        if now - self.last_heard > self.wait_timeout:
            what = 'no simulator seen' if self.speed is None else \
                'the simulator stopped publishing'
            odom = self.resolve_topic_name('odom')
            self.result = NoResult(f'{what} ({odom}) for {self.wait_timeout:g} s')
        elif self.ended is not None and now - self.ended > self.wait_timeout:
            self.result = NoResult('the simulator did not show the final command within '
                                       f'{self.wait_timeout:g} s')


def _main(argv: list[str]) -> int:
    maneuver, args = parse(remove_ros_args(argv)[1:])
    params = load(*args.params) if args.params else None
    if args.offline:
        assert params is not None, 'parse() requires --params with --offline'
        final = run_offline(maneuver, params, args.output, args.publish_rate_hz,
                            args.from_initial_speed)
        print(f'offline run written to {args.output}')
    else:
        final = run_live(maneuver, args.publish_rate_hz, args.wait_timeout, argv)
    print(summary(maneuver, final, params))
    if unstable(final):
        error(PROG, 'the run diverged or went unstable (see the summary)')
        return EXIT_UNSTABLE
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    return run(PROG, _main, list(sys.argv if argv is None else argv),
               interrupted='interrupted before the manoeuvre ended',
               interrupts=(ExternalShutdownException,))


if __name__ == '__main__':
    sys.exit(main())
