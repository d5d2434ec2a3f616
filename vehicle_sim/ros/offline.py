"""A Session run offline into a vehicle_sim bag: the same bag the node records live.

`vehicle_sim_maneuver --offline` and the standard tests' kept runs (`vehicle_sim_test run`) both
drive a Session step by step with commands and record it; `run_into_bag` is their one loop, and
`record_inputs` drives it with a table of model inputs (a standard test's open-loop profile,
`standard_tests.simulate.applied_inputs`, or a closed-loop driver's applied inputs).
"""
from __future__ import annotations

from typing import Callable, Iterator, Optional, Sequence

import numpy as np

from .. import model
from ..bags.writer import Recorder, recorder_options
from ..errors import InvalidInput, NoResult
from ..params import Params
from ..session import Session
from .messages import CdrCodec


class BagNotCreated(InvalidInput):
    """The bag cannot be created (the directory holds a bag already, or is unwritable)."""


class CommandRejected(InvalidInput):
    """A command the simulator rejects (e.g. beyond steering.max_wheel_angle)."""


Commands = Sequence[tuple[str, float]]


def run_into_bag(params: Params, bag: str, drive: Callable[[Session], Iterator[tuple[int, Commands]]],
                 initial_state: Optional[np.ndarray] = None) -> Session:
    """Record a Session of `params` (started from `initial_state`, default straight running at
    simulation.initial_speed) into the new bag directory `bag`. `drive(session)` yields
    (k, commands): the (topic name, value) commands given at physics step k, after which the
    Session runs to step k; it may read the session between steps (a driver closing a loop).
    Diagnostics are recorded once a simulated second, at the steps k that are whole seconds, as
    the node publishes them. If `drive` returns a step number, the Session runs on to it.
    Returns the closed Session (outputs, status_seen, left_linear_range_at stay readable).
    Raises BagNotCreated, CommandRejected (both exit 2), or NoResult if recording failed on the
    way (exit 1: the run is not all in the bag)."""
    recorder = Recorder(bag, **recorder_options(params.node))
    if recorder.error:
        raise BagNotCreated(recorder.error)
    rate = round(params.simulation.physics_rate_hz)
    try:
        session = Session(params, codec=CdrCodec(), recorder=recorder, initial_state=initial_state)
        steps = drive(session)
        while True:
            try:
                k, commands = next(steps)
            except StopIteration as stop:
                if stop.value is not None:
                    session.run_to(stop.value)
                break
            for name, value in commands:
                reason = session.submit(name, value, at_step=k)
                if reason is not None:
                    raise CommandRejected(f'command rejected by the simulator: {reason}')
            session.run_to(k)
            if k % rate == 0:
                session.publish_diagnostics()
        session.close()
    finally:
        recorder.close()
    if session.recorder_error or recorder.error:
        raise NoResult(f'recording to {bag} failed: {session.recorder_error or recorder.error}')
    return session


def record_inputs(params: Params, U: np.ndarray, bag: str,
                  initial_state: np.ndarray | None = None) -> None:
    """Replay an input table U (one row of model inputs per physics step, as model.run takes
    it; angle or torque mode, speed, coasting and the force model's torque and acceleration
    commands are recorded as commands) through a Session
    started from
    `initial_state` (default: straight running at params' simulation.initial_speed) into the
    bag `bag`; the bag's metadata holds that state, so `vehicle_sim_bag check` replays it.
    Closed-loop tests keep their applied inputs as TestRun.extra['input_table'] (with
    extra['params'], the car, and extra['initial_state']: drivers.Run.recording) to be kept as
    bags the same way. The Session applies every command as given (no command timeout, no
    angle-command interpolation: the table already holds every step's input)."""
    p = params.replace(**{'command_timeout': 0.0, 'angle_command_interpolation': False})
    names = {model.U_SW_ANGLE: 'steering_wheel_angle_cmd',
             model.U_SW_TORQUE: 'steering_wheel_torque_cmd', model.U_SPEED: 'speed_cmd',
             model.U_COAST: 'coast_cmd', model.U_DRIVE_TORQUE: 'drive_torque_cmd',
             model.U_BRAKE_TORQUE: 'brake_torque_cmd', model.U_ACCELERATION: 'acceleration_cmd'}
    torques = (model.U_DRIVE_TORQUE, model.U_BRAKE_TORQUE, model.U_ACCELERATION)

    def drive(session):
        prev = None
        coasting = 0.0                   # the Session's U_COAST (a speed_cmd resets it to 0)
        for k in range(len(U)):
            u = U[k]
            changed = []
            if prev is None or u[model.U_SPEED] != prev[model.U_SPEED]:
                changed.append(model.U_SPEED)
                coasting = 0.0
            if u[model.U_COAST] != coasting:
                changed.append(model.U_COAST)      # after speed_cmd: the later command wins
                coasting = u[model.U_COAST]
            steer = model.U_SW_ANGLE if u[model.U_MODE] == model.MODE_ANGLE else model.U_SW_TORQUE
            if prev is None or u[model.U_MODE] != prev[model.U_MODE] or u[steer] != prev[steer]:
                changed.append(steer)
            if prev is not None and u[model.U_LON_SOURCE] != prev[model.U_LON_SOURCE]:
                # the force model's commands: the one whose source the table switches to (a
                # speed_cmd switches back, above); any of them changed since
                changed += [i for i in torques if u[i] != prev[i]] or \
                    [model.U_ACCELERATION if u[model.U_LON_SOURCE] == model.LON_ACCELERATION
                     else model.U_BRAKE_TORQUE]
            elif prev is not None:
                changed += [i for i in torques if u[i] != prev[i]]
            # a step without a change runs only where the Session publishes (every decimation-th)
            if changed or k % session.decimation == 0:
                yield k, [(names[i], float(u[i])) for i in changed]
            prev = u
        return len(U)

    run_into_bag(p, bag, drive, initial_state)
