"""A Session run offline into a vehicle_sim bag: the same bag the node records live.

`vehicle_sim_maneuver --offline` and the standard tests' kept runs (`vehicle_sim_test run`) both
drive a Session step by step with commands and record it; this is their one loop.
"""
from __future__ import annotations

from typing import Callable, Iterator, Optional, Sequence

import numpy as np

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
