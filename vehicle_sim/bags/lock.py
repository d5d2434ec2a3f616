"""The advisory lock a recorder holds on its bag directory while it writes (no ROS).

The recorder creates ``<bag>/.vehicle_sim_recording.lock`` holding its process id and keeps an
exclusive ``flock`` on it until the bag is closed (then the file is removed). The kernel drops
the lock when the process dies, even by SIGKILL, so a lock file left by a killed recorder is
stale and :func:`holder` returns None for it; ``vehicle_sim_bag recover`` removes it.
Readers (`info`, `check`, `recover`, ...) call :func:`holder` and refuse a bag being recorded
instead of reading or replacing files a live writer is still appending to.
"""
from __future__ import annotations

import fcntl
import os

LOCK_NAME = '.vehicle_sim_recording.lock'


def lock_path(path: str) -> str:
    """The lock file of a bag directory, or of the directory holding a single .mcap file."""
    bag_dir = path if os.path.isdir(path) else os.path.dirname(os.path.abspath(path))
    return os.path.join(bag_dir, LOCK_NAME)


def acquire(bag_dir: str) -> int:
    """Create and lock the bag's lock file; returns its descriptor. Raises OSError (naming the
    holder) when another live recorder holds it."""
    path = lock_path(bag_dir)
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise OSError(f'bag is being recorded by another recorder ({_pid_text(path)})') from None
    os.ftruncate(fd, 0)
    os.write(fd, f'{os.getpid()}\n'.encode())
    return fd


def release(fd: int, bag_dir: str) -> None:
    """Remove the lock file and drop the lock (best effort: a failure leaves a stale file)."""
    try:
        os.unlink(lock_path(bag_dir))
    except OSError:
        pass
    try:
        os.close(fd)
    except OSError:
        pass


def holder(path: str) -> str | None:
    """'process <pid>' if a live recorder holds the lock of the bag at path, else None."""
    lp = lock_path(path)
    try:
        fd = os.open(lp, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return _pid_text(lp)
    finally:
        os.close(fd)            # also drops the shared lock just taken
    return None


def remove_stale(path: str) -> bool:
    """Remove a lock file no live process holds; True if one was removed."""
    lp = lock_path(path)
    if os.path.exists(lp) and holder(path) is None:
        try:
            os.unlink(lp)
            return True
        except OSError:
            return False
    return False


def _pid_text(lock_file: str) -> str:
    try:
        with open(lock_file, encoding='ascii') as fh:
            pid = fh.read().strip()
    except (OSError, UnicodeDecodeError):
        pid = ''
    return f'process {pid}' if pid.isdigit() else 'another process'


def refuse_message(path: str, who: str, action: str = 'read it once that recorder stops') -> str:
    """The one-line refusal: '<path>: being recorded by process <pid> (...); <action>'."""
    return f'{path}: being recorded by {who} (it holds {LOCK_NAME}); {action}'
