"""Warnings throttled per key (no ROS): one line a second per input topic, not one for all.

rclpy's `throttle_duration_sec` throttles per call site, and the node logs every rejected
command from one callback factory: a bad /speed_cmd stream then silenced the warning for a bad
/steering_wheel_angle_cmd that arrived within the same second. `Throttle` keeps one clock per
key (the topic, and what happened to it), so each topic's first problem is always shown.
"""
from __future__ import annotations

import threading
import time
from typing import Callable, Hashable


class Throttle:
    """`ready(key)` is True at most once per `period` seconds for each key; `suppressed(key)`
    counts the calls it said False to since the last True (shown with the next warning)."""

    def __init__(self, period: float = 1.0, clock: Callable[[], float] = time.monotonic):
        self.period, self._clock = period, clock
        self._last: dict[Hashable, float] = {}
        self._skipped: dict[Hashable, int] = {}
        self._lock = threading.Lock()     # the node's callbacks may run on several threads

    def ready(self, key: Hashable) -> bool:
        now = self._clock()
        with self._lock:
            last = self._last.get(key)
            if last is not None and now - last < self.period:
                self._skipped[key] = self._skipped.get(key, 0) + 1
                return False
            self._last[key] = now
            return True

    def take_suppressed(self, key: Hashable) -> int:
        """How many warnings of `key` were held back since its last one (and reset to 0)."""
        with self._lock:
            return self._skipped.pop(key, 0)

    def message(self, key: Hashable, text: str) -> str | None:
        """`text` if `key` may warn now (with the count held back since, if any), else None."""
        if not self.ready(key):
            return None
        skipped = self.take_suppressed(key)
        return text if not skipped else f'{text} ({skipped} more since the last warning)'
