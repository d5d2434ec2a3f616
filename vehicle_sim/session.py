"""Session: one simulated car with the command / step / publish bookkeeping (no ROS imports).

The node (`vehicle_sim.ros.node`) and offline runs (`vehicle_sim_maneuver --offline`) drive the
same `Session`; the only thing a driver decides is *up to which step* to run (wall-clock pacing
in the node, as fast as possible offline). Everything else lives here, per docs/design.md:

At every step boundary k (t_k = k*h), in this order:
  1. apply the events queued for k, in arrival order: commands (latest wins), parameter changes,
     resets; then the command timeout. If the inputs u_k differ from u_{k-1} (or k is the first
     boundary, or a reset happened), emit an *applied inputs* record [k, u_0 .. u_{NU-1}];
  2. if k % decimation == 0 (decimation = physics_rate_hz / publish_rate_hz): publish
     outputs(x_k, u_k) stamped t_k (and /clock when publish_clock);
  3. x_{k+1} = step(x_k, u_k, P, h).
Between boundaries with nothing to do the physics runs in one numba `model.run` call.

Commands. `submit(name, value, at_step=None)` validates at once (NaN, inf, non-numbers and an
out-of-range speed or disturbance are rejected with a one-line reason, counted, and never reach
the state; a finite steering-wheel angle or torque or rear-steer angle beyond its limit saturates
at the limit, as a steering robot at the lock would, and is counted) and queues the command
for the boundary `max(at_step, next unprocessed boundary)`. The node passes the boundary that the
arrival wall time maps to, so a command is applied at the first step boundary after it arrived.
`submit` and `set_params` and `request_reset` are thread-safe; `run_to` is called by one thread.

Step index and reset. x_0 is straight running at simulation.initial_speed, or the state given as
`initial_state` (offline runs that start mid-manoeuvre; recorded in the `vehicle_sim` metadata,
so a bag replays from it). k counts from 0 at start and keeps counting across a reset (the
state goes back to x_0 and the inputs to their initial values, but simulation time, /clock and
the bag's log times stay monotonic); the reset is recorded as metadata `vehicle_sim.reset` with
its step.

Command timeout (simulation time, so it replays exactly): once a steering command (angle or
torque) has been applied, if no new one is applied for `command_timeout` seconds, `hold` keeps the
last one (and only flags it), `release` switches to torque mode with 0 N m (free control). The speed,
rear-steer and disturbance commands always hold. Before the first steering command the wheel is
held at 0 rad (angle mode).

Optional collaborators, whose contracts are the Protocols below (so this module stays
ROS-free: any object with these methods will do):
  codec     a MessageCodec, builds and serialises messages (the node's:
            vehicle_sim.ros.messages.Codec): outputs(stamp_ns, y, u, params) -> [(name, msg)],
            applied_inputs(k, u), clock(stamp_ns), command(name, value), scalar(value),
            diagnostics(stamp_ns, status_name, level, message, values), serialize(msg) -> bytes.
  publish   callable(name, msg_or_cdr_bytes): the node's publishers (name is a key of TOPICS).
            When a recorder is attached, the CDR bytes are serialised once and published as is.
  recorder  a BagRecorder: write(topic, type_name, cdr_bytes, log_time_ns),
            write_metadata(name, dict[str,str]); an exception or a non-empty `.error` stops
            recording, never the simulation.
  on_frame  callable(k, stamp_ns, y, u) at every publish boundary (numeric outputs, no ROS).
  on_recorder_error  callable(message) called once when recording stops (the node logs it at
            ERROR); the message is the recorder's one line, e.g. 'recording stopped: cannot
            write bags/run1/run1_0.mcap: No space left on device'.

Recorded, per docs/design.md: every applied input message on its topic at the t_k of the boundary
that applied it; `applied_inputs` at every change; every published output (not /clock) at its
stamp; /diagnostics; metadata `vehicle_sim` at start, `vehicle_sim.params_change` and
`vehicle_sim.reset` mid-run. Topic names in the bag are the resolved (absolute) names given in
`topic_names` (default '/' + the relative name, e.g. '/yaw_rate').
"""
from __future__ import annotations

import json
import math
import threading
from typing import Any, Callable, Iterable, Mapping, Protocol

import numpy as np
import yaml

from . import __version__, input_limits, model, stability
from . import reference_path as path_mod
from .input_limits import MAX_REAR_STEER, MAX_SIDE_FORCE, MAX_SPEED, MAX_YAW_MOMENT  # noqa: F401
from .params import ParameterError, Params, check_value, from_flat

# name -> (relative topic name, ROS type name). Names starting with '/' are absolute.
COMMAND_TOPICS = {
    'steering_wheel_angle_cmd': ('steering_wheel_angle_cmd', 'std_msgs/msg/Float64'),
    'steering_wheel_torque_cmd': ('steering_wheel_torque_cmd', 'std_msgs/msg/Float64'),
    'speed_cmd': ('speed_cmd', 'std_msgs/msg/Float64'),
    'rear_steer_angle_cmd': ('rear_steer_angle_cmd', 'std_msgs/msg/Float64'),
    'disturbance': ('disturbance', 'geometry_msgs/msg/Wrench'),
    # road.friction from a topic (a low-mu patch); applied and recorded as a parameter change
    'road_friction_cmd': ('road_friction_cmd', 'std_msgs/msg/Float64'),
    # EPS motor torque at the motor, N m (docs/steering_interfaces.md)
    'eps_motor_torque_cmd': ('eps_motor_torque_cmd', 'std_msgs/msg/Float64'),
    # steer-by-wire: road-wheel angle (rad) and hand-wheel feedback torque (N m) commands
    'road_wheel_angle_cmd': ('road_wheel_angle_cmd', 'std_msgs/msg/Float64'),
    'feedback_torque_cmd': ('feedback_torque_cmd', 'std_msgs/msg/Float64'),
    # 1 = throttle released (no drive force: the car coasts, 5.11), 0 = back to the speed law;
    # any speed_cmd returns to the speed law too
    'coast_cmd': ('coast_cmd', 'std_msgs/msg/Float64'),
    # vehicle.longitudinal_model force (docs/longitudinal.md): total drive torque at the wheels
    # (N m), total brake torque (N m, >= 0), longitudinal acceleration (m/s^2); the latest of
    # these and speed_cmd decides which drives
    'drive_torque_cmd': ('drive_torque_cmd', 'std_msgs/msg/Float64'),
    'brake_torque_cmd': ('brake_torque_cmd', 'std_msgs/msg/Float64'),
    'acceleration_cmd': ('acceleration_cmd', 'std_msgs/msg/Float64'),
}
LONGITUDINAL_COMMANDS = {'drive_torque_cmd': (model.U_DRIVE_TORQUE, model.LON_TORQUE),
                         'brake_torque_cmd': (model.U_BRAKE_TORQUE, model.LON_TORQUE),
                         'acceleration_cmd': (model.U_ACCELERATION, model.LON_ACCELERATION)}
MAX_ACCELERATION_CMD = 50.0      # m/s^2, |acceleration_cmd| (five times what a tyre gives)
FLOAT_OUTPUTS = ('yaw_rate', 'sideslip_angle', 'steering_wheel_torque', 'steering_wheel_angle',
                 'lateral_acceleration')
# More model outputs engineers look at, each a Float64 on its own topic (name = the
# model.OUTPUT_NAMES entry, so `vehicle_sim_bag check` compares them like the others).
SIGNAL_TOPICS = {
    'torsion_bar_torque': 'steering/torsion_bar_torque',      # N m, MT (5.22, 5.23)
    'assist_torque': 'steering/assist_torque',                # N m, MA at the pinion
    'road_wheel_angle': 'steering/road_wheel_angle',          # rad, delta (5.19)
    'road_wheel_rate': 'steering/road_wheel_rate',            # rad/s
    'lateral_force_front': 'tyres/lateral_force_front',       # N, FYF (5.4)
    'lateral_force_rear': 'tyres/lateral_force_rear',         # N, FYR
    'slip_angle_front': 'tyres/slip_angle_front',             # rad, alpha_F (5.8)
    'slip_angle_rear': 'tyres/slip_angle_rear',               # rad, alpha_R (5.9)
    # steer-by-wire (docs/steering_interfaces.md)
    'rack_actuator_force': 'steering/rack_actuator_force',    # N, at the rack
    'road_wheel_angle_reference': 'steering/road_wheel_angle_reference',  # rad
    'feedback_torque': 'steering/feedback_torque',            # N m, applied at the wheel
    # force longitudinal model (docs/longitudinal.md; 0 with speed_lag)
    'longitudinal_acceleration': 'longitudinal/acceleration',  # m/s^2, body x
    'wheel_speed_front': 'longitudinal/wheel_speed_front',    # rad/s
    'wheel_speed_rear': 'longitudinal/wheel_speed_rear',      # rad/s
    'slip_ratio_front': 'longitudinal/slip_ratio_front',      # -, kappa'
    'slip_ratio_rear': 'longitudinal/slip_ratio_rear',        # -
    'longitudinal_force_front': 'longitudinal/force_front',   # N, wheel frame
    'longitudinal_force_rear': 'longitudinal/force_rear',     # N
    'drive_torque': 'longitudinal/drive_torque',              # N m, applied
    'brake_torque': 'longitudinal/brake_torque',              # N m, applied
}
# The EPS controller's signals (docs/steering_interfaces.md): one sensor_msgs/JointState
# per joint, stamped with simulation time, one named joint each: name = joint name -> (topic,
# the model.OUTPUT_NAMES of its position, velocity and effort).
JOINT_TOPICS = {
    'torsion_bar': ('torsion_bar_torque',      # twist rad, rad/s; MT N m (5.23)
                    ('torsion_bar_twist', 'torsion_bar_twist_rate', 'torsion_bar_torque')),
    'eps_motor': ('motor_torque',              # at the motor: rad, rad/s, applied torque N m
                  ('motor_angle', 'motor_rate', 'motor_torque')),
    'rack': ('rack_force',                     # rack travel m, m/s; tie-rod force N (5.24)
             ('rack_travel', 'rack_velocity', 'rack_force')),
    'steering_wheel': ('steering_wheel_rate',  # dH rad, rad/s; driver torque MH N m
                       ('steering_wheel_angle', 'steering_wheel_rate', 'steering_wheel_torque')),
}
OUTPUT_TOPICS = {
    **{name: (name, 'std_msgs/msg/Float64') for name in FLOAT_OUTPUTS},
    **{name: (topic, 'std_msgs/msg/Float64') for name, topic in SIGNAL_TOPICS.items()},
    'status': ('status', 'std_msgs/msg/UInt32'),    # model.STATUS_* bits
    'odom': ('odom', 'nav_msgs/msg/Odometry'),
    'imu': ('imu', 'sensor_msgs/msg/Imu'),
    'joint_states': ('steering/joint_states', 'sensor_msgs/msg/JointState'),
    **{name: (topic, 'sensor_msgs/msg/JointState') for name, (topic, _) in JOINT_TOPICS.items()},
    'applied_inputs': ('applied_inputs', 'std_msgs/msg/Float64MultiArray'),
    # lateral errors to the reference path (vehicle_sim.reference_path), when there is one
    **{name: (name, 'std_msgs/msg/Float64') for name in path_mod.OUTPUTS},
    'clock': ('/clock', 'rosgraph_msgs/msg/Clock'),
    'diagnostics': ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray'),
}
# the reference path input (nav_msgs/Path), recorded at the boundary that applied it
PATH_TOPIC = {'reference_path': ('reference_path', 'nav_msgs/msg/Path')}
TOPICS = {**COMMAND_TOPICS, **OUTPUT_TOPICS, **PATH_TOPIC}

# Parameters that cannot change while running (the step size defines t_k; the bag is opened once).
STARTUP_ONLY = ('simulation.physics_rate_hz', 'record', 'record_dir', 'bag_name',
                'record_failure_action', 'bag_split_size', 'bag_split_duration',
                'bag_chunk_duration', 'bag_compression', 'bag_compression_level',
                'bag_chunk_size', 'foxglove.port', 'foxglove.host',
                'simulation.realtime_priority')

# Lists that form one table (x points, values): set together, validated as a pair.
CURVE_PAIRS = (('steering.boost_torque', 'steering.boost_assist'),
               ('steering.boost_speed', 'steering.boost_speed_factor'))

LEVEL_OK, LEVEL_WARN, LEVEL_ERROR = 0, 1, 2


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return list(a) == list(b)
    return type(a) is type(b) and a == b or (isinstance(a, (int, float)) and not isinstance(
        a, bool) and isinstance(b, float) and float(a) == b)


def _length(value: Any) -> int:
    return len(value) if isinstance(value, (list, tuple)) else -1


def decimation_of(params: Params) -> int:
    """Physics steps per publish period; raises ParameterError unless it is a whole number."""
    ratio = params.simulation.physics_rate_hz / params.node.publish_rate_hz
    d = round(ratio)
    if d < 1 or abs(ratio - d) > 1e-9 * ratio:
        raise ParameterError(f"parameter 'publish_rate_hz' = {params.node.publish_rate_hz:g} Hz "
                             'must divide simulation.physics_rate_hz = '
                             f'{params.simulation.physics_rate_hz:g} Hz')
    return d


def step_ns_of(params: Params) -> int:
    """The physics step in whole nanoseconds; raises ParameterError otherwise."""
    rate = params.simulation.physics_rate_hz
    h_ns = round(1e9 / rate)
    if abs(h_ns * rate - 1e9) > 1e-6:
        raise ParameterError(f"parameter 'simulation.physics_rate_hz' = {rate:g} Hz must divide "
                             '1e9 (the step must be a whole number of nanoseconds)')
    return h_ns


def reference_path_of(params: Params) -> path_mod.ReferencePath | None:
    """The reference path of the reference_path.* parameters; ParameterError if unusable."""
    try:
        path_mod.cones_from_params(params)          # checked here, drawn by the live view
        return path_mod.from_params(params)
    except path_mod.PathError as exc:
        raise ParameterError(str(exc)) from None


def params_yaml(params: Params, node_name: str = 'vehicle_sim') -> str:
    """The full parameter set as a ROS 2 params file (nested keys)."""
    tree: dict[str, Any] = {}
    for name, value in params.to_flat().items():
        *groups, leaf = name.split('.')
        node = tree
        for g in groups:
            node = node.setdefault(g, {})
        if isinstance(value, (list, tuple)):
            value = [v if isinstance(v, str) else float(v) for v in value]
        node[leaf] = value
    return yaml.safe_dump({node_name: {'ros__parameters': tree}}, sort_keys=False)


def recording_stopped(error: Any) -> str:
    """The one-line reason recording stopped, worded once: 'recording stopped: <what>'."""
    text = str(error).splitlines()[0] if str(error) else repr(error)
    return text if text.startswith('recording stopped') else 'recording stopped: ' + text


def _finite(name: str, value: Any) -> str | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f'{name}: {value!r} is not a number'
    if not math.isfinite(value):
        return f'{name}: {value!r} is not a finite number'
    return None


class MessageCodec(Protocol):
    """Builds the ROS messages of a step and serialises them to CDR (the node's codec; a
    test may pass any object with these methods)."""

    def outputs(self, t_ns: int, y: np.ndarray, u: np.ndarray,
                params: Params) -> Iterable[tuple[str, Any]]: ...

    def applied_inputs(self, k: int, u: np.ndarray) -> Any: ...

    def clock(self, t_ns: int) -> Any: ...

    def command(self, name: str, value: Any) -> Any: ...

    def scalar(self, value: float) -> Any: ...

    def diagnostics(self, t_ns: int, status_name: str, level: int, message: str,
                    values: Mapping[str, str]) -> Any: ...

    def serialize(self, msg: Any) -> bytes: ...


class BagRecorder(Protocol):
    """Where a session records: CDR messages on named topics and metadata records (the MCAP
    writer). An exception, or a non-empty `error` attribute, stops recording, never the car."""

    def write(self, topic: str, type_name: str, cdr: bytes, log_time_ns: int) -> Any: ...

    def write_metadata(self, name: str, data: Mapping[str, str]) -> Any: ...


class Session:
    """One car: a model.Simulator plus command, step, publish and record bookkeeping."""

    def __init__(self, params: Params, *, codec: MessageCodec | None = None,
                 recorder: BagRecorder | None = None,
                 publish: Callable[[str, Any], None] | None = None,
                 on_frame: Callable[[int, int, np.ndarray, np.ndarray], None] | None = None,
                 topic_names: Mapping[str, str] | None = None, status_name: str = 'vehicle_sim',
                 on_recorder_error: Callable[[str], None] | None = None,
                 initial_state: np.ndarray | None = None):
        self.on_recorder_error = on_recorder_error
        self.h_ns = step_ns_of(params)
        self.decimation = decimation_of(params)
        self.sim = model.Simulator(params)
        # x_0: straight running at simulation.initial_speed, or the given state (an offline run
        # that starts mid-manoeuvre, e.g. on the approach to a lane change); a reset returns here
        self._initial_state = None
        if initial_state is not None:
            x0 = np.array(initial_state, dtype=float)
            if x0.shape != (model.NX,) or not np.all(np.isfinite(x0)):
                raise ValueError(f'initial_state must be {model.NX} finite numbers, got '
                                 f'shape {x0.shape}')
            self._initial_state = x0
            self.sim.x = x0.copy()
            self.sim.u = model.inputs(speed=x0[model.X_SPEED])
        self.codec, self.recorder, self.publish, self.on_frame = codec, recorder, publish, on_frame
        self.topic_names = {k: (v[0] if v[0].startswith('/') else '/' + v[0])
                            for k, v in TOPICS.items()}
        self.topic_names.update(topic_names or {})
        self.status_name = status_name
        self.k = 0                      # index of the current state x_k
        self._boundary_pending = True   # boundary k's apply/publish not yet done
        self._lock = threading.Lock()
        self._events: list[tuple] = []  # (kind, at_step, payload), arrival order
        self._latest_params = params    # params after every accepted change (for validation)
        self._held_curves: dict[str, Any] = {}   # one list of a CURVE_PAIRS pair, see set_params
        self._y = np.zeros(model.NY)
        self._u_prev: np.ndarray | None = None
        self._force_inputs_record = True
        self._last_steer_k: int | None = None
        self._last_angle_k: int | None = None   # boundary of the last angle command
        self._ramp: tuple | None = None         # (k0, n, start, end) of an angle ramp
        self._max_ramp_steps = round(0.1e9 / self.h_ns)
        self.timed_out = False
        # counters, shown in diagnostics
        self.rejected: dict[str, int] = {name: 0 for name in COMMAND_TOPICS}
        self.last_rejection = ''
        self.saturated: dict[str, int] = {name: 0 for name in COMMAND_TOPICS}
        self.last_saturation = ''
        self._saturated_since_diag = 0
        self.commands_applied = 0
        self.publishes = 0
        self.timeouts = 0
        self.resets = 0
        self.param_changes = 0
        self.recorder_error = ''
        self.status = 0
        self.status_seen = 0                # OR of every published status (model.STATUS_*)
        self.left_linear_range_at: float | None = None   # s, first 'beyond linear range'
        self._free_control_unstable_speed = stability.free_control_unstable_speed(params)
        self._unstable_speeds: dict[int, float | None] = {}   # id(queued Params) -> speed
        self._rejected_since_diag = 0
        self._timeout_steps = 0
        self._update_timeout()
        self.reference_path = reference_path_of(params)
        self.path_errors: path_mod.PathErrors | None = None   # of the last publish boundary
        self._record_metadata('vehicle_sim', {
            'model_version': __version__,
            'physics_rate_hz': repr(params.simulation.physics_rate_hz),
            'params_yaml': params_yaml(params),
            'initial_state': json.dumps([float(v) for v in self.sim.x]),
            'start_step': '0'})

    def warm_up(self) -> None:
        """Load/compile the numba kernels on scratch copies (so the first period is not late)."""
        x, y = self.sim.x.copy(), np.empty(model.NY)
        model.run(x, self.sim.u.reshape(1, model.NU).copy(), self.sim.P, self.sim.h, 1,
                  np.empty((0, model.NY)), 1)
        model.outputs(x, self.sim.u, self.sim.P, y)
        if self.codec is not None:
            for _, msg in self.codec.outputs(0, y, self.sim.u, self.params):
                self.codec.serialize(msg)

    # ----- read-only views -----
    @property
    def params(self) -> Params:
        return self.sim.params

    @property
    def time_ns(self) -> int:
        return self.k * self.h_ns

    @property
    def time(self) -> float:
        return self.k * self.h_ns * 1e-9

    @property
    def u(self) -> np.ndarray:
        return self.sim.u

    @property
    def x(self) -> np.ndarray:
        return self.sim.x

    @property
    def outputs(self) -> np.ndarray:
        """Outputs of the last publish boundary (model.OUTPUT_NAMES order)."""
        return self._y

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def next_publish_step(self) -> int:
        """The next publish boundary that run_to has not processed yet."""
        d = self.decimation
        k = self.k if self._boundary_pending else self.k + 1
        return -(-k // d) * d

    # ----- inputs from other threads -----
    def check_command(self, name: str, value: Any) -> str | None:
        """None if the command is acceptable, else a one-line reason."""
        p = self._latest_params
        if name not in COMMAND_TOPICS:
            return f'unknown command {name!r}'
        if name == 'disturbance':
            try:
                fy, mz = value
            except (TypeError, ValueError):
                return f'disturbance: {value!r} is not (force_y, torque_z)'
            reason = _finite('disturbance force.y', fy) or _finite('disturbance torque.z', mz)
            if reason:
                return reason
            if abs(fy) > MAX_SIDE_FORCE:
                return f'disturbance: force.y = {fy:g} N is outside [-{MAX_SIDE_FORCE:g}, ' \
                       f'{MAX_SIDE_FORCE:g}] N'
            if abs(mz) > MAX_YAW_MOMENT:
                return f'disturbance: torque.z = {mz:g} N m is outside [-{MAX_YAW_MOMENT:g}, ' \
                       f'{MAX_YAW_MOMENT:g}] N m'
            return None
        reason = _finite(name, value)
        if reason:
            return reason
        if name == 'speed_cmd' and not 0.0 <= value <= MAX_SPEED:
            return f'speed_cmd: {value:g} m/s is outside [0, {MAX_SPEED:g}] m/s'
        if name == 'coast_cmd' and value not in (0.0, 1.0):
            return f'coast_cmd: {value:g} is neither 1 (throttle released) nor 0 (speed law)'
        if name in LONGITUDINAL_COMMANDS and p.vehicle.longitudinal_model != 'force':
            return f'{name}: needs vehicle.longitudinal_model force (it is ' \
                   f'{p.vehicle.longitudinal_model})'
        if name == 'brake_torque_cmd' and value < 0.0:
            return f'brake_torque_cmd: {value:g} N m is negative (a brake only brakes)'
        if name == 'acceleration_cmd' and abs(value) > MAX_ACCELERATION_CMD:
            return f'acceleration_cmd: {value:g} m/s^2 is outside [-{MAX_ACCELERATION_CMD:g}, ' \
                   f'{MAX_ACCELERATION_CMD:g}] m/s^2'
        if name == 'road_friction_cmd':
            try:
                check_value('road.friction', value, 'road_friction_cmd')
            except ParameterError as exc:
                return str(exc)
        if name == 'eps_motor_torque_cmd' and p.steering.model == 'analytic':
            return ('eps_motor_torque_cmd: steering.model analytic has no rack dynamics for the '
                    'motor to act on (use simple or complex)')
        if name in ('road_wheel_angle_cmd', 'feedback_torque_cmd') and \
                p.steering.system != 'steer_by_wire':
            return f'{name}: needs steering.system steer_by_wire (it is {p.steering.system})'
        return None

    def saturation_limit(self, name: str) -> tuple[float, str, str] | None:
        """(limit, unit, parameter) of a command that saturates at +-limit, else None."""
        return input_limits.saturation_limit(self._latest_params, name)

    def submit(self, name: str, value: Any, msg: Any = None, at_step: int | None = None
               ) -> str | None:
        """Queue a command for the boundary max(at_step, next one); returns a rejection reason.

        name: a key of COMMAND_TOPICS; value: a float, or (force_y, torque_z) for 'disturbance';
        msg: the message as received (recorded as is when a recorder is attached)."""
        reason = self.check_command(name, value)
        with self._lock:
            if reason is not None:
                if name in self.rejected:
                    self.rejected[name] += 1
                self._rejected_since_diag += 1
                self.last_rejection = reason
                return reason
            # a steering robot at its limit: the command saturates (and is recorded as
            # applied, clipped; the message as received is recorded too)
            value, note = input_limits.saturate(self._latest_params, name, value)
            if note is not None:
                self.saturated[name] += 1
                self._saturated_since_diag += 1
                self.last_saturation = note
            self._events.append(('cmd', at_step, (name, value, msg)))
        return None

    def reject(self, name: str, reason: str) -> None:
        """Count an input rejected by the driver (e.g. an unusable reference_path message)."""
        with self._lock:
            self.rejected[name] = self.rejected.get(name, 0) + 1
            self._rejected_since_diag += 1
            self.last_rejection = reason

    def set_params(self, changes: Mapping[str, Any], at_step: int | None = None) -> str | None:
        """Validate dotted-name changes now; queue them for the next boundary. Returns a reason.

        A start-up-only parameter given its current value is no change (so a `ros2 param dump`
        loads back). The two lists of a curve (CURVE_PAIRS) are validated as a pair: a list whose
        partner does not have as many values yet is held (accepted, not applied; a WARN in
        diagnostics) until the partner arrives - `ros2 param load` sets them one after the
        other - and the pair is then checked and applied as one change."""
        with self._lock:
            current = self._latest_params.to_flat()
            proposal = {**self._held_curves}
            for name, value in changes.items():
                if name in STARTUP_ONLY:
                    if _same(value, current.get(name)):
                        continue
                    return f"parameter '{name}' can only be set at startup"
                proposal[name] = value
            held = {}
            for a, b in CURVE_PAIRS:
                va, vb = proposal.get(a, current[a]), proposal.get(b, current[b])
                if (a in proposal or b in proposal) and _length(va) != _length(vb):
                    held.update({n: proposal.pop(n) for n in (a, b) if n in proposal})
            try:
                for name, value in held.items():
                    check_value(name, value, 'parameter change')
                new = from_flat({**current, **proposal}, source='parameter change',
                                changed=tuple(changes))
                decimation_of(new)
                if any(name.startswith('reference_path.') for name in changes):
                    reference_path_of(new)
            except ParameterError as exc:
                return str(exc)
            self._held_curves = held
            if new != self._latest_params:
                self._latest_params = new
                # a few ms of eigenvalues: here, on the caller's thread, not in the step loop
                self._unstable_speeds[id(new)] = stability.free_control_unstable_speed(new)
                self._events.append(('params', at_step, new))
        return None

    @property
    def latest_params(self) -> Params:
        """The parameters after every accepted change, applied or still queued for the next
        boundary (held curve lists excluded until their partner arrives)."""
        with self._lock:
            return self._latest_params

    @property
    def held_curve_lists(self) -> dict[str, Any]:
        """Curve lists accepted but not applied yet (waiting for their partner list)."""
        with self._lock:
            return dict(self._held_curves)

    def set_reference_path(self, path: path_mod.ReferencePath | None, msg: Any = None,
                           at_step: int | None = None) -> None:
        """Use `path` (None: none) from the boundary max(at_step, next one); msg (the
        nav_msgs/Path as received) is recorded there."""
        with self._lock:
            self._events.append(('path', at_step, (path, msg)))

    def request_reset(self, at_step: int | None = None) -> None:
        """Start the run over at the next boundary (state x_0, initial inputs)."""
        with self._lock:
            self._events.append(('reset', at_step, None))

    # ----- the step loop (one thread) -----
    def run_to(self, k_end: int) -> int:
        """Process every boundary up to and including k_end; the state ends at x_{k_end}.

        Returns the number of publish boundaries processed."""
        frames = 0
        while True:
            if self._boundary_pending:
                frames += self._boundary()
                self._boundary_pending = False
            if self.k >= k_end:
                return frames
            target = min(k_end, (self.k // self.decimation + 1) * self.decimation)
            with self._lock:
                if self._events:
                    at = self._events[0][1]
                    target = min(target, self.k + 1 if at is None else max(at, self.k + 1))
            if self._timeout_pending():
                target = min(target, max(self._last_steer_k + self._timeout_steps, self.k + 1))
            if self._ramp is not None:
                target = self.k + 1         # the angle input changes at every step
            n = target - self.k
            self.sim.advance(n)
            self.k = target
            self.sim.step_index = target
            self._boundary_pending = True

    def run_steps(self, n: int) -> int:
        """Run n more steps (processing the boundary they end on)."""
        return self.run_to(self.k + n)

    def _timeout_pending(self) -> bool:
        return (self._timeout_steps > 0 and self._last_steer_k is not None
                and not self.timed_out)

    def _update_timeout(self) -> None:
        t = self.params.node.command_timeout
        self._timeout_steps = 0 if t <= 0 else max(1, math.ceil(t * 1e9 / self.h_ns - 1e-9))

    def _boundary(self) -> int:
        k, t_ns = self.k, self.k * self.h_ns
        with self._lock:
            n = 0
            for n, (_, at, _) in enumerate(self._events):
                if at is not None and at > k:
                    break
            else:
                n = len(self._events)
            due, self._events = self._events[:n], self._events[n:]
        if self._ramp is not None and k > self._ramp[0]:
            self._ramp_input(k)
        for kind, _, payload in due:
            if kind == 'cmd':
                self._apply_command(k, t_ns, *payload)
            elif kind == 'params':
                self._apply_params(k, payload)
            elif kind == 'path':
                self.reference_path = payload[0]
                if payload[1] is not None and self._recording():
                    self._write('reference_path', self.codec.serialize(payload[1]), t_ns)
            else:
                self._apply_reset(k)
        if self._timeout_pending() and k - self._last_steer_k >= self._timeout_steps:
            self.timed_out = True
            self.timeouts += 1
            if self.params.node.timeout_action == 'release':
                self._ramp, self._last_angle_k = None, None
                self.sim.u[model.U_MODE] = model.MODE_TORQUE
                self.sim.u[model.U_SW_TORQUE] = 0.0
        u = self.sim.u
        if self._force_inputs_record or self._u_prev is None or not np.array_equal(u, self._u_prev):
            self._force_inputs_record = False
            self._u_prev = u.copy()
            self._emit_message('applied_inputs', t_ns,
                               lambda c: c.applied_inputs(k, u))
        if k % self.decimation:
            return 0
        model.outputs(self.sim.x, u, self.sim.P, self._y)
        self._mark_free_control_instability(u)
        self.status = int(self._y[model.Y_STATUS])
        self.status_seen |= self.status
        if self.status & model.STATUS_BEYOND_LINEAR_RANGE and self.left_linear_range_at is None:
            self.left_linear_range_at = t_ns * 1e-9
        self.publishes += 1
        if self.on_frame is not None:
            self.on_frame(k, t_ns, self._y, u)
        if self.reference_path is not None:
            x = self.sim.x
            self.path_errors = self.reference_path.errors(
                x[model.X_POS_X], x[model.X_POS_Y], x[model.X_YAW],
                self.params.reference_path.preview_distance)
        if self.codec is not None and (self.publish is not None or self._recording()):
            # /clock first: a use_sim_time node's clock has reached t_k when the outputs stamped
            # t_k arrive (lockstep controllers answer them at once)
            if self.params.node.publish_clock and self.publish is not None:
                self.publish('clock', self.codec.clock(t_ns))
            for name, msg in self.codec.outputs(t_ns, self._y, u, self.params):
                self._emit(name, msg, t_ns)
            if self.reference_path is not None:
                for name, value in zip(path_mod.OUTPUTS, self.path_errors.values()):
                    self._emit(name, self.codec.scalar(value), t_ns)
        return 1

    def _mark_free_control_instability(self, u: np.ndarray) -> None:
        v_unstable = self._free_control_unstable_speed
        if v_unstable is not None and u[model.U_MODE] == model.MODE_TORQUE \
                and self._y[model.Y_SPEED] > v_unstable:
            self._y[model.Y_STATUS] = float(int(self._y[model.Y_STATUS])
                                            | model.STATUS_FREE_CONTROL_UNSTABLE)

    def _start_angle_ramp(self, k: int, value: float) -> bool:
        """angle_command_interpolation: ramp from the applied angle to `value` over the interval
        since the previous angle command (first-order hold, one command period late). Returns
        False when there is nothing to ramp (first command, torque mode, interval too long)."""
        u, prev_k = self.sim.u, self._last_angle_k
        self._last_angle_k = k
        n = 0 if prev_k is None else k - prev_k
        if not self.params.node.angle_command_interpolation or u[model.U_MODE] != \
                model.MODE_ANGLE or not 1 < n <= self._max_ramp_steps:
            self._ramp = None
            return False
        self._ramp = (k, n, float(u[model.U_SW_ANGLE]), value)
        self._ramp_input(k)
        return True

    def _ramp_input(self, k: int) -> None:
        """The angle input for the step that starts at boundary k of the current ramp."""
        k0, n, start, end = self._ramp
        i = k - k0 + 1
        self.sim.u[model.U_SW_ANGLE] = end if i >= n else start + (end - start) * (i / n)
        if i >= n:
            self._ramp = None

    def _apply_command(self, k: int, t_ns: int, name: str, value: Any, msg: Any) -> None:
        u = self.sim.u
        if name == 'steering_wheel_angle_cmd':
            if not self._start_angle_ramp(k, value):
                u[model.U_MODE], u[model.U_SW_ANGLE] = model.MODE_ANGLE, value
        elif name == 'steering_wheel_torque_cmd':
            u[model.U_MODE], u[model.U_SW_TORQUE] = model.MODE_TORQUE, value
            self._ramp, self._last_angle_k = None, None
        elif name == 'speed_cmd':
            u[model.U_SPEED] = value
            u[model.U_COAST] = 0.0                   # a speed command: the speed law again
            u[model.U_LON_SOURCE] = model.LON_SPEED
        elif name in LONGITUDINAL_COMMANDS:
            index, source = LONGITUDINAL_COMMANDS[name]
            u[index], u[model.U_LON_SOURCE], u[model.U_COAST] = value, source, 0.0
        elif name == 'coast_cmd':
            u[model.U_COAST] = value                 # U_SPEED is kept for a later coast_cmd 0
        elif name == 'rear_steer_angle_cmd':
            u[model.U_REAR_STEER] = value
        elif name == 'eps_motor_torque_cmd':
            u[model.U_EPS_MOTOR_TORQUE] = value      # the motor's limits act in the model
        elif name == 'road_wheel_angle_cmd':
            u[model.U_RW_ANGLE_CMD] = value          # the rack actuator's limits act in the model
        elif name == 'feedback_torque_cmd':
            u[model.U_FEEDBACK_TORQUE] = value
        elif name == 'road_friction_cmd':
            with self._lock:
                self._latest_params = self._latest_params.replace(**{'road.friction': value})
            self._apply_params(k, self.params.replace(**{'road.friction': value}))
        else:
            u[model.U_FY_AERO], u[model.U_MZ_AERO] = value
        if name in ('steering_wheel_angle_cmd', 'steering_wheel_torque_cmd'):
            self._last_steer_k = k
            self.timed_out = False
        self.commands_applied += 1
        if self._recording():
            if msg is None and self.codec is not None:
                msg = self.codec.command(name, value)
            if msg is not None:
                self._write(name, self.codec.serialize(msg) if self.codec else msg, t_ns)

    def _apply_params(self, k: int, new: Params) -> None:
        if new.reference_path != self.params.reference_path:
            self.reference_path = reference_path_of(new)
        self.sim.set_params(new)
        self._free_control_unstable_speed = self._unstable_speeds.pop(
            id(new), None) if id(new) in self._unstable_speeds else \
            stability.free_control_unstable_speed(new)
        self.decimation = decimation_of(new)
        self._update_timeout()
        self.param_changes += 1
        self._record_metadata('vehicle_sim.params_change',
                              {'step': str(k), 'params_yaml': params_yaml(new)})

    def _apply_reset(self, k: int) -> None:
        self._ramp, self._last_angle_k = None, None
        self.sim.reset()
        if self._initial_state is not None:
            self.sim.x = self._initial_state.copy()
            self.sim.u = model.inputs(speed=self._initial_state[model.X_SPEED])
        self.sim.step_index = k
        self._last_steer_k = None
        self.timed_out = False
        self._force_inputs_record = True
        self.resets += 1
        self._record_metadata('vehicle_sim.reset', {
            'step': str(k), 'initial_state': json.dumps([float(v) for v in self.sim.x])})

    # ----- publishing and recording -----
    def _recording(self) -> bool:
        if self.recorder is None:
            return False
        error = getattr(self.recorder, 'error', None)
        if error:
            self._recorder_failed(error)
            return False
        return True

    def _recorder_failed(self, error: Any) -> None:
        self.recorder_error = recording_stopped(error)
        self.recorder = None
        if self.on_recorder_error is not None:
            self.on_recorder_error(self.recorder_error)

    def _write(self, name: str, cdr: bytes, t_ns: int) -> None:
        try:
            self.recorder.write(self.topic_names[name], TOPICS[name][1], cdr, t_ns)
        except Exception as exc:  # noqa: BLE001 - a recorder failure must not stop the car
            self._recorder_failed(exc)

    def _record_metadata(self, name: str, data: dict[str, str]) -> None:
        if self._recording():
            try:
                self.recorder.write_metadata(name, data)
            except Exception as exc:  # noqa: BLE001
                self._recorder_failed(exc)

    def _emit(self, name: str, msg: Any, t_ns: int) -> None:
        if self._recording():
            cdr = self.codec.serialize(msg)
            self._write(name, cdr, t_ns)
            if self.publish is not None:
                self.publish(name, cdr)
        elif self.publish is not None:
            self.publish(name, msg)

    def _emit_message(self, name: str, t_ns: int, build: Callable[[Any], Any]) -> None:
        if self.codec is not None and (self.publish is not None or self._recording()):
            self._emit(name, build(self.codec), t_ns)

    def diagnostics(self, extra: Mapping[str, Any] | None = None,
                    warnings: list[str] | tuple = ()) -> tuple[int, str, list[tuple[str, str]]]:
        """(level, message, [(key, value)]) of the session state, plus the driver's extras."""
        level, notes = LEVEL_OK, list(warnings)
        if notes:
            level = LEVEL_WARN
        with self._lock:
            fresh_rejections, self._rejected_since_diag = self._rejected_since_diag, 0
            fresh_saturations, self._saturated_since_diag = self._saturated_since_diag, 0
        if fresh_rejections:
            level = max(level, LEVEL_WARN)
            notes.append(f'{fresh_rejections} input(s) rejected: {self.last_rejection}')
        if fresh_saturations:
            level = max(level, LEVEL_WARN)
            notes.append(f'{fresh_saturations} input(s) saturated: {self.last_saturation}')
        for bit, text in model.STATUS_NAMES.items():
            if self.status & bit and bit != model.STATUS_LOW_SPEED:
                bad = bool(bit & model.STATUS_UNSTABLE)
                level = max(level, LEVEL_ERROR if bad else LEVEL_WARN)
                notes.append(text)
        held = self.held_curve_lists
        if held:
            level = max(level, LEVEL_WARN)
            notes.append('curve change waiting for its partner list: ' + ', '.join(
                f'{name} has {len(value)} values' for name, value in held.items()))
        if self.timed_out and self.params.node.timeout_action == 'release':
            notes.append('steering command timed out: wheel released')
        if self.recorder_error:
            level = LEVEL_ERROR
            notes.append(self.recorder_error)
        u = self.sim.u
        values = [
            ('sim_time_s', f'{self.time:.6f}'), ('step', str(self.k)),
            ('physics_rate_hz', f'{self.params.simulation.physics_rate_hz:g}'),
            ('publish_rate_hz', f'{self.params.node.publish_rate_hz:g}'),
            ('publishes', str(self.publishes)),
            ('mode', 'torque' if u[model.U_MODE] == model.MODE_TORQUE else 'angle'),
            ('commands_applied', str(self.commands_applied)),
            ('rejected_inputs', str(self.rejected_total)),
            *[(f'rejected.{name}', str(n)) for name, n in self.rejected.items()],
            ('last_rejection', self.last_rejection),
            ('saturated_inputs', str(sum(self.saturated.values()))),
            ('last_saturation', self.last_saturation),
            ('command_timed_out', str(self.timed_out).lower()),
            ('command_timeouts', str(self.timeouts)),
            ('status', str(self.status)),
            ('status_text', ', '.join(t for b, t in model.STATUS_NAMES.items()
                                      if self.status & b) or 'ok'),
            ('param_changes', str(self.param_changes)), ('resets', str(self.resets)),
            ('recording', str(self.recorder is not None).lower()),
            ('recorder_error', self.recorder_error),
        ]
        values += [(key, str(value)) for key, value in (extra or {}).items()]
        return level, '; '.join(notes) if notes else 'ok', values

    def publish_diagnostics(self, extra: Mapping[str, Any] | None = None,
                            warnings: list[str] | tuple = ()) -> None:
        """Publish (and record) one /diagnostics message stamped with the current sim time."""
        level, message, values = self.diagnostics(extra, warnings)
        if self.codec is not None:
            self._emit_message('diagnostics', self.time_ns, lambda c: c.diagnostics(
                self.time_ns, self.status_name, level, message, values))

    def close(self) -> None:
        """Detach the recorder (the owner closes it)."""
        self.recorder = None
