"""OS-level names for the package's own threads (the pacing thread, the bag writer), so their
CPU time can be read from outside the process (bench/node.py)."""
from __future__ import annotations

import ctypes


def name_os_thread(name: bytes) -> None:
    """Name the calling thread for the OS (/proc/<pid>/task/<tid>/comm, at most 15 bytes), so its
    CPU time can be read from outside the process (bench/node.py); best effort, Linux only."""
    try:
        ctypes.CDLL(None).prctl(15, name, 0, 0, 0)      # PR_SET_NAME
    except (OSError, AttributeError):
        pass
