"""vehicle_sim_bag: inspect, replay, check, export, recover and record rosbag2 MCAP bags.

    vehicle_sim_bag info BAG
    vehicle_sim_bag play BAG [--rate R] [--topics T ...] [--clock [HZ]] [--loop] [--remap A:=B]
    vehicle_sim_bag check BAG [--plot out.png] [--rtol 1e-9]
    vehicle_sim_bag export BAG --csv DIR [--topics T ...]
    vehicle_sim_bag recover BAG
    vehicle_sim_bag record -o DIR TOPIC ... | --all

BAG is a bag directory (metadata.yaml + .mcap files) or a single .mcap file. Errors are one line
on stderr (exit 2); `check` exits 1 when the re-simulation does not match. See docs/bags.md.
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import posixpath
import signal
import sys
import time

from ..cli import ArgumentParser, run
from ..errors import EXIT_FAILED as EXIT_MISMATCH, EXIT_OK
from ..progress import Progress
from ..ros import runtime
from .reader import BagError, BagReader
PROGRESS_MIN_BYTES = 16 << 20     # auto progress bar from this compressed size on


def _progress(total: int, label: str, mode: str | None = 'auto') -> Progress:
    """The bar of --progress (always), --no-progress (never) or neither (auto: a big bag)."""
    return Progress(total, label, mode == 'always' or (mode != 'never' and
                                                       total >= PROGRESS_MIN_BYTES))


def _fmt_size(n: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.0f} {unit}' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024
    return f'{n} B'


# ---------------------------------------------------------------- info

def cmd_info(args) -> int:
    with BagReader(args.bag) as bag:
        comps = sorted({c.compression or 'none' for f in bag.files for c in f.chunks})
        print(f'bag:       {bag.path} ({len(bag.files)} file{"s" * (len(bag.files) != 1)}, '
              f'{_fmt_size(bag.size)}, mcap, chunks: {", ".join(comps) or "none"})')
        libs = sorted({f.library for f in bag.files})
        print(f'written by: {", ".join(libs)}')
        d = bag.duration_ns * 1e-9
        print(f'duration:  {d:.3f} s  (log time {bag.start_ns * 1e-9:.3f} .. '
              f'{bag.end_ns * 1e-9:.3f} s)')
        print(f'messages:  {bag.message_count}')
        _print_losses(bag)
        if args.verify:
            prog = _progress(sum(c.compressed_size for f in bag.files for c in f.chunks), 'verify',
                            args.progress)
            n = bag.verify(prog)
            prog.finish()
            print(f'integrity: ok ({n} chunk{"s" * (n != 1)} decompressed, CRCs checked)')
        print('topics:')
        w = max([len(t) for t in bag.topics] + [10])
        wt = max([len(t.type) for t in bag.topics.values()] + [10])
        for name, t in sorted(bag.topics.items()):
            rate = f'{(t.count - 1) / d:8.1f} Hz' if d > 0 and t.count > 2 else ''
            print(f'  {name:<{w}}  {t.type:<{wt}}  {t.count:>9}  {rate}')
        heads = bag.metadata_named('vehicle_sim')
        if not heads:
            print('vehicle_sim: no "vehicle_sim" metadata record (not a vehicle_sim bag)')
            return EXIT_OK
        _print_params(heads[0], bag)
    return EXIT_OK


def _print_losses(bag: BagReader) -> None:
    """What `recover` could not keep, from its vehicle_sim.recovered records."""
    from .check import recovered_losses
    from .recover import span_text
    try:
        losses = recovered_losses(bag)
    except BagError as exc:
        print(f'recovered: {exc}')
        return
    for a, b, fname in losses:
        print(f'recovered: {fname} lost the data of {span_text(a, b)} (vehicle_sim_bag recover)')


def _print_params(head: dict, bag: BagReader) -> None:
    from ..params import SCHEMA, ParameterError, flat_from_yaml_text, from_flat
    print(f'vehicle_sim: model version {head.get("model_version", "?")}, physics rate '
          f'{head.get("physics_rate_hz", "?")} Hz, start step {head.get("start_step", "0")}')
    try:
        p = from_flat(flat_from_yaml_text(head.get('params_yaml', ''), 'params_yaml'))
    except ParameterError as exc:
        print(f'  parameters: cannot read ({exc})')
        return
    flat = p.to_flat()
    keys = ('steering.model', 'vehicle.mass', 'vehicle.yaw_inertia', 'vehicle.cg_to_front_axle',
            'vehicle.cg_to_rear_axle', 'tyres.cornering_stiffness_front',
            'tyres.cornering_stiffness_rear', 'steering.ratio', 'steering.assist_ratio',
            'simulation.initial_speed', 'publish_rate_hz')
    print('  parameters: ' + ', '.join(f'{k}={_val(flat[k])}' for k in keys if k in flat))
    defaults = {s.name: s.default for s in SCHEMA}
    changed = [k for k, v in flat.items()
               if k not in keys and defaults.get(k) is not None
               and _norm_val(v) != _norm_val(defaults[k])]
    if changed:
        print('  other non-default: ' + ', '.join(f'{k}={_val(flat[k])}' for k in changed))
    pc = bag.metadata_named('vehicle_sim.params_change')
    rs = bag.metadata_named('vehicle_sim.reset')
    if pc:
        print(f'  parameter changes: {len(pc)} (at steps '
              f'{", ".join(m.get("step", "?") for m in pc[:10])}{" ..." * (len(pc) > 10)})')
    if rs:
        print(f'  resets: {len(rs)} (at steps '
              f'{", ".join(m.get("step", "?") for m in rs[:10])}{" ..." * (len(rs) > 10)})')
    x0 = head.get('initial_state', '')
    print(f'  initial state: {x0[:100]}{"..." * (len(x0) > 100)}')


def _norm_val(v):
    return tuple(v) if isinstance(v, (list, tuple)) else v


def _val(v) -> str:
    if isinstance(v, float):
        return f'{v:g}'
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_val(x) for x in v) + ']'
    return str(v)


# ---------------------------------------------------------------- check

def cmd_check(args) -> int:
    from .check import check, plot
    with BagReader(args.bag) as bag:
        prog = _progress(sum(c.compressed_size for f in bag.files for c in f.chunks), 'check',
                        args.progress)
        t0 = time.perf_counter()
        result = check(bag, rtol=args.rtol, progress=prog)
        prog.finish()
        dt = time.perf_counter() - t0
    w = max([len(s.name) for s in result.signals] + [6])
    print(f'{"signal":<{w}}  {"samples":>8}  {"max |error|":>11}  {"peak":>10}  '
          f'{"relative":>9}  result')
    for s in result.signals:
        print(f'{s.name:<{w}}  {len(s.times):>8}  {s.max_error:>11.3g}  {s.peak:>10.4g}  '
              f'{s.relative:>9.2g}  {"ok" if s.ok else "MISMATCH"}')
    for note in result.notes:
        print(f'note: {note}')
    bad = [s for s in result.signals if not s.ok]
    verdict = 'identical' if result.ok else 'INCOMPLETE' if result.incomplete and not bad \
        else 'MISMATCH'
    if result.incomplete:
        print(f'INCOMPLETE: {result.incomplete}')
    exact = result.ok and all(s.max_error == 0 for s in result.signals)
    print(f'{verdict}: {len(result.signals) - len(bad)}/{len(result.signals)} signals within '
          f'{args.rtol:g} of their peak{" (bit for bit)" if exact else ""}; {result.steps} '
          f'steps, {result.input_changes} input changes re-simulated in {dt:.2f} s')
    if args.plot:
        plot(result, args.plot, title=f'{os.path.basename(os.path.abspath(args.bag))}: '
                                      f'recorded vs re-simulated ({verdict})')
        print(f'plot: {args.plot}')
    return EXIT_OK if result.ok else EXIT_MISMATCH


# ---------------------------------------------------------------- export

APPLIED_COLUMNS = ('k', 'mode', 'steering_wheel_angle', 'steering_wheel_torque', 'speed',
                   'rear_steer_angle', 'side_force', 'yaw_moment', 'eps_motor_torque',
                   'road_wheel_angle', 'feedback_torque')
APPLIED_COLUMNS_BEFORE_EPS = 8       # bags from before the EPS motor input hold the first 8


def cmd_export(args) -> int:
    import numpy as np
    with BagReader(args.bag) as bag:
        topics = _select(bag, args.topics)
        try:
            os.makedirs(args.csv, exist_ok=True)
        except OSError as exc:
            raise BagError(f'{args.csv}: cannot create directory: {exc.strerror}') from None
        prog = _progress(sum(c.compressed_size for f in bag.files for c in f.chunks) * len(topics),
                        'export', args.progress)
        base = 0
        for topic in topics:
            total = sum(c.compressed_size for f in bag.files for c in f.chunks)
            tab = bag.tables([topic], progress=lambda d: prog(base + d))[topic]
            base += total
            cols = dict(tab.columns)
            if posixpath.basename(topic) == 'applied_inputs' and all(
                    f'data[{i}]' in cols for i in range(APPLIED_COLUMNS_BEFORE_EPS)):
                for i, name in enumerate(APPLIED_COLUMNS):
                    if f'data[{i}]' in cols:
                        cols[name] = cols.pop(f'data[{i}]')
                cols['k'] = np.rint(cols['k']).astype(np.int64)
            fname = topic.strip('/').replace('/', '__') or 'root'
            path = os.path.join(args.csv, fname + '.csv')
            try:
                with open(path, 'w', newline='', encoding='utf-8') as fh:
                    wr = csv.writer(fh)
                    names = list(cols)
                    wr.writerow(['log_time_ns', 'time_s'] + names)
                    lists = [tab.times.tolist(), (tab.times * 1e-9).tolist()] + \
                        [_cell_list(cols[n]) for n in names]
                    wr.writerows(zip(*lists))
            except OSError as exc:
                raise BagError(f'{path}: cannot write: {exc.strerror}') from None
            print(f'{path}: {len(tab.times)} rows, {len(cols)} columns')
        prog.finish()
    return EXIT_OK


def _cell_list(a) -> list:
    if a.dtype.kind == 'f':
        return [repr(float(v)) for v in a.tolist()]
    return a.tolist()


def _select(bag: BagReader, topics) -> list[str]:
    if not topics:
        return sorted(bag.topics)
    out = []
    for t in topics:
        name = t if t.startswith('/') else '/' + t
        match = name if name in bag.topics else (t if t in bag.topics else None)
        if match is None:
            raise BagError(f'{bag.path}: no topic {t!r} (topics: {", ".join(sorted(bag.topics))})')
        out.append(match)
    return out


# ---------------------------------------------------------------- recover

def cmd_recover(args) -> int:
    from .recover import recover, report_lines
    size = 0
    if os.path.isdir(args.bag):
        size = sum(os.path.getsize(os.path.join(args.bag, f)) for f in os.listdir(args.bag)
                   if f.endswith('.mcap'))
    elif os.path.exists(args.bag):
        size = os.path.getsize(args.bag)
    prog = _progress(size, 'recover', args.progress)
    report = recover(args.bag, progress=prog)
    prog.finish()
    for f in report.files:
        for line in report_lines(f):
            print(line)
    if report.metadata_changed:
        kept = f'; the previous one kept as {os.path.basename(report.metadata_orig)}' \
            if report.metadata_orig else ''
        print(f'{os.path.join(args.bag, "metadata.yaml")}: written{kept}')
    elif report.metadata_written:
        print(f'{os.path.join(args.bag, "metadata.yaml")}: up to date, kept')
    # prove it: the result must open, and every chunk decompress and pass its CRC
    with BagReader(args.bag) as bag:
        bag.verify()
    return EXIT_OK


# ---------------------------------------------------------------- ROS helpers

def _msg_class(type_name: str):
    import importlib
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3:
        raise BagError(f'message type {type_name!r} is not pkg/msg/Name')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError):
        raise BagError(f'message type {type_name} is not installed (Python package '
                       f'{parts[0]})') from None


def _ros_init():
    try:
        import rclpy
    except ImportError:
        raise BagError('rclpy is not available: source a ROS 2 Jazzy environment') from None
    runtime.init()
    return rclpy


class _Stop:
    def __init__(self):
        self.flag = False
        self.old = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            self.old[sig] = signal.signal(sig, self._handler)

    def _handler(self, signum, frame):
        self.flag = True

    def restore(self):
        for sig, h in self.old.items():
            signal.signal(sig, h)


def _qos_from_yaml(text: str, depth: int = 100):
    import yaml
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    qos = QoSProfile(depth=depth)
    try:
        profiles = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        profiles = []
    if isinstance(profiles, list) and profiles and isinstance(profiles[0], dict):
        rel = {str(p.get('reliability')) for p in profiles}
        dur = {str(p.get('durability')) for p in profiles}
        if rel & {'best_effort', '2'}:
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if dur <= {'transient_local', '1'}:
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


def _parse_remaps(items) -> dict[str, str]:
    out = {}
    for item in items or []:
        if ':=' not in item:
            raise BagError(f'--remap {item!r}: expected from:=to')
        a, b = item.split(':=', 1)
        a = a if a.startswith('/') else '/' + a
        b = b if b.startswith('/') else '/' + b
        out[a] = b
    return out


# ---------------------------------------------------------------- play

def cmd_play(args) -> int:
    if args.rate <= 0:
        raise BagError('--rate must be > 0')
    remap = _parse_remaps(args.remap)
    bag = BagReader(args.bag)
    try:
        topics = _select(bag, args.topics)
        if args.clock is not None:
            topics = [t for t in topics if t != '/clock']
        classes = {t: _msg_class(bag.topics[t].type) for t in topics}
        rclpy = _ros_init()
        stop = _Stop()
        try:
            return _play(rclpy, bag, topics, classes, remap, args, stop)
        finally:
            stop.restore()
            runtime.shutdown()
    finally:
        bag.close()


def _play(rclpy, bag, topics, classes, remap, args, stop) -> int:
    from rclpy.node import Node
    node = Node('vehicle_sim_bag_play')
    pubs = {}
    for t in topics:
        pubs[t] = node.create_publisher(classes[t], remap.get(t, t),
                                        _qos_from_yaml(bag.topics[t].offered_qos_profiles))
    clock_pub = None
    if args.clock is not None:
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock
        clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
        clock_msg = Clock()
    if args.wait_for_subscribers is not None:
        end_wait = time.monotonic() + args.wait_for_subscribers
        while not stop.flag and time.monotonic() < end_wait and \
                not all(p.get_subscription_count() > 0 for p in pubs.values()):
            rclpy.spin_once(node, timeout_sec=0.02)
        lonely = [t for t, p in pubs.items() if p.get_subscription_count() == 0]
        if lonely:
            print(f'play: no subscriber on {", ".join(remap.get(t, t) for t in lonely)} '
                  f'after {args.wait_for_subscribers:g} s; playing anyway', file=sys.stderr)
    # let subscribers discover the publishers before the first message
    end_wait = time.monotonic() + args.delay
    while time.monotonic() < end_wait and not stop.flag:
        rclpy.spin_once(node, timeout_sec=0.02)
    published = 0
    clock_period = 1.0 / args.clock if args.clock else 0.0
    t_first = bag.start_ns
    while not stop.flag:
        wall0 = time.monotonic()
        last_clock = -math.inf

        def publish_clock(bag_t_ns: int) -> None:
            clock_msg.clock.sec, clock_msg.clock.nanosec = divmod(int(bag_t_ns), 1_000_000_000)
            clock_pub.publish(clock_msg)

        for msg in bag.messages(topics):
            target = wall0 + (msg.log_time - t_first) * 1e-9 / args.rate
            while True:
                now = time.monotonic()
                if clock_pub is not None and now - last_clock >= clock_period:
                    last_clock = now
                    publish_clock(t_first + (now - wall0) * args.rate * 1e9
                                  if now < target else msg.log_time)
                if now >= target or stop.flag:
                    break
                time.sleep(min(target - now, clock_period or 0.05, 0.05))
            if stop.flag:
                break
            pubs[msg.topic].publish(msg.data)
            published += 1
        if not args.loop:
            break
    # reliable subscribers may still be catching up: wait for their acks before leaving
    from rclpy.duration import Duration
    for pub in pubs.values():
        try:
            pub.wait_for_all_acked(Duration(seconds=3.0))
        except Exception:  # noqa: BLE001 - best effort (best-effort QoS, older rmw)
            pass
    print(f'published {published} messages', file=sys.stderr)
    node.destroy_node()
    return EXIT_OK


# ---------------------------------------------------------------- record

def cmd_record(args) -> int:
    from .writer import DEFAULT_QOS, Recorder
    if not args.topics and not args.all:
        raise BagError('record: give topics, or --all')
    if os.path.exists(args.output) and os.listdir(args.output):
        raise BagError(f'{args.output}: exists and is not empty')
    rclpy = _ros_init()
    stop = _Stop()
    rec = None
    try:
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        node = Node('vehicle_sim_bag_record')
        rec = Recorder(args.output, chunk_duration=args.chunk_duration,
                       split_size=args.max_bag_size, split_duration=args.max_bag_duration,
                       fsync=True)
        if rec.error:
            raise BagError(rec.error)
        wanted = set()
        for t in args.topics:
            try:
                wanted.add(node.resolve_topic_name(t))
            except Exception:  # noqa: BLE001 - older rclpy
                wanted.add(t if t.startswith('/') else '/' + t)
        subs = {}

        def qos_dict(q) -> dict:
            def dur(d):
                ns = d.nanoseconds
                return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}
            names = {'history': q.history, 'reliability': q.reliability,
                     'durability': q.durability, 'liveliness': q.liveliness}
            out = dict(DEFAULT_QOS)
            for k, v in names.items():
                out[k] = getattr(v, 'name', str(v)).lower()
            out['depth'] = int(q.depth)
            out['deadline'] = dur(q.deadline)
            out['lifespan'] = dur(q.lifespan)
            out['liveliness_lease_duration'] = dur(q.liveliness_lease_duration)
            out['avoid_ros_namespace_conventions'] = bool(q.avoid_ros_namespace_conventions)
            return out

        def discover():
            for name, types in node.get_topic_names_and_types():
                if name in subs or not types or (not args.all and name not in wanted):
                    continue
                if args.all and name in ('/rosout', '/parameter_events') and not args.include_ros:
                    continue
                type_name = types[0]
                infos = node.get_publishers_info_by_topic(name)
                if not infos:
                    continue
                try:
                    cls = _msg_class(type_name)
                except BagError as exc:
                    print(f'record: skipping {name}: {exc}', file=sys.stderr)
                    subs[name] = None
                    continue
                offered = [qos_dict(i.qos_profile) for i in infos]
                thash = str(getattr(infos[0], 'topic_type_hash', '') or '')
                qos = QoSProfile(depth=1000)
                if any(o['reliability'] == 'best_effort' for o in offered):
                    qos.reliability = ReliabilityPolicy.BEST_EFFORT
                if all(o['durability'] == 'transient_local' for o in offered):
                    qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
                rec.add_topic(name, type_name, qos=offered,
                              type_hash=thash if thash.startswith('RIHS01_') else None)

                def callback(data, info, name=name, type_name=type_name):
                    rec.write(name, type_name, data, int(info['received_timestamp']),
                              int(info['source_timestamp']))
                subs[name] = node.create_subscription(cls, name, callback, qos, raw=True)
                print(f'record: subscribed to {name} [{type_name}]', file=sys.stderr)

        discover()
        t_end = time.monotonic() + args.duration if args.duration else math.inf
        last_discovery = time.monotonic()
        while not stop.flag and time.monotonic() < t_end and rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.05)
            now = time.monotonic()
            if now - last_discovery > 0.5:
                last_discovery = now
                discover()
            rec.poll()
            if rec.error:
                print(f'record: {rec.error}', file=sys.stderr)
                break
        # what DDS delivered before the stop is written too (a publisher that saw its messages
        # acknowledged before it stopped the recorder finds every one of them in the bag): take
        # messages until none came for 0.1 s (one spin may also run a non-message callback)
        idle_until = time.monotonic() + 0.1
        while not rec.error and rclpy.ok() and time.monotonic() < idle_until:
            before = rec.messages_written
            rclpy.spin_once(node, timeout_sec=0.02)
            if rec.messages_written != before:
                idle_until = time.monotonic() + 0.1
        rec.close()
        node.destroy_node()
        print(f'record: {rec.messages_written} messages written to {args.output}',
              file=sys.stderr)
        if rec.error:
            raise BagError(rec.error)
        missing = sorted(t for t in wanted if t not in subs)
        if missing:
            print(f'record: never saw a publisher on {", ".join(missing)}', file=sys.stderr)
    finally:
        if rec is not None:
            rec.close()
        stop.restore()
        runtime.shutdown()
    return EXIT_OK


# ---------------------------------------------------------------- main

def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog='vehicle_sim_bag', description=__doc__.split('\n')[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog='See docs/bags.md for the bag layout and examples.')
    sub = p.add_subparsers(dest='command', required=True, metavar='COMMAND')

    def progress_opts(sp):
        g = sp.add_mutually_exclusive_group()
        g.add_argument('--progress', dest='progress', action='store_const', const='always',
                       default='auto', help='always show a progress bar on stderr')
        g.add_argument('--no-progress', dest='progress', action='store_const', const='never',
                       help='never show a progress bar')

    sp = sub.add_parser('info', help='topics, counts, duration and a parameter summary')
    sp.add_argument('bag')
    sp.add_argument('--no-verify', dest='verify', action='store_false',
                    help='read only the summary (skip decompressing every chunk)')
    progress_opts(sp)
    sp.set_defaults(func=cmd_info)

    sp = sub.add_parser('play', help='republish the messages in time (rclpy)')
    sp.add_argument('bag')
    sp.add_argument('--rate', type=float, default=1.0, help='playback speed factor (default 1)')
    sp.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    sp.add_argument('--clock', type=float, nargs='?', const=100.0, default=None, metavar='HZ',
                    help='publish /clock with the bag time (default 100 Hz)')
    sp.add_argument('--loop', action='store_true', help='start over at the end')
    sp.add_argument('--remap', nargs='+', metavar='FROM:=TO', default=[],
                    help='publish topic FROM as TO')
    sp.add_argument('--delay', type=float, default=0.5,
                    help='seconds to wait before the first message, for discovery (0.5)')
    sp.add_argument('--wait-for-subscribers', type=float, nargs='?', const=10.0, default=None,
                    metavar='TIMEOUT', help='first wait until every topic has a subscriber '
                    '(at most TIMEOUT s, default 10)')
    sp.set_defaults(func=cmd_play)

    sp = sub.add_parser('check', help='re-simulate from the bag and compare every output')
    sp.add_argument('bag')
    sp.add_argument('--plot', metavar='PNG', help='overlay recorded and re-simulated signals')
    sp.add_argument('--rtol', type=float, default=1e-9,
                    help='allowed max error relative to each signal\'s peak (1e-9)')
    progress_opts(sp)
    sp.set_defaults(func=cmd_check)

    sp = sub.add_parser('export', help='write one CSV file per topic')
    sp.add_argument('bag')
    sp.add_argument('--csv', required=True, metavar='DIR', help='output directory')
    sp.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    progress_opts(sp)
    sp.set_defaults(func=cmd_export)

    sp = sub.add_parser('recover', help='rewrite a killed recording as a valid, indexed bag')
    sp.add_argument('bag')
    progress_opts(sp)
    sp.set_defaults(func=cmd_recover)

    sp = sub.add_parser('record', help='record topics raw (serialized) into a bag')
    sp.add_argument('topics', nargs='*', metavar='TOPIC')
    sp.add_argument('-o', '--output', required=True, metavar='DIR', help='bag directory')
    sp.add_argument('-a', '--all', action='store_true', help='every topic (as they appear)')
    sp.add_argument('--include-ros', action='store_true',
                    help='with --all, also /rosout and /parameter_events')
    sp.add_argument('--duration', type=float, default=0.0, metavar='S',
                    help='stop after S wall-clock seconds (default: until SIGINT/SIGTERM)')
    sp.add_argument('--max-bag-size', type=int, default=0, metavar='BYTES',
                    help='split files at this size')
    sp.add_argument('--max-bag-duration', type=float, default=0.0, metavar='S',
                    help='split files at this duration')
    sp.add_argument('--chunk-duration', type=float, default=1.0, metavar='S',
                    help='write the open chunk at least this often (1 s)')
    sp.set_defaults(func=cmd_record)
    return p


def main(argv: list[str] | None = None) -> int:
    # the error line names the command once it is known
    return run(lambda args: 'vehicle_sim_bag' + (f' {args.command}' if args else ''),
               lambda args: args.func(args), argv, parser=build_parser())


if __name__ == '__main__':
    sys.exit(main())
