"""The limits every input meets on its way into the model, in one place (no ROS).

A steering robot or a driver cannot turn the wheel past the rack end stop, nor push it harder
than its actuator can: an angle command past steering.max_wheel_angle saturates at the lock, a
torque past steering.max_wheel_torque at that torque, a rear-steer angle at MAX_REAR_STEER. The
node's Session (live commands), the offline standard tests, their closed-loop drivers and the
sweeps all put their inputs through this module, so a run's KPIs, its plots and its kept bag
(replayed through the Session) describe one and the same run. The wheel's rate limit
(steering.max_wheel_rate) acts inside the model, on every path alike.

Commands outside a physical range (a negative speed, a speed above MAX_SPEED, a disturbance
force no road could apply) are not saturated but refused: they are no car's input.
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from . import model
from .errors import InvalidInput
from .params import ParameterError, Params, check_value
from .topics import COMMAND_TOPICS

MAX_SPEED = 100.0             # m/s, speed_cmd in [0, MAX_SPEED]
MAX_REAR_STEER = 0.2          # rad, |rear_steer_angle_cmd|
MAX_SIDE_FORCE = 50000.0      # N, |disturbance.force.y|
MAX_YAW_MOMENT = 100000.0     # N m, |disturbance.torque.z|

# the input-table column of each saturating command (model.U_*)
COLUMNS = {'steering_wheel_angle_cmd': model.U_SW_ANGLE,
           'steering_wheel_torque_cmd': model.U_SW_TORQUE,
           'rear_steer_angle_cmd': model.U_REAR_STEER}


def saturation_limit(params: Params, name: str) -> Optional[tuple[float, str, str]]:
    """(limit, unit, what sets it) of a command that saturates at +-limit, else None."""
    if name == 'steering_wheel_angle_cmd':
        return params.steering.max_wheel_angle, 'rad', 'steering.max_wheel_angle'
    if name == 'steering_wheel_torque_cmd':
        return params.steering.max_wheel_torque, 'N m', 'steering.max_wheel_torque'
    if name == 'rear_steer_angle_cmd':
        return MAX_REAR_STEER, 'rad', 'MAX_REAR_STEER'
    if name == 'drive_torque_cmd':
        return params.vehicle.max_drive_torque, 'N m', 'vehicle.max_drive_torque'
    if name == 'brake_torque_cmd':
        return params.vehicle.max_brake_torque, 'N m', 'vehicle.max_brake_torque'
    return None


def saturate(params: Params, name: str, value: float) -> tuple[float, Optional[str]]:
    """(the value applied, None) or (the value at its limit, a one-line note of the saturation)."""
    limit = saturation_limit(params, name)
    if limit is None or abs(value) <= limit[0]:
        return value, None
    lim, unit, why = limit
    clipped = math.copysign(lim, value)
    return clipped, f'{name}: {value:g} {unit} saturated at {clipped:g} {unit} ({why})'


def _limit(params: Params, name: str) -> tuple[float, str, str]:
    """saturation_limit of a command of COLUMNS (each of them saturates)."""
    limit = saturation_limit(params, name)
    if limit is None:
        raise ValueError(f'{name} has no saturation limit')
    return limit


class InputError(InvalidInput):
    """An input no car can be given (one line naming the command and its range)."""


def limit_table(params: Params, U: np.ndarray) -> tuple[np.ndarray, dict[str, int]]:
    """An input table (rows of model inputs, one per physics step) as the car can apply it: the
    saturating commands clipped at their limits, exactly as the Session clips a live command.
    Returns the applied table (a copy where anything was clipped) and, per command name, the
    number of steps at which the command asked for more than its limit. A speed outside
    [0, MAX_SPEED] raises InputError."""
    U = np.asarray(U, dtype=float)
    speed = U[:, model.U_SPEED]
    bad = np.nonzero(~((speed >= 0.0) & (speed <= MAX_SPEED)))[0]
    if len(bad):
        raise InputError(f'speed_cmd: {speed[bad[0]]:g} m/s at step {int(bad[0])} is outside '
                         f'[0, {MAX_SPEED:g}] m/s')
    saturated: dict[str, int] = {}
    out = U
    for name, column in COLUMNS.items():
        lim = _limit(params, name)[0]
        over = np.abs(U[:, column]) > lim
        if name == 'steering_wheel_angle_cmd':
            over &= U[:, model.U_MODE] == model.MODE_ANGLE
        elif name == 'steering_wheel_torque_cmd':
            over &= U[:, model.U_MODE] == model.MODE_TORQUE
        n = int(np.count_nonzero(over))
        if n:
            if out is U:
                out = U.copy()
            saturated[name] = n
        # the column is clipped in every row (the angle held in torque mode was clipped when
        # it was applied), so the replayed bag holds the same numbers
        if np.any(np.abs(U[:, column]) > lim):
            if out is U:
                out = U.copy()
            np.clip(out[:, column], -lim, lim, out=out[:, column])
    return out, saturated


def describe(saturated: dict[str, int], params: Params, rate_hz: float) -> str:
    """One line: which commands were held at their limits and for how long."""
    parts = []
    for name, n in saturated.items():
        lim, unit, why = _limit(params, name)
        parts.append(f'{name} held at {lim:g} {unit} ({why}) for {n / rate_hz:.3g} s')
    return '; '.join(parts)


def _finite(name: str, value: Any) -> Optional[str]:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f'{name}: {value!r} is not a number'
    if not math.isfinite(value):
        return f'{name}: {value!r} is not a finite number'
    return None


# the force model's commands: the input each sets and the source it makes drive (the latest of
# these and speed_cmd decides, docs/longitudinal.md)
LONGITUDINAL_COMMANDS = {'drive_torque_cmd': (model.U_DRIVE_TORQUE, model.LON_TORQUE),
                         'brake_torque_cmd': (model.U_BRAKE_TORQUE, model.LON_TORQUE),
                         'acceleration_cmd': (model.U_ACCELERATION, model.LON_ACCELERATION)}
MAX_ACCELERATION_CMD = 50.0      # m/s^2, |acceleration_cmd| (five times what a tyre gives)


def check_command(p: Params, name: str, value: Any) -> Optional[str]:
    """None if the command is acceptable under the parameters p, else a one-line reason."""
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
