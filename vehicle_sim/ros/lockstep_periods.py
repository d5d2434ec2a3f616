"""The lockstep side of the node's pacing thread: one control period at a time, as Lockstep
(lockstep.py) decides, between the controllers' answers and the paced publish boundaries."""
from __future__ import annotations

import time

from .host import NodeHost
from .lockstep import OFF, STEPPING, WAITING_FOR_COMMANDS, WAITING_FOR_CONTROLLERS
from .pacing import MAX_LAG_S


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
