"""The parameter rules of a running Session (no ROS imports): which parameters only take
effect at start-up, which lists are one curve and change together, the physics step and the
publish decimation the rates imply, and the parameter set written as a ROS 2 params file (the
bag's `vehicle_sim` metadata, from which a replay rebuilds the car).
"""
from __future__ import annotations

from typing import Any

import yaml

from . import reference_path as path_mod
from .params import ParameterError, Params

# Parameters that cannot change while running (the step size defines t_k; the bag is opened once).
STARTUP_ONLY = ('simulation.physics_rate_hz', 'record', 'record_dir', 'bag_name',
                'record_failure_action', 'bag_split_size', 'bag_split_duration',
                'bag_chunk_duration', 'bag_compression', 'bag_compression_level',
                'bag_chunk_size', 'foxglove.port', 'foxglove.host',
                'simulation.realtime_priority', 'interface.profile')

# Lists that form one table (x points, values): set together, validated as a pair.
CURVE_PAIRS = (('steering.boost_torque', 'steering.boost_assist'),
               ('steering.boost_speed', 'steering.boost_speed_factor'))


def same_value(a: Any, b: Any) -> bool:
    """Whether a start-up-only parameter is given its current value (a reloaded dump)."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return list(a) == list(b)
    return type(a) is type(b) and a == b or (isinstance(a, (int, float)) and not isinstance(
        a, bool) and isinstance(b, float) and float(a) == b)


def list_length(value: Any) -> int:
    """The number of points of a curve list (-1 for a scalar)."""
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

