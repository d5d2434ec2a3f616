"""Opt-in real-time scheduling for the node (parameter
`simulation.realtime_priority`; no ROS imports).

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
import os

MCL_CURRENT, MCL_FUTURE = 1, 2       # <sys/mman.h>, Linux


def name_os_thread(name: bytes) -> None:
    """Name the calling thread for the OS (/proc/<pid>/task/<tid>/comm, at most 15 bytes), so its
    CPU time can be read from outside the process (bench/node.py); best effort, Linux only."""
    try:
        ctypes.CDLL(None).prctl(15, name, 0, 0, 0)      # PR_SET_NAME
    except (OSError, AttributeError):
        pass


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
