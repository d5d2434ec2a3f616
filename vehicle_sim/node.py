"""The ROS 2 node `vehicle_sim` (executable `vehicle_sim_node`): a thin shell over Session.

    vehicle_sim_node --ros-args --params-file config/default.yaml [-r __ns:=/car1]

* Every parameter of params.SCHEMA is a ROS parameter (dotted names, lists as double arrays),
  loaded with --params-file / -p. A missing or invalid one ends the node with a one-line error
  naming it (exit code 2).
* Subscriptions (relative names): steering_wheel_angle_cmd, steering_wheel_torque_cmd, speed_cmd,
  coast_cmd (1 = throttle released), rear_steer_angle_cmd, road_friction_cmd (std_msgs/Float64;
  the last sets road.friction, a low-mu patch), disturbance (geometry_msgs/Wrench). Each command is
  validated at once and applied at the first physics-step boundary after its arrival.
* Outputs (see vehicle_sim.messages and docs/node.md), /diagnostics at 1 Hz wall clock, /clock
  when publish_clock, the std_srvs/Trigger service `reset`, `ros2 param set` validated.
* Pacing: a dedicated thread runs the Session one publish period at a time. With
  real_time_factor r > 0, publish boundary K is due at wall time T0 + (K - K0) h / r, measured
  from an absolute anchor (T0, K0) so that no error accumulates; a boundary processed more than
  one publish period late counts as an overrun and the loop catches up without sleeping; if it
  falls more than MAX_LAG_S behind, it re-anchors and reports the time lost in diagnostics
  (`wall_time_lost_s`). With r = 0 it runs as fast as possible (every output still published at
  publish_rate_hz in simulation time). simulation.sync = free runs so whatever r says; lockstep
  (vehicle_sim.lockstep, docs/testing.md) waits each control period for one message on every
  simulation.lockstep_topics topic, or simulation.lockstep_timeout (logged, on /diagnostics).
* reference_path (nav_msgs/Path) or reference_path.* parameters: outputs lateral_offset,
  heading_error, path_curvature(_preview) (vehicle_sim.reference_path).
* SIGINT and SIGTERM stop the loop, close the recorder and exit with code 0.
"""
from __future__ import annotations

import math
import os
import struct
import sys
import threading
import time
from typing import Any

# Started as the executable: catch SIGINT/SIGTERM from the first instant, so a signal during the
# (seconds long) imports below still ends in a clean exit 0 instead of the default action.
_EARLY_SIGNALS: list[int] = []
if os.path.basename(sys.argv[0] if sys.argv else '') == 'vehicle_sim_node':
    import signal as _signal

    def _early(signum, frame):
        _EARLY_SIGNALS.append(signum)
    _signal.signal(_signal.SIGINT, _early)
    _signal.signal(_signal.SIGTERM, _early)

import rclpy  # noqa: E402
from rcl_interfaces.msg import (FloatingPointRange, ParameterDescriptor,  # noqa: E402
                                SetParametersResult)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

# Commands are queued deep (1 s of a 100 Hz stream): between two executor turns of a loaded
# machine a depth of 10 dropped part of a played command stream, and every command received is
# applied and recorded.
COMMAND_QOS = QoSProfile(depth=100)
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from geometry_msgs.msg import Wrench  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from . import params as params_mod  # noqa: E402
from . import realtime  # noqa: E402
from .live.view import LiveView  # noqa: E402
from .lockstep import OFF, STEPPING, WAITING_FOR_COMMANDS, WAITING_FOR_CONTROLLERS, \
    Lockstep  # noqa: E402
from .messages import CdrCodec  # noqa: E402
from .params import SCHEMA, SPECS, ParameterError  # noqa: E402
from .publishers import OutputPublishers  # noqa: E402
from . import cli  # noqa: E402
from .errors import VehicleSimError  # noqa: E402
from .reference_path import PathError, ReferencePath  # noqa: E402
from .session import (COMMAND_TOPICS, OUTPUT_TOPICS, STARTUP_ONLY, Session,  # noqa: E402
                      recording_stopped, step_ns_of)
from .throttle import Throttle  # noqa: E402

NODE_NAME = 'vehicle_sim'
PROG = 'vehicle_sim_node'
MAX_LAG_S = 1.0          # wall seconds behind schedule before the pacing re-anchors
DIAGNOSTICS_PERIOD_S = 1.0
JITTER_BIN_S = 1e-5
JITTER_BINS = 2000
_ROS_OWNED = ('use_sim_time', 'start_type_description_service')

_TYPES = {float: Parameter.Type.DOUBLE, bool: Parameter.Type.BOOL, str: Parameter.Type.STRING,
          list: Parameter.Type.DOUBLE_ARRAY, tuple: Parameter.Type.STRING_ARRAY}


# encapsulation id (header byte 1) -> how the double of a serialized std_msgs/Float64 is read:
# CDR (XCDR1) and PLAIN_CDR2 big / little endian right after the 4-byte header, DELIMITED_CDR2
# after its 4-byte DHEADER too
_FLOAT64_CDR = {0: ('>d', 4), 1: ('<d', 4), 6: ('>d', 4), 7: ('<d', 4), 8: ('>d', 8),
                9: ('<d', 8)}


def float64_data(raw: bytes) -> float | None:
    """The data field of a serialized std_msgs/Float64, or None if these bytes are not one."""
    fmt, offset = _FLOAT64_CDR.get(raw[1] if len(raw) > 1 and raw[0] == 0 else -1, ('', 0))
    if not fmt or len(raw) < offset + 8:
        return None
    return struct.unpack_from(fmt, raw, offset)[0]


def descriptor_of(spec) -> ParameterDescriptor:
    """The ROS descriptor of a schema entry: description with unit, range, choices and
    read_only for the start-up-only parameters (what `ros2 param describe` shows)."""
    text = f'{spec.doc} [{spec.unit}]'
    if spec.choices:
        text += ' (one of: ' + ', '.join(spec.choices) + ')'
    if spec.kind is float and spec.low_open:
        text += f' (> {spec.low:g})'
    d = ParameterDescriptor(description=text, read_only=spec.name in STARTUP_ONLY)
    if spec.kind is float and (math.isfinite(spec.low) or math.isfinite(spec.high)):
        d.floating_point_range = [FloatingPointRange(from_value=spec.low, to_value=spec.high,
                                                     step=0.0)]
    return d


class RecordingError(VehicleSimError, RuntimeError):
    """The bag cannot be created at start-up (record_failure_action exit): one line."""


def _coerce(spec, value):
    """ints -> floats for double parameters (params files and `ros2 param set` write 1800)."""
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if spec.kind is list and value is not None and not isinstance(value, (str, bytes)) \
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    return value


class VehicleSimNode(Node):
    """rclpy node `vehicle_sim`; call start() after adding it to an executor, stop() to end."""

    def __init__(self, *, params_source: str = 'parameters', file_values=None, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        try:
            self._build(params_source, file_values)
        except BaseException:
            # a refused start (bad parameter, unusable bag target) leaves no node behind: else
            # its publishers, and its /rosout registration under the node's name, would live on
            # until garbage collection and then unregister the /rosout logger of a later node of
            # the same name in this process (its log messages would no longer reach /rosout)
            recorder = getattr(self, '_recorder', None)
            if recorder is not None:
                recorder.close()
            self.destroy_node()
            raise

    def _build(self, params_source: str, file_values) -> None:
        self._params_source = params_source
        self._file_values = dict(file_values or {})
        self._warn_throttle = Throttle(1.0)     # input warnings: once a second per topic
        self.params = self._declare_parameters()
        self._recorder = None
        recorder_error = ''
        if self.params.node.record:
            self._recorder, recorder_error = self._open_recorder()
            if recorder_error and self.params.node.record_failure_action == 'exit':
                raise RecordingError(
                    recorder_error.replace('recording stopped: ', '', 1) + ' (check record_dir '
                    'and bag_name; -p record_failure_action:=continue simulates without a bag)')
            if recorder_error:
                self.get_logger().error(f'{recorder_error}; simulating without a bag '
                                        '(record_failure_action continue)')
        # outputs go out over DDS only while subscribed (vehicle_sim.publishers); the Session
        # records every one of them regardless
        self._outputs = OutputPublishers(self, QoSProfile(depth=10))
        self._pubs: dict[str, Any] = self._outputs.pubs
        topic_names = {}
        for name, (topic, type_name) in OUTPUT_TOPICS.items():
            if name == 'clock' and not self.params.node.publish_clock:
                continue
            topic_names[name] = self._outputs.add(name, self._msg_class(type_name),
                                                  topic).topic_name
        self.session = Session(self.params, codec=CdrCodec(), recorder=self._recorder,
                               publish=self._publish, topic_names=topic_names,
                               status_name=f'{self.get_fully_qualified_name()}: simulation',
                               on_recorder_error=self.get_logger().error)
        self.session.recorder_error = recorder_error
        self.session.warm_up()
        # live view (vehicle_sim.live): markers, URDF, joint_states, /tf, optional Foxglove server
        self.live = LiveView(self, self.session, {pub.topic_name: OUTPUT_TOPICS[name][1]
                                                  for name, pub in self._pubs.items()})
        self._h = step_ns_of(self.params) * 1e-9
        self._anchor = (time.monotonic(), 0, self.params.node.real_time_factor)
        # lockstep (docs/testing.md): the latest accepted stepping parameters, and who answered
        self._latest = self.params
        self._lockstep = Lockstep(self.params.simulation.lockstep_topics,
                                  self.params.simulation.lockstep_timeout)
        self._last_msgs: dict[str, Any] = {}     # latest message per output (re-sent on resume)
        self._lockstep_open = False              # outputs of lockstep.period_step not answered
        self._subs = []
        self._subs_by_name: dict[str, Any] = {}
        for name, (topic, _) in COMMAND_TOPICS.items():
            # the Float64 commands as received (raw CDR): their double is read in place and the
            # bytes recorded as they came, with no message object made and serialized again
            raw = name != 'disturbance'
            sub = self.create_subscription(Float64 if raw else Wrench, topic,
                                           self._command_callback(name), COMMAND_QOS, raw=raw)
            topic_names[name] = sub.topic_name
            self._subs.append(sub)
            self._subs_by_name[name] = sub
        sub = self.create_subscription(Path, 'reference_path', self._on_reference_path,
                                       QoSProfile(depth=10))
        topic_names['reference_path'] = sub.topic_name
        self._subs.append(sub)
        self.session.topic_names.update(topic_names)
        self.create_service(Trigger, 'reset', self._on_reset)
        self.add_pre_set_parameters_callback(self._pre_set)
        self.add_on_set_parameters_callback(self._on_set)
        # pacing statistics
        self.overruns = 0
        self._overruns_reported = 0
        self.max_lag = 0.0
        self.lag = 0.0
        self.time_lost = 0.0
        self.publish_walltimes: list[float] | None = None   # set to [] to collect (benchmarks)
        # |publish interval - publish period| histogram, 10 us bins, last bin = 20 ms or more
        self.jitter_hist = [0] * (JITTER_BINS + 1)
        self.scheduling = realtime.PacingScheduling(
            realtime.check(self.params.simulation.realtime_priority), self.get_logger().warning,
            self.get_logger().info)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    # ----- parameters -----
    def _declare_parameters(self) -> params_mod.Params:
        overrides = getattr(self, '_parameter_overrides', {})
        flat = {}
        empty_lists: set[str] = set()
        # values from the params files that rcl did not match (a bare `vehicle_sim:` section
        # under a namespace): rcl's own overrides (-p, matched files) take precedence
        for name, value in self._file_values.items():
            if name not in overrides and name in SPECS:
                spec = SPECS[name]
                overrides[name] = Parameter(name, _TYPES[spec.kind], _coerce(spec, value))
        for name in list(overrides):
            if name in _ROS_OWNED or name.startswith('qos_overrides.'):
                continue
            spec = SPECS.get(name)
            if spec is None:
                params_mod.check_value(name, None, self._params_source)  # raises: unknown name
            value = _coerce(spec, overrides[name].value)
            if spec.kind is list and value is None:
                value = []
            params_mod.check_value(name, value, self._params_source)     # raises: bad value
            overrides[name] = Parameter(name, _TYPES[spec.kind], value)
            if spec.kind is list and not value:
                # rclpy declares an override with the type of its value, and [] is a BYTE_ARRAY
                # (a dumped empty list read back): set it after declaring, as the defaults are
                empty_lists.add(name)
                del overrides[name]
        if 'publish_clock' not in overrides and self.get_namespace() != '/':
            # one clock owner by default: a car in a namespace (a second car) publishes /clock
            # only when told (-p publish_clock:=true)
            overrides['publish_clock'] = Parameter('publish_clock', Parameter.Type.BOOL, False)
        for spec in SCHEMA:
            descriptor = descriptor_of(spec)
            if spec.default is None:
                param = self.declare_parameter(spec.name, _TYPES[spec.kind], descriptor)
            elif spec.kind is list:
                param = self.declare_parameter(spec.name, _TYPES[list], descriptor)
                if param.type_ == Parameter.Type.NOT_SET:
                    value = [] if spec.name in empty_lists else list(spec.default)
                    self.set_parameters([Parameter(spec.name, Parameter.Type.DOUBLE_ARRAY,
                                                   value)])
                    param = self.get_parameter(spec.name)
            else:
                param = self.declare_parameter(spec.name, spec.default, descriptor)
            if param.type_ != Parameter.Type.NOT_SET:
                flat[spec.name] = list(param.value) if spec.kind is list else param.value
        return params_mod.from_flat(flat, source=self._params_source)

    def set_parameters_atomically(self, parameter_list: list[Parameter]) -> SetParametersResult:
        """rclpy's, except that read-only parameters given their current value are no change
        (the parameter service calls this for each parameter of `ros2 param set/load`)."""
        rest = [p for p in parameter_list if not self._unchanged_read_only(p)]
        if parameter_list and not rest:
            return SetParametersResult(successful=True)
        for p in rest:
            if p.name in STARTUP_ONLY:      # read-only: say why, in vehicle_sim's words
                reason = f"parameter '{p.name}' can only be set at startup (read-only)"
                self.get_logger().warning(f'parameter change rejected: {reason}')
                return SetParametersResult(successful=False, reason=reason)
        return super().set_parameters_atomically(rest)

    def set_parameters(self, parameter_list: list[Parameter]) -> list[SetParametersResult]:
        return [self.set_parameters_atomically([p]) for p in parameter_list]

    def _unchanged_read_only(self, p: Parameter) -> bool:
        if not self.has_parameter(p.name) or not self.describe_parameter(p.name).read_only:
            return False
        spec = SPECS.get(p.name)
        value = _coerce(spec, p.value) if spec is not None else p.value
        current = self.get_parameter(p.name).value
        return type(value) is type(current) and value == current

    def _pre_set(self, parameters: list[Parameter]) -> list[Parameter]:
        out = []
        for p in parameters:
            spec = SPECS.get(p.name)
            value = _coerce(spec, p.value) if spec is not None else p.value
            if spec is not None and value is not p.value:
                p = Parameter(p.name, _TYPES[spec.kind], value)
            out.append(p)
        return out

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        changes = {}
        for p in parameters:
            spec = SPECS.get(p.name)
            if spec is None:
                continue
            value = p.value
            if spec.kind is list:
                value = [] if value is None else list(value)
            changes[p.name] = value
        if not changes:
            return SetParametersResult(successful=True)
        reason = self.session.set_params(changes, at_step=self._step_now())
        if reason is not None:
            self.get_logger().warning(f'parameter change rejected: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        self._latest = self.session.latest_params   # (a held curve list is not in it yet)
        sim = self._latest.simulation
        self._lockstep.configure(sim.lockstep_topics, sim.lockstep_timeout)
        return SetParametersResult(successful=True)

    # ----- recorder -----
    def _open_recorder(self):
        n = self.params.node
        name = n.bag_name or time.strftime('vehicle_sim_%Y%m%d_%H%M%S')
        path = os.path.join(n.record_dir, name)
        try:
            from .recorder import Recorder, recorder_options
            rec = Recorder(path, **recorder_options(n))
        except Exception as exc:  # noqa: BLE001 - reported like the recorder's own errors
            return None, recording_stopped(f'cannot record to {path}: {exc}')
        if rec.error:       # the Recorder never raises: an unusable target is its .error
            return None, recording_stopped(rec.error)
        self.get_logger().info(f'recording to {path}')
        return rec, ''

    # ----- commands, services -----
    @staticmethod
    def _msg_class(type_name: str):
        pkg, _, cls = type_name.split('/')
        module = __import__(f'{pkg}.msg', fromlist=[cls])
        return getattr(module, cls)

    def _step_now(self) -> int | None:
        """The first step boundary at or after now (None when running as fast as possible; in
        lockstep the boundary after the open control period's, see vehicle_sim.lockstep)."""
        if self._latest.simulation.sync == 'lockstep':
            return self._lockstep.apply_step()
        t0, k0, rtf = self._anchor
        if rtf <= 0.0:
            return None
        return k0 + max(0, math.ceil((time.monotonic() - t0) * rtf / self._h - 1e-9))

    def _warn(self, key, text: str) -> None:
        """A warning at most once a second per input topic and kind (rclpy's own throttle is
        per call site: one bad topic would hide another's)."""
        line = self._warn_throttle.message(key, text)
        if line is not None:
            self.get_logger().warning(line)

    def _command_callback(self, name: str):
        session = self.session
        answered = self._lockstep.answered
        if name == 'disturbance':
            def callback(msg: Wrench):
                reason = session.submit(name, (msg.force.y, msg.torque.z), msg, self._step_now())
                answered(name)   # after submit: the period may step on at once
                if reason is not None:
                    self._warn((name, 'rejected'), f'input rejected: {reason}')
        else:
            def callback(msg: bytes):
                saturated = session.saturated[name]
                value = float64_data(msg)
                if value is None:
                    reason = f'{name}: not a serialized std_msgs/Float64 ({len(msg)} bytes)'
                    session.reject(name, reason)
                else:
                    reason = session.submit(name, value, msg, self._step_now())
                answered(name)
                if reason is not None:
                    self._warn((name, 'rejected'), f'input rejected: {reason}')
                elif session.saturated[name] != saturated:
                    self._warn((name, 'saturated'), f'input {session.last_saturation}')
        return callback

    def _on_reference_path(self, msg: Path) -> None:
        """A new reference path (poses' x, y in the odom frame); empty = none. Applied at the
        next step boundary, like a command."""
        frame = msg.header.frame_id
        try:
            if frame not in ('', self._latest.node.frame_id):
                raise PathError(f"reference_path: frame_id '{frame}' is not "
                                f"'{self._latest.node.frame_id}' (no tf here)")
            path = ReferencePath([p.pose.position.x for p in msg.poses],
                                 [p.pose.position.y for p in msg.poses]) if msg.poses else None
        except PathError as exc:
            self.session.reject('reference_path', str(exc))
            self._warn(('reference_path', 'rejected'), f'input rejected: {exc}')
            return
        self.session.set_reference_path(path, msg, self._step_now())

    def _on_reset(self, request, response):
        self.session.request_reset(at_step=self._step_now())
        response.success = True
        response.message = 'reset at the next step boundary'
        return response

    def _publish(self, name: str, msg) -> None:
        if not self._outputs.publish(name, msg):
            if name != 'clock':
                return
            self._outputs.add('clock', self._msg_class(OUTPUT_TOPICS['clock'][1]), '/clock')
            self._outputs.publish(name, msg)
        self.live.forward(name, msg)
        self._last_msgs[name] = msg

    # ----- pacing loop -----
    def start(self) -> None:
        self._thread = threading.Thread(target=self._run_guarded, name='vehicle_sim_pacing',
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._lockstep.wake()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.live.close()
        self.session.close()
        if self._recorder is not None:
            try:
                self._recorder.close()
            except Exception as exc:  # noqa: BLE001
                self.get_logger().error(f'closing the bag failed: {exc}')
            self._recorder = None

    def _run_guarded(self) -> None:
        realtime.name_os_thread(b'pacing')      # its CPU time apart (bench/node.py)
        try:
            self._run()
        except BaseException as exc:  # noqa: BLE001 - reported by main()
            if not self._stop.is_set():
                self.error = exc
                self.get_logger().fatal(f'simulation loop failed: {exc!r}')
                self._stop.set()

    def _run(self) -> None:
        s = self.session
        t_start = time.monotonic()
        self._anchor = (t_start, s.next_publish_step(), self._pacing_rtf())
        self._diag = [t_start + DIAGNOSTICS_PERIOD_S, t_start, s.k]  # next, wall, step
        last_publish, lockstep = None, False
        self.scheduling.update(self._pacing_rtf())
        while not self._stop.is_set():
            if self._latest.simulation.sync == 'lockstep':
                self._lockstep_period()
                last_publish, lockstep = None, True
                continue
            if lockstep:      # back from lockstep: pace from here
                lockstep = False
                self._lockstep.state = OFF
                self._lockstep_open = False
                self._anchor = (time.monotonic(), s.next_publish_step(), self._pacing_rtf())
            target = s.next_publish_step()
            self._outputs.refresh()     # who subscribes, before the wait (not between it and
            t0, k0, rtf = self._anchor  # the publishing)
            if rtf != self._pacing_rtf():
                rtf = self._pacing_rtf()
                self.scheduling.update(rtf)
                t0, k0 = time.monotonic(), target
                self._anchor = (t0, k0, rtf)
            if rtf > 0.0:
                period = s.decimation * self._h / rtf
                due = t0 + (target - k0) * self._h / rtf
                now = time.monotonic()
                if now < due:
                    if due - now > 0.002 and self._stop.wait(due - now - 0.002):
                        break
                    remaining = due - time.monotonic()
                    if remaining > 0:
                        time.sleep(remaining)
                    self.lag = 0.0
                else:
                    self.lag = now - due
                    self.max_lag = max(self.max_lag, self.lag)
                    if self.lag > period:
                        self.overruns += 1
                    if self.lag > MAX_LAG_S:
                        self.time_lost += self.lag
                        self._anchor = (now, target, rtf)
            # (rtf 0: as fast as possible, no yield per period: the executor thread gets the GIL
            # within sys.getswitchinterval() when it wants it; a time.sleep(0) per period cost
            # ~35 us of CPU per period and, on a loaded machine, a time slice)
            s.run_to(target)
            now = time.monotonic()
            if self.publish_walltimes is not None:
                self.publish_walltimes.append(now)
            if rtf > 0.0 and last_publish is not None:
                dev = abs(now - last_publish - period)
                self.jitter_hist[min(int(dev / JITTER_BIN_S), JITTER_BINS)] += 1
            last_publish = now if rtf > 0.0 else None
            self._diagnostics_tick(now)
        # a last status at the end of the run (also into the bag)
        self._diagnostics_tick(time.monotonic(), force=True)

    def _pacing_rtf(self) -> float:
        """The real-time factor that paces the loop: 0 (as fast as possible) when sync is free."""
        return 0.0 if self._latest.simulation.sync == 'free' else \
            self.session.params.node.real_time_factor

    def _diagnostics_tick(self, now: float, force: bool = False) -> None:
        """Publish /diagnostics once per DIAGNOSTICS_PERIOD_S of wall time (or now, if force)."""
        next_diag, diag_wall, diag_step = self._diag
        if not force and now < next_diag:
            return
        s = self.session
        poll = getattr(s.recorder, 'poll', None)
        if poll is not None and not force:
            poll()      # write a chunk that waited bag_chunk_duration
        rtf_measured = (s.k - diag_step) * self._h / max(now - diag_wall, 1e-9)
        self._diag = [now + DIAGNOSTICS_PERIOD_S, now, s.k]
        self._outputs.refresh(now)     # (a lockstep wait can be long: who listens to /diagnostics)
        self._publish_diagnostics(rtf_measured)

    # ----- lockstep (vehicle_sim.lockstep, docs/testing.md) -----
    def _lockstep_unconnected(self) -> str:
        """'' when stepping may go on, else what it waits for: a publisher on every declared
        topic and a subscriber to at least one output (anything but /diagnostics)."""
        self._outputs.refresh(force=True)     # (also what the period about to start publishes)
        for name in self._lockstep.topics:
            sub = self._subs_by_name[name]
            if sub.get_publisher_count() == 0:
                return f'a publisher on {sub.topic_name}'
        if not self._outputs.any_subscribed(exclude=('diagnostics',)):
            return 'a subscriber to the outputs'
        return ''

    def _lockstep_period(self) -> None:
        """One control period: [wait for the controllers], publish boundary K, wait for the
        answers (or the timeout). Returns early on stop or when sync leaves lockstep."""
        s, ls, log = self.session, self._lockstep, self.get_logger()
        reason = self._lockstep_unconnected()
        if reason:
            if ls.state != WAITING_FOR_CONTROLLERS or ls.waiting_reason != reason:
                text = f'lockstep: waiting for {reason} at t = {s.time:.6f} s'
                if ls.period_step is not None:      # (one severity per call site: rclpy)
                    log.warning(text)
                else:
                    log.info(text)
            ls.state, ls.waiting_reason = WAITING_FOR_CONTROLLERS, reason
            self._stop.wait(0.02)
            self._diagnostics_tick(time.monotonic())
            return
        sim = self._latest.simulation
        if self._lockstep_open:
            # a controller (re)appeared while a period was open: send that period's outputs
            # again (not recorded again) so that it can answer them
            for name, msg in list(self._last_msgs.items()):
                if name != 'diagnostics':
                    self._outputs.publish(name, msg)
            log.info(f'lockstep: controllers connected, resuming at t = {s.time:.6f} s')
        else:
            control_rate = sim.control_rate_hz or self._latest.node.publish_rate_hz
            n = round(self._latest.simulation.physics_rate_hz / control_rate)
            k = -(-s.next_publish_step() // n) * n
            rtf = s.params.node.real_time_factor
            if ls.state in (OFF, WAITING_FOR_CONTROLLERS):
                log.info(f'lockstep: controllers connected, stepping from t = {k * self._h:.6f} s')
                self._anchor = (time.monotonic(), k, rtf)
            if rtf > 0.0:      # lockstep, and no faster than real_time_factor
                t0, k0, _ = self._anchor
                due = t0 + (k - k0) * self._h / rtf
                if due > time.monotonic() and self._stop.wait(due - time.monotonic()):
                    return
                if due < time.monotonic() - MAX_LAG_S:
                    self._anchor = (time.monotonic(), k, rtf)
            ls.begin(k)
            s.run_to(k)
            self._lockstep_open = True
        ls.state = WAITING_FOR_COMMANDS
        start = time.monotonic()
        deadline = start + ls.timeout
        while True:
            missing = ls.wait(min(0.05, max(0.0, deadline - time.monotonic())))
            now = time.monotonic()
            if not missing:
                ls.periods += 1
                break
            if self._stop.is_set() or self._latest.simulation.sync != 'lockstep':
                break
            self._diagnostics_tick(now)
            reason = self._lockstep_unconnected()
            if reason:
                return            # the period stays open: waited for and re-sent next time
            if now >= deadline:
                names = (lambda t: self._subs_by_name[t].topic_name)
                log.warning('lockstep timeout: ' + ls.timed_out(missing, names, s.time))
                self._diagnostics_tick(now, force=True)
                break
        now = time.monotonic()
        waited = now - start
        self._diagnostics_tick(now)
        ls.wait_total += waited
        ls.wait_max = max(ls.wait_max, waited)
        ls.state = STEPPING
        self._lockstep_open = False

    def jitter_percentile(self, q: float) -> float:
        """Percentile q of |publish interval - period| since start, seconds (bin upper edge)."""
        total = sum(self.jitter_hist)
        if total == 0:
            return 0.0
        need, seen = q / 100.0 * total, 0
        for i, n in enumerate(self.jitter_hist):
            seen += n
            if n and seen >= need - 1e-9:
                return (i + 1) * JITTER_BIN_S
        return (JITTER_BINS + 1) * JITTER_BIN_S

    def _publish_diagnostics(self, rtf_measured: float) -> None:
        s = self.session
        warnings = []
        if self._recorder is not None and getattr(self._recorder, 'error', None):
            s._recording()   # noqa: SLF001 - detaches the failed recorder, sets recorder_error
        fresh = self.overruns - self._overruns_reported
        self._overruns_reported = self.overruns
        if fresh:
            warnings.append(f'{fresh} overrun(s) since the last status')
        ls = self._lockstep
        fresh = ls.fresh_timeouts()
        if fresh:
            warnings.append(f'{fresh} lockstep timeout(s) since the last status: '
                            f'{ls.last_timeout}')
        if self._latest.simulation.sync == 'lockstep' and ls.state == WAITING_FOR_CONTROLLERS \
                and ls.period_step is not None:
            warnings.append(f'lockstep: waiting for {ls.waiting_reason}')
        extra = {
            'publish_jitter_p99_ms': f'{self.jitter_percentile(99) * 1e3:.3f}',
            'publish_jitter_max_ms': f'{self.jitter_percentile(100) * 1e3:.3f}',
            'real_time_factor_target': f'{s.params.node.real_time_factor:g}',
            'real_time_factor': f'{rtf_measured:.4f}',
            'overruns': self.overruns,
            'lag_ms': f'{self.lag * 1e3:.3f}',
            'max_lag_ms': f'{self.max_lag * 1e3:.3f}',
            'wall_time_lost_s': f'{self.time_lost:.3f}',
            'pacing_scheduling': self.scheduling.status,
            'sync': self._latest.simulation.sync,
            **ls.diagnostics(),
        }
        s.publish_diagnostics(extra, warnings)


def _arg_values(argv: list[str], flag: str) -> list[str]:
    """Values following `flag` inside --ros-args sections."""
    out, in_ros = [], False
    for i, arg in enumerate(argv):
        if arg == '--ros-args':
            in_ros = True
        elif arg == '--':
            in_ros = False
        elif in_ros and arg == flag and i + 1 < len(argv):
            out.append(argv[i + 1])
    return out


def _precheck(argv: list[str]) -> tuple[str, dict]:
    """Read the --params-file files with vehicle_sim's own loader (one-line errors naming the
    parameter). Returns (a description of the parameter source, the files' flat values)."""
    files = _arg_values(argv, '--params-file')
    node_name, namespace = NODE_NAME, '/'
    for remap in _arg_values(argv, '-r') + _arg_values(argv, '--remap'):
        if remap.startswith(('__node:=', '__name:=')):
            node_name = remap.split(':=', 1)[1]
        elif remap.startswith('__ns:='):
            namespace = remap.split(':=', 1)[1]
    merged: dict[str, Any] = {}
    for path in files:
        text = params_mod.read_params_file(path)
        params_mod.flat_from_yaml_text(text, source=path, node_name=node_name)  # syntax, layout
        # the sections for this node's namespace (a file may hold other cars' too)
        flat = params_mod.flat_from_yaml_text(text, source=path, node_name=node_name,
                                              namespace=namespace, required=False)
        for name, value in flat.items():
            if name in _ROS_OWNED or name.startswith('qos_overrides.'):
                continue
            spec = SPECS.get(name)
            params_mod.check_value(name, _coerce(spec, value) if spec else value, path)
            merged[name] = value
    given = files + (['-p'] if _arg_values(argv, '-p') or _arg_values(argv, '--param') else [])
    return (', '.join(given) if given else 'parameters'), merged


def _fail(message: str) -> int:
    cli.error(PROG, message)
    return cli.EXIT_USAGE


USAGE = """usage: vehicle_sim_node [-h] --ros-args --params-file FILE [-p NAME:=VALUE ...]
                        [-r __ns:=/car2] [-r __node:=NAME]

Simulate a car's lateral dynamics and steering system in real time (ROS 2 node `vehicle_sim`).

  --params-file FILE   the car (config/default.yaml, complex.yaml, power_assist.yaml, ...);
                       required parameters: mass, inertia, geometry, stiffnesses, trails
  -p NAME:=VALUE       override one parameter, e.g. -p real_time_factor:=0.0 -p record:=true
  -r __ns:=/car2       a second car (it leaves /clock to the first unless -p publish_clock:=true)

Commands in (std_msgs/Float64, SI units, ISO 8855): steering_wheel_angle_cmd [rad],
steering_wheel_torque_cmd [N m], speed_cmd [m/s], coast_cmd [1 = throttle released, 0 = speed
law], rear_steer_angle_cmd [rad]; disturbance
(geometry_msgs/Wrench). Outputs: yaw_rate, sideslip_angle, steering_wheel_torque,
steering_wheel_angle, lateral_acceleration, odom, imu, steering/joint_states, applied_inputs,
/diagnostics, /clock. Service: reset (std_srvs/Trigger). Every parameter, topic and unit:
docs/node.md and the README's parameter table. Exit codes: 0 stopped by SIGINT/SIGTERM,
1 simulation failure, 2 invalid parameters or unusable recording target."""


def _wants_help(argv: list[str]) -> bool:
    for arg in argv[1:]:
        if arg == '--ros-args':
            return False
        if arg in ('-h', '--help'):
            return True
    return False


def _executor_for():
    """The executor of the node's callbacks: rclpy's EventsExecutor, whose C++ event loop takes
    an event in a fraction of the SingleThreadedExecutor's Python wait-set rebuild. In lockstep
    that is about twice the control periods per second (bench/lockstep.py); at real time it is
    about 2 points less node CPU (bench/node.py, 15 s runs alternating on a quiet machine:
    12.7 and 13.9 % against 15.4 and 15.4 %), as the executor thread wakes ~40 times a second
    for commands and its own timeout. Where it is missing, the SingleThreadedExecutor."""
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    except ImportError:
        return SingleThreadedExecutor()


def run(argv: list[str]) -> int:
    """Run the node until SIGINT/SIGTERM; returns the process exit code."""
    if _wants_help(argv):
        print(USAGE)
        return 0
    try:
        source, file_values = _precheck(argv)
    except ParameterError as exc:
        return _fail(str(exc))
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - e.g. an unparsable --ros-args
        return _fail(' '.join(str(exc).split()))
    # the pacing thread should get the GIL back quickly when a callback holds it
    sys.setswitchinterval(0.0005)
    stop = threading.Event()

    def on_signal(signum, frame):
        stop.set()

    if _EARLY_SIGNALS:
        return 0

    import signal
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = None
    try:
        try:
            node = VehicleSimNode(params_source=source, file_values=file_values)
        except (ParameterError, RecordingError) as exc:
            return _fail(str(exc))
        except Exception as exc:  # noqa: BLE001 - rclpy's own parameter exceptions
            return _fail(' '.join(str(exc).split()))
        executor = _executor_for()
        executor.add_node(node)
        node.start()
        node.get_logger().info(
            f'simulating at {node.params.simulation.physics_rate_hz:g} Hz, publishing at '
            f'{node.params.node.publish_rate_hz:g} Hz, real_time_factor '
            f'{node.params.node.real_time_factor:g}')
        while not stop.is_set() and not node._stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
        return 1 if node.error is not None else 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.stop()
            node.destroy_node()
        rclpy.try_shutdown()


def main(args: list[str] | None = None) -> None:
    code = cli.run(PROG, run, sys.argv if args is None else args)
    # Everything is closed (bag, node, context): skip the interpreter's slow teardown of numba,
    # llvmlite and the DDS libraries (seconds), so a stop request is answered promptly.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == '__main__':
    main()
