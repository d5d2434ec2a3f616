"""The node's pacing: its pacing thread (PacingLoop, a part of VehicleSimNode) and the opt-in
real-time scheduling of its threads (parameter `simulation.realtime_priority`). No ROS imports:
the bag writer names its thread the same way (vehicle_sim.threads).

PacingLoop runs the Session one publish period at a time. With real_time_factor r > 0, publish
boundary K is due at wall time T0 + (K - K0) h / r, measured from an absolute anchor (T0, K0) so
that no error accumulates; a boundary processed more than one publish period late counts as an
overrun and the loop catches up without sleeping; if it falls more than MAX_LAG_S behind, it
re-anchors and reports the time lost in diagnostics (`wall_time_lost_s`). With r = 0 (or
simulation.sync free) it runs as fast as possible. In lockstep it hands each control period to
the node's LockstepPeriods (vehicle_sim.ros.lockstep). /diagnostics goes out once a wall second.

`enter(priority)` puts every thread of the node's process under SCHED_FIFO at that priority
(1-99) and locks the process's memory (mlockall(MCL_CURRENT | MCL_FUTURE)), so that neither other
processes' time slices nor page faults delay a publish boundary. Every thread, not only the pacing
thread: the pacing thread needs the GIL, and a GIL held by a normally scheduled executor or DDS
thread that another process preempted would stall it just the same (priority inversion; under
load, SCHED_FIFO on the pacing thread alone made its p99 no better, BENCHMARKS.md). Threads
created later inherit the policy. Where the system
does not permit it (no CAP_SYS_NICE / RLIMIT_RTPRIO, no CAP_IPC_LOCK / RLIMIT_MEMLOCK, not Linux)
the thread keeps normal scheduling and the result says why, in one line, for the node to warn.

Free running (real_time_factor 0) never runs under SCHED_FIFO: a real-time thread that never
sleeps would take a whole core from everything else; `leave()` returns to normal scheduling.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import threading
import time

from ..threads import name_os_thread
from .host import NodeHost

MCL_CURRENT, MCL_FUTURE = 1, 2       # <sys/mman.h>, Linux
MAX_LAG_S = 1.0          # wall seconds behind schedule before the pacing re-anchors
DIAGNOSTICS_PERIOD_S = 1.0
JITTER_BIN_S = 1e-5
JITTER_BINS = 2000


def _mlockall() -> str | None:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
            return os.strerror(ctypes.get_errno())
    except (OSError, AttributeError) as exc:
        return str(exc)
    return None


def _threads() -> list[int]:
    try:
        return sorted(int(t) for t in os.listdir('/proc/self/task'))
    except OSError:
        return [0]                       # no /proc: the calling thread only


def _set_all(policy: int, priority: int) -> None:
    """policy for every thread of the process (the calling thread first, so it fails first)."""
    os.sched_setscheduler(0, policy, os.sched_param(priority))
    for tid in _threads():
        try:
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
        except ProcessLookupError:       # a thread that ended meanwhile
            pass


def enter(priority: int) -> tuple[bool, str]:
    """(True, description) when the process's threads now run SCHED_FIFO at priority with memory
    locked; (False, one-line reason) when they keep normal scheduling."""
    if not hasattr(os, 'sched_setscheduler'):
        return False, 'SCHED_FIFO is not available on this system: normal scheduling'
    try:
        _set_all(os.SCHED_FIFO, int(priority))
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        return False, (f'SCHED_FIFO priority {int(priority)} not permitted ({reason}; needs '
                       'CAP_SYS_NICE or an RLIMIT_RTPRIO, e.g. `ulimit -r`): normal scheduling')
    error = _mlockall()
    if error is not None:
        return True, (f'SCHED_FIFO priority {int(priority)}, but memory not locked ({error}; '
                      'needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK, `ulimit -l`)')
    return True, f'SCHED_FIFO priority {int(priority)}, memory locked'


def leave() -> None:
    """Back to normal scheduling (SCHED_OTHER) for every thread of the process."""
    if hasattr(os, 'sched_setscheduler'):
        try:
            _set_all(os.SCHED_OTHER, 0)
        except OSError:
            pass


def check(priority: float) -> int:
    """The priority as an int; ParameterError unless it is a whole number (0 = off)."""
    from ..params import ParameterError
    if priority != int(priority):
        raise ParameterError(f"parameter 'simulation.realtime_priority' = {priority:g} must be "
                             'a whole number')
    return int(priority)


class PacingScheduling:
    """The node's scheduling: SCHED_FIFO while real_time_factor > 0 (when asked for and
    permitted), normal otherwise. Call update(rtf) from the pacing thread at its start and on
    every change of real_time_factor. `status` is what diagnostics shows."""

    def __init__(self, priority: int, warn, info):
        self.priority, self._warn, self._info = priority, warn, info
        self.active = False
        self.status = 'normal scheduling'

    def update(self, real_time_factor: float) -> None:
        if self.priority <= 0:
            return
        if real_time_factor > 0.0 and not self.active:
            self.active, self.status = enter(self.priority)
            (self._info if self.active and 'not locked' not in self.status
             else self._warn)(f'simulation.realtime_priority: {self.status}')
        elif real_time_factor <= 0.0 and self.active:
            leave()
            self.active = False
            self.status = 'normal scheduling (free running)'
            self._info('simulation.realtime_priority: real_time_factor 0, back to normal scheduling')
        elif real_time_factor <= 0.0 and self.status == 'normal scheduling':
            self.status = 'normal scheduling (free running)'
            self._warn('simulation.realtime_priority is ignored while '
                       'real_time_factor is 0 (a real-time thread that never sleeps would take '
                       'a whole core): normal scheduling')


class PacingLoop(NodeHost):
    """The pacing side of VehicleSimNode (see the module doc): _init_pacing() while the node is
    built, start() once it is in an executor. Uses the node's session, params, _latest, _h,
    _anchor, _outputs, _lockstep, _recorder and its LockstepPeriods."""

    def _init_pacing(self) -> None:
        self.overruns = 0
        self._overruns_reported = 0
        self.max_lag = 0.0
        self.lag = 0.0
        self.time_lost = 0.0
        self.publish_walltimes: list[float] | None = None   # set to [] to collect (benchmarks)
        # |publish interval - publish period| histogram, 10 us bins, last bin = 20 ms or more
        self.jitter_hist = [0] * (JITTER_BINS + 1)
        self.scheduling = PacingScheduling(
            check(self.params.simulation.realtime_priority), self.get_logger().warning,
            self.get_logger().info)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    def _step_now(self) -> int | None:
        """The first step boundary at or after now (None when running as fast as possible; in
        lockstep the boundary after the open control period's, see vehicle_sim.ros.lockstep)."""
        if self._latest.simulation.sync == 'lockstep':
            return self._lockstep.apply_step()
        t0, k0, rtf = self._anchor
        if rtf <= 0.0:
            return None
        return k0 + max(0, math.ceil((time.monotonic() - t0) * rtf / self._h - 1e-9))

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run_guarded, name='vehicle_sim_pacing',
                                        daemon=True)
        self._thread.start()

    def _run_guarded(self) -> None:
        name_os_thread(b'pacing')      # its CPU time apart (bench/node.py)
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
                self._leave_lockstep()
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
        warnings += self._lockstep_warnings()
        ls = self._lockstep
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

