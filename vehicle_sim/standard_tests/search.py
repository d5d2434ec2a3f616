"""The one converging search of a test's input amplitude (no ROS).

A standard test that prescribes a response level (ISO 7401: a steady lateral acceleration;
ISO 13674-1 weave: a peak lateral acceleration of the sine) finds the steering-wheel amplitude
that gives it on the car with `converge`: a bracket [lo, hi] in (0, steering lock], lo a valid
run below the target, hi a valid run at or above it or an invalid one (a car past its limit
that slides, spins or has no steady state), closed by regula falsi (Illinois) where both ends
are valid and by bisection where not. The amplitude is a magnitude (the caller applies the
requested direction), so the search keeps the direction and the lock by construction, and it
ends at the target to `exact` (1e-9 relative; SEARCH_TOLERANCE = 0.5 % at most) or raises
NoAnswer('target_not_reached') naming the most the car reaches on a grid of amplitudes up to
the lock.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from . import validity
from .validity import NoAnswer

SEARCH_TOLERANCE = 0.005     # relative: a search ends within 0.5 % of its target (or says not)
SEARCH_ITERATIONS = 30       # runs a search may take after its first guess
GRID_POINTS = 12             # amplitudes up to the lock tried for the most the car reaches
REFINE_ITERATIONS = 12       # golden-section steps about the grid's best (0.618^12: 0.3 %)

# measure(amplitude) -> (response in the requested direction, whether the run is valid: steady
# or periodic and without a model verdict)
Measure = Callable[[float], tuple[float, bool]]


def converge(measure: Measure, target: float, first: float, lock: float, quantity: str,
             condition: str, where: dict, exact: float = 1e-9) -> float:
    """The amplitude a in (0, lock] with measure(a) = target (> 0), starting from the guess
    `first` (a linear estimate: exact for a linear car, whose first run then ends the search).
    `quantity` names the response in the message ('the steady lateral acceleration'),
    `condition` the run ('at 100 km/h')."""
    best = (0.0, 0.0)                     # (response, amplitude) of the largest valid response
    lo, f_lo = 0.0, -target               # the response to no input is 0 (straight running)
    hi = f_hi = None                      # f_hi None: hi is not valid (past the limit)
    a = min(first, lock)
    for i in range(SEARCH_ITERATIONS):
        value, valid = measure(a)
        if valid and value > best[0]:
            best = (value, a)
        f = value - target
        if valid and abs(f) <= exact * target:
            return a
        if valid and f < 0.0:
            lo, f_lo = a, f
            if hi is None:                # not bracketed yet: further out, up to the lock
                if a >= lock:
                    break
                grow = a * target / value if value > 0.0 else 2.0 * a
                a = min(lock, grow if i == 0 else max(grow * 1.02, a * 1.05))
                continue
        else:
            hi, f_hi = a, (f if valid else None)
        if hi - lo <= 1e-12 * hi:
            break
        if f_hi is not None:              # Illinois: the end that stayed has its miss halved
            a_new = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
            if f < 0.0:
                f_hi *= 0.5
            else:
                f_lo *= 0.5
        else:
            a_new = 0.5 * (lo + hi)
        a = a_new if lo < a_new < hi else 0.5 * (lo + hi)
    if f_hi is not None and abs(f_hi) <= SEARCH_TOLERANCE * target:
        assert hi is not None             # f_hi is only ever set together with hi
        return hi
    if lo > 0.0 and abs(f_lo) <= SEARCH_TOLERANCE * target:
        return lo
    best = most_reached(measure, lock, best)
    most = (f'{quantity} peaks at {best[0]:.3g} m/s^2 (at {best[1]:.3g} rad)' if best[0] > 0.0
            else f'no steering-wheel angle gives {quantity}')
    raise NoAnswer(validity.TARGET_NOT_REACHED,
                   f'{most}; the target is {target:g} m/s^2 {condition} '
                   f'(steering lock {lock:g} rad)', where)


def most_reached(measure: Measure, lock: float, best: tuple[float, float] = (0.0, 0.0)
                 ) -> tuple[float, float]:
    """(response, amplitude) of the largest valid response up to the lock: the best of `best`
    and a grid of GRID_POINTS amplitudes, refined by golden-section search between the grid
    neighbours of the grid's best (the response peaks where the tyres saturate; an invalid
    run counts as no response)."""
    def score(a):
        value, valid = measure(float(a))
        return value if valid else -np.inf

    grid = np.linspace(lock / GRID_POINTS, lock, GRID_POINTS)
    values = [score(a) for a in grid]
    i = int(np.argmax(values))
    if values[i] > best[0]:
        best = (float(values[i]), float(grid[i]))
    if not np.isfinite(values[i]):
        return best
    lo, hi = (grid[i - 1] if i else 0.0), (grid[i + 1] if i + 1 < len(grid) else grid[i])
    r = 0.5 * (np.sqrt(5.0) - 1.0)
    c, d = hi - r * (hi - lo), lo + r * (hi - lo)
    fc, fd = score(c), score(d)
    for _ in range(REFINE_ITERATIONS):
        for a, f in ((c, fc), (d, fd)):
            if f > best[0]:
                best = (float(f), float(a))
        if fc >= fd:
            hi, d, fd = d, c, fc
            c = hi - r * (hi - lo)
            fc = score(c)
        else:
            lo, c, fc = c, d, fd
            d = lo + r * (hi - lo)
            fd = score(d)
    for a, f in ((c, fc), (d, fd)):
        if f > best[0]:
            best = (float(f), float(a))
    return best
