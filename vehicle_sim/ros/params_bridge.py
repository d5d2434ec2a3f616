"""The node's parameters: every entry of params.SCHEMA as a ROS parameter (dotted names, lists as
double arrays), and vehicle_sim's own params-file reading in front of rcl's.

* `precheck(argv)`: the --params-file files read with vehicle_sim's loader before rclpy starts
  (one-line errors naming the parameter), and the values of the sections rcl would not match
  (a bare `vehicle_sim:` section under a namespace, so one file serves every `-r __ns:=/carN`).
* `with_default_params_file(argv)`: without a --params-file, the installed config/default.yaml.
* `ParamsBridge`, a part of VehicleSimNode: declares the parameters with their descriptors
  (what `ros2 param describe` shows: unit, range, choices, read-only for the start-up-only ones),
  coerces ints to doubles for double parameters, refuses read-only changes in vehicle_sim's
  words and hands every accepted change to the Session at the next step boundary.
"""
from __future__ import annotations

import math
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter

from .. import params as params_mod
from ..installation.share import default_params_file
from ..params import SCHEMA, SPECS
from ..session_params import STARTUP_ONLY
from .host import NodeHost

NODE_NAME = 'vehicle_sim'
_ROS_OWNED = ('use_sim_time', 'start_type_description_service')

_TYPES = {float: Parameter.Type.DOUBLE, bool: Parameter.Type.BOOL, str: Parameter.Type.STRING,
          list: Parameter.Type.DOUBLE_ARRAY, tuple: Parameter.Type.STRING_ARRAY}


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


def _coerce(spec, value):
    """ints -> floats for double parameters (params files and `ros2 param set` write 1800)."""
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if spec.kind is list and value is not None and not isinstance(value, (str, bytes)) \
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    return value


class ParamsBridge(NodeHost):
    """The parameter side of VehicleSimNode (an rclpy Node): _declare_parameters() at start-up
    (reads _params_source, _file_values), then the set callbacks (use the node's session,
    _lockstep and _step_now())."""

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
            if name not in SPECS:
                params_mod.check_value(name, None, self._params_source)  # raises: unknown name
            spec = SPECS[name]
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


def with_default_params_file(argv: list[str]) -> tuple[list[str], str | None]:
    """argv with the installed default car (config/default.yaml of this install) as the first
    --params-file when argv names none, as ROS users expect of a node with defaults; the file
    comes first among the ROS arguments, so every -p given still overrides it. Returns (argv,
    the file added or None)."""
    if _arg_values(argv, '--params-file'):
        return argv, None
    path = str(default_params_file())
    if '--ros-args' in argv:
        i = argv.index('--ros-args') + 1
        return argv[:i] + ['--params-file', path] + argv[i:], path
    return argv + ['--ros-args', '--params-file', path], path


def precheck(argv: list[str]) -> tuple[str, dict]:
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

