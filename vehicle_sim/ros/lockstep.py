"""Lockstep stepping: the bookkeeping of "which controllers answered this control period".

No ROS import: the node (vehicle_sim.ros.node) asks the graph whether the controllers are
connected and feeds arrivals in; Lockstep decides when the simulation may step on, and
LockstepPeriods (a part of the node's pacing thread) runs one control period (docs/testing.md).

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

from .host import NodeHost
from .pacing import MAX_LAG_S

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


class LockstepPeriods(NodeHost):
    """The lockstep side of VehicleSimNode's pacing thread. Uses the node's session, _lockstep,
    _outputs, _subs_by_name, _latest, _last_msgs, _lockstep_open, _stop, _anchor, _h and the
    pacing's _diagnostics_tick."""

    def _leave_lockstep(self) -> None:
        """Back from lockstep to paced stepping: no period open any more."""
        self._lockstep.state = OFF
        self._lockstep_open = False

    def _lockstep_warnings(self) -> list[str]:
        """The lockstep lines of a /diagnostics status: timeouts since the last, or the wait."""
        warnings = []
        ls = self._lockstep
        fresh = ls.fresh_timeouts()
        if fresh:
            warnings.append(f'{fresh} lockstep timeout(s) since the last status: '
                            f'{ls.last_timeout}')
        if self._latest.simulation.sync == 'lockstep' and ls.state == WAITING_FOR_CONTROLLERS \
                and ls.period_step is not None:
            warnings.append(f'lockstep: waiting for {ls.waiting_reason}')
        return warnings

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
                def names(topic):
                    return self._subs_by_name[topic].topic_name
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
