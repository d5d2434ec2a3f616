"""Lockstep stepping: the bookkeeping of "which controllers answered this control period".

No ROS import: the node (vehicle_sim.ros.node) asks the graph whether the controllers are
connected and feeds arrivals in; Lockstep decides when the simulation may step on, and
LockstepPeriods (lockstep_periods.py, a part of the node's pacing thread) runs one control period
(docs/testing.md).

Contract (simulation.sync = lockstep, per docs/design.md's step boundaries):
  * the control period is N = physics_rate_hz / control_rate_hz steps (control_rate_hz 0 = the
    publish rate); its boundaries K are multiples of N, and each is a publish boundary;
  * at boundary K the node publishes outputs(x_K, u_K) and then waits until every topic in
    simulation.lockstep_topics delivered a message, or simulation.lockstep_timeout wall
    seconds passed (a timeout, counted, logged and on /diagnostics);
  * every message counted for period K is applied at step boundary K + 1, the first boundary
    after its arrival (as in real time), so the commands that answer the outputs of K act on
    x_{K+1} .. x_{K+N} and the run re-simulates exactly from the bag's applied inputs;
  * stepping starts only when every declared topic has a publisher and at least one output has
    a subscriber, and returns to that wait whenever a declared topic loses its last publisher.
"""
from __future__ import annotations

import threading
import time
from typing import Callable, Iterable


OFF = 'off'                   # simulation.sync is not lockstep
WAITING_FOR_CONTROLLERS = 'waiting_for_controllers'
WAITING_FOR_COMMANDS = 'waiting_for_commands'
STEPPING = 'stepping'


class Lockstep:
    """Which declared command topics answered the current control period; thread-safe.

    begin(K) before publishing the outputs of boundary K; from the subscription callbacks
    apply_step() (where to queue the message) and, once it is queued, answered(topic);
    wait() in the stepping thread."""

    def __init__(self, topics: Iterable[str] = (), timeout: float = 2.0):
        self._cond = threading.Condition()
        self.topics: tuple[str, ...] = tuple(topics)
        self.timeout = timeout
        self.period_step: int | None = None   # boundary K of the period being answered
        self._answered: set[str] = set()
        self.state = OFF
        self.waiting_reason = ''
        self.periods = 0            # control periods answered in full
        self.timeouts = 0           # control periods stepped on after a timeout
        self._timeouts_reported = 0
        self.last_timeout = ''      # one line: which topics, at which sim time
        self.wait_total = 0.0       # wall seconds spent waiting for answers
        self.wait_max = 0.0
        self._wake = False

    def configure(self, topics: Iterable[str], timeout: float) -> None:
        with self._cond:
            self.topics, self.timeout = tuple(topics), timeout
            self._wake = True
            self._cond.notify_all()

    def wake(self) -> None:
        """Make a wait() return early to re-read the configuration (parameter changes, stop)."""
        with self._cond:
            self._wake = True
            self._cond.notify_all()

    # ----- called by the stepping thread -----
    def begin(self, k: int) -> None:
        """A new control period at boundary k: nothing answered yet."""
        with self._cond:
            self.period_step = k
            self._answered = set()

    def missing(self) -> list[str]:
        with self._cond:
            return [t for t in self.topics if t not in self._answered]

    def wait(self, timeout: float) -> list[str]:
        """Block until every declared topic answered, or timeout seconds, or wake().

        Returns the topics still missing (empty when answered)."""
        end = time.monotonic() + timeout
        with self._cond:
            self._wake = False
            while True:
                missing = [t for t in self.topics if t not in self._answered]
                if not missing or self._wake:
                    return missing
                remaining = end - time.monotonic()
                if remaining <= 0.0:
                    return missing
                self._cond.wait(remaining)

    def timed_out(self, missing: list[str], names: Callable[[str], str], sim_time: float) -> str:
        """Count a timeout; returns its one-line description (logged and in diagnostics)."""
        self.timeouts += 1
        self.last_timeout = (f'no message on {", ".join(names(t) for t in missing)} for the '
                             f'outputs at t = {sim_time:.6f} s within {self.timeout:g} s: '
                             'stepped on with the last commands')
        return self.last_timeout

    def fresh_timeouts(self) -> int:
        fresh = self.timeouts - self._timeouts_reported
        self._timeouts_reported = self.timeouts
        return fresh

    # ----- called by the subscription callbacks -----
    def apply_step(self) -> int | None:
        """The step boundary to apply a message arriving now at: the one after the open
        period's boundary K (K + 1), or None (the next boundary) before the first period."""
        k = self.period_step
        return None if k is None else k + 1

    def answered(self, topic: str) -> None:
        """A message arrived on a command topic (call after queuing it in the Session)."""
        if topic not in self.topics:
            return
        with self._cond:
            if self.period_step is not None and topic not in self._answered:
                self._answered.add(topic)
                if len(self._answered) >= len(self.topics):
                    self._cond.notify_all()

    def diagnostics(self) -> dict[str, str]:
        mean = self.wait_total / self.periods if self.periods else 0.0
        return {
            'lockstep_state': self.state,
            'lockstep_topics': ', '.join(self.topics),
            'lockstep_waiting_for': (self.waiting_reason if self.state == WAITING_FOR_CONTROLLERS
                                     else ', '.join(self.missing())
                                     if self.state == WAITING_FOR_COMMANDS else ''),
            'lockstep_periods': str(self.periods),
            'lockstep_timeouts': str(self.timeouts),
            'lockstep_last_timeout': self.last_timeout,
            'lockstep_wait_mean_ms': f'{mean * 1e3:.3f}',
            'lockstep_wait_max_ms': f'{self.wait_max * 1e3:.3f}',
        }
