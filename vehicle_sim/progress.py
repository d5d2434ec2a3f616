"""The progress bar of vehicle_sim's executables, on stderr.

On a terminal one line redrawn in place (at most ten times a second, and at the end); in a log
(stderr not a terminal) a line at each tenth of the way, so a CI log stays short. The line shows
the bar, the percentage, the elapsed time, an ETA once part of the work is done in this run, and
the caller's note (e.g. '12/40 batches, 1200/4000 runs').
"""
from __future__ import annotations

import math
import sys
import time

WIDTH = 30                  # characters of the bar
REDRAW_PERIOD = 0.1         # s between redraws on a terminal


class Progress:
    """`bar(done)` after each piece of work (done of total; units are the caller's), then
    `bar.finish()`. `start`: work already done before this run (a resumed study), left out of
    the ETA. A disabled bar draws nothing."""

    def __init__(self, total: float, label: str = '', enabled: bool = True, stream=None,
                 start: float = 0):
        self.total = max(1, total)
        self.label = label
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, 'isatty') and self.stream.isatty()
        self.start = start
        self.t0 = time.monotonic()
        self.last = -math.inf
        self.last_decile = -1
        self.shown = False

    def __call__(self, done: float, note: str = '') -> None:
        if not self.enabled:
            return
        frac = min(1.0, done / self.total)
        now = time.monotonic()
        if self.tty:
            if now - self.last < REDRAW_PERIOD and frac < 1.0:
                return
        else:
            decile = int(frac * 10)
            if decile == self.last_decile:
                return
            self.last_decile = decile
        self.last = now
        elapsed = now - self.t0
        new = done - self.start
        eta = '' if new <= 0 or frac >= 1.0 else \
            f', ETA {elapsed / new * (self.total - done):.0f} s'
        fill = int(frac * WIDTH)
        line = (f'{self.label + " " if self.label else ""}[{"#" * fill}{"." * (WIDTH - fill)}] '
                f'{100 * frac:5.1f}%{", " + note if note else ""}, {elapsed:.1f} s{eta}')
        self.stream.write('\r' + line if self.tty else line + '\n')
        self.stream.flush()
        self.shown = True

    def finish(self) -> None:
        """End the redrawn line on a terminal."""
        if self.enabled and self.tty and self.shown:
            self.stream.write('\n')
            self.stream.flush()
            self.shown = False
