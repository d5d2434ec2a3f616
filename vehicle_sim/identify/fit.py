"""Weighted nonlinear least squares over measured records (no ROS).

Residuals: for every record, fitted signal s and sample i, r = (y_sim,i + offset_s - y_meas,i) /
sigma_s, y_sim taken `delay_s` earlier (names.py). Minimised by scipy.optimize.least_squares
('trf', bounds of names.resolve) in theta = value / scale. The Jacobian comes with each residual:
the trial car and, for every unknown that needs a new simulation (names.Unknown.on_inputs), the
car perturbed by +-STEP in theta, all simulated in one batch call per record and input table
(central differences; one-sided beside a bound or a rejected car). An output's offset or delay
needs no simulation: its columns are differences of the interpolated prediction.

A candidate the model rejects (a parameter set params refuses, or a run the model flags as
diverged or above its critical speed: validity.model_verdict) gets the residual of a car that
predicts nothing, times PENALTY: large and finite, so the trust region steps back, never stops.

Weights: sigma_s as given, else from the residuals: a first pass weights each signal by the
noise its second differences show (difference_noise), then sigma_s is the RMS of its
residuals (at least NOISE_FLOOR of the signal's
RMS) and the fit is repeated from the last solution, until the sigmas settle (PASSES at most).
Restarts: the first pass starts from the base values and from every car parameter times each
of START_FACTORS (nuisances at 0), side by side in the same batch calls (gather.py); the lowest
cost wins. A restart that comes within SAME_BASIN of a start that has converged stops there: it
is heading for the same minimum, and following it to the end would cost rounds of the batch.

Uncertainty (uncertainty.py): covariance s^2 (J^T J)^-1 at the solution, s^2 the residual
variance per degree of freedom.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np
from scipy.optimize import least_squares

from ..errors import InvalidInput
from ..params import ParameterError, Params
from .. import model
from .experiment import Experiment, InputShift
from .gather import Gatherer
from .names import DELAY, OFFSET, PARAMETER, Unknown


class NotConverged(InvalidInput):
    """The fit ended without an answer (no start runs, or least_squares did not meet its
    tolerances): one line, exit 2."""

STEP = 1e-4                  # theta step of the finite differences (relative to the base value)
PENALTY = 1e3                # a rejected car's residual: this times that of predicting zero
NOISE_FLOOR = 1e-12          # the least sigma_s, relative to the signal's RMS (noise-free data)
# the intervals assume white residuals: above this lag-1 autocorrelation (white noise of a
# 1000-sample record gives |rho_1| ~ 0.03) the residual is a systematic misfit, not noise
WHITENESS_LIMIT = 0.5
# ... where the residual matters: its RMS at least this fraction of sigma_s (an exact fit of
# noise-free data leaves round-off, which need not be white and bounds nothing)
WHITENESS_LEVEL = 0.1
PASSES = 4                   # fits at most (the first with restarts)
SIGMA_SETTLED = 0.05         # relative change of every sigma_s that ends the passes
START_FACTORS = (0.7, 1.4)   # the restarts: each car parameter times these (clipped to bounds)
MAX_NFEV = 60                # residual evaluations per fit
SAME_BASIN = 1e-3            # theta distance at which a restart joins a converged start
TOLERANCE = 1e-10            # ftol, xtol and gtol of least_squares


class Fit:
    """The least-squares problem of `unknowns` over `experiments` on the base car `base`."""

    def __init__(self, experiments: Sequence[Experiment], unknowns: Sequence[Unknown],
                 base: Params, sigma: dict[str, float]):
        self.experiments = list(experiments)
        self.unknowns = list(unknowns)
        self.base = base
        self.sigma = dict(sigma)
        self.scale = np.array([u.scale for u in self.unknowns])
        self.lower = np.array([u.low for u in self.unknowns]) / self.scale
        self.upper = np.array([u.high for u in self.unknowns]) / self.scale
        self.theta0 = np.array([u.initial for u in self.unknowns]) / self.scale
        self.simulated = [i for i, u in enumerate(self.unknowns) if u.on_inputs]
        self.shifted = [i for i, u in enumerate(self.unknowns) if not u.on_inputs]
        self._packs: dict[bytes, Optional[np.ndarray]] = {}
        self.sims0: Optional[list] = None
        self._lock = threading.Lock()

    # --- the values of a point ---
    def values(self, theta: np.ndarray) -> np.ndarray:
        return np.asarray(theta, float) * self.scale

    def car(self, theta: np.ndarray) -> Optional[Params]:
        """The car of theta (the base with the fitted parameters), None if params refuses it."""
        changes = {u.name: float(v) for u, v in zip(self.unknowns, self.values(theta))
                   if u.kind == PARAMETER}
        try:
            return self.base.replace(**changes) if changes else self.base
        except ParameterError:
            return None

    def pack(self, theta: np.ndarray) -> Optional[np.ndarray]:
        key = np.asarray(theta, float)[[i for i, u in enumerate(self.unknowns)
                                        if u.kind == PARAMETER]].tobytes()
        with self._lock:
            if key not in self._packs:
                if len(self._packs) > 4096:
                    self._packs.clear()
                car = self.car(theta)
                self._packs[key] = None if car is None else model.pack(car)
            return self._packs[key]

    def nuisance(self, theta: np.ndarray, kind: str, signal: str) -> float:
        for u, v in zip(self.unknowns, self.values(theta)):
            if u.kind == kind and u.signal == signal:
                return float(v)
        return 0.0

    def shift(self, theta: np.ndarray, e: Experiment) -> InputShift:
        return InputShift(self.nuisance(theta, OFFSET, e.input_signal),
                          self.nuisance(theta, DELAY, e.input_signal),
                          self.nuisance(theta, OFFSET, 'speed'),
                          self.nuisance(theta, DELAY, 'speed'))

    # --- residuals ---
    def residual(self, theta: np.ndarray, sims: list) -> Optional[np.ndarray]:
        """The weighted residual of theta from its simulations (one per record), None if one
        of them was rejected."""
        parts = []
        for e, sim in zip(self.experiments, sims):
            if sim.outputs is None:
                return None
            for s in e.outputs:
                y = e.predict(sim.outputs, s, self.nuisance(theta, OFFSET, s),
                              self.nuisance(theta, DELAY, s))
                parts.append((y - e.measured[s]) / self.sigma[s])
        return np.concatenate(parts)

    def penalty(self) -> np.ndarray:
        """The residual of a rejected car: PENALTY times that of predicting zero, plus PENALTY
        per sample (large and finite whatever the data)."""
        return np.concatenate([PENALTY * (np.abs(e.measured[s]) / self.sigma[s] + 1.0)
                               for e in self.experiments for s in e.outputs])

    def points(self, theta: np.ndarray) -> list[tuple[int, int, np.ndarray]]:
        """The points a residual with its Jacobian needs: (unknown or -1, side, theta)."""
        out = [(-1, 0, np.array(theta, float))]
        for i in self.simulated:
            for side in (1, -1):
                p = np.array(theta, float)
                p[i] += side * STEP
                if self.lower[i] <= p[i] <= self.upper[i]:
                    out.append((i, side, p))
        return out

    def jobs(self, points) -> tuple[list, list]:
        """The batch jobs of the points: per record and input table one job, and where each
        point's cars went ((job, car) per record)."""
        jobs: list[tuple[int, object, list]] = []
        where: list[list[tuple[int, int]]] = []
        index: dict[tuple, int] = {}
        for _, _, p in points:
            P = self.pack(p)
            at = []
            for e_i, e in enumerate(self.experiments):
                key = (e_i, self.shift(p, e))
                if key not in index:
                    index[key] = len(jobs)
                    jobs.append((e_i, key[1], []))
                job = jobs[index[key]]
                job[2].append(P)
                at.append((index[key], len(job[2]) - 1))
            where.append(at)
        return jobs, where

    def evaluate(self, theta: np.ndarray, run: Callable) -> tuple:
        """(residual, Jacobian, simulations of theta per record, why rejected or '') at
        theta; `run(jobs)` simulates. A rejected theta gives the penalty, a zero Jacobian."""
        points = self.points(theta)
        jobs, where = self.jobs(points)
        results = run(jobs)
        sims = [[results[j][c] for j, c in at] for at in where]
        if np.array_equal(theta, self.theta0):
            self.sims0 = sims[0]            # the base car's runs, for the report
        r0 = self.residual(theta, sims[0])
        if r0 is None:
            why = next(f'{e.source}: {s.rejected}' for e, s in zip(self.experiments, sims[0])
                       if s.outputs is None)
            pen = self.penalty()
            return pen, np.zeros((len(pen), len(theta))), sims[0], why
        J = np.zeros((len(r0), len(theta)))
        sides: dict[int, dict[int, np.ndarray]] = {}
        for (i, side, p), sim in zip(points[1:], sims[1:]):
            r = self.residual(p, sim)
            if r is not None:
                sides.setdefault(i, {})[side] = r
        for i in self.simulated:
            J[:, i] = _difference(r0, sides.get(i, {}))
        for i in self.shifted:
            got = {}
            for side in (1, -1):
                p = np.array(theta, float)
                p[i] += side * STEP
                if self.lower[i] <= p[i] <= self.upper[i]:
                    got[side] = self.residual(p, sims[0])
            J[:, i] = _difference(r0, got)
        return r0, J, sims[0], ''


def _difference(r0: np.ndarray, sides: dict) -> np.ndarray:
    """A Jacobian column from the residuals at +-STEP (central, else one-sided, else 0)."""
    if 1 in sides and -1 in sides:
        return (sides[1] - sides[-1]) / (2.0 * STEP)
    if 1 in sides:
        return (sides[1] - r0) / STEP
    if -1 in sides:
        return (r0 - sides[-1]) / STEP
    return np.zeros_like(r0)


@dataclass
class Solution:
    theta: np.ndarray
    cost: float
    residual: Optional[np.ndarray]     # None (and jacobian, sims) where the start car is rejected
    jacobian: Optional[np.ndarray]
    sims: Optional[list]
    status: int
    message: str
    nfev: int
    start: int
    active: np.ndarray
    starts: list = field(default_factory=list)     # (start theta, end theta, cost) per start


class _SameMinimum(Exception):
    """A restart reached the neighbourhood of a minimum another start has converged to."""


def solve(fit: Fit, starts: Sequence[np.ndarray], progress=None) -> Solution:
    """least_squares from every start, side by side (one thread each, their simulations
    gathered); the solution of lowest cost. A restart that comes within SAME_BASIN (in theta)
    of a start that has converged is stopped there: it is heading for the same minimum."""
    gatherer = Gatherer(fit.experiments, len(starts), progress)
    solutions: list = [None] * len(starts)
    converged: list[np.ndarray] = []

    def one(k: int, theta0: np.ndarray) -> None:
        cache: dict[bytes, tuple] = {}

        def fun(theta):
            key = np.asarray(theta, float).tobytes()
            if key not in cache:
                if len(cache) > 4:
                    cache.clear()
                cache[key] = fit.evaluate(theta, gatherer.run)
            r = cache[key][0]
            for c in list(converged):
                if np.max(np.abs(np.asarray(theta) - c)) < SAME_BASIN and not cache[key][3]:
                    raise _SameMinimum(theta, key)
            return r

        def jac(theta):
            fun(theta)
            return cache[np.asarray(theta, float).tobytes()][1]

        try:
            fun(theta0)
            why = cache[np.asarray(theta0, float).tobytes()][3]
            if why:
                solutions[k] = Solution(theta0, np.inf, None, None, None, -1,
                                        f'the start car is rejected ({why})', 0, k,
                                        np.zeros(len(theta0)))
                return
            res = least_squares(fun, theta0, jac=jac, bounds=(fit.lower, fit.upper),
                                method='trf', x_scale=1.0, ftol=TOLERANCE, xtol=TOLERANCE,
                                gtol=TOLERANCE, max_nfev=MAX_NFEV)
            if res.status > 0:
                converged.append(np.array(res.x))
            key = np.asarray(res.x, float).tobytes()
            if key not in cache:
                cache[key] = fit.evaluate(res.x, gatherer.run)
            r, J, sims, _ = cache[key]
            solutions[k] = Solution(res.x, float(0.5 * r @ r), r, J, sims, int(res.status),
                                    str(res.message), int(res.nfev), k, res.active_mask)
        except _SameMinimum as stop:
            theta, key = stop.args
            r, J, sims, _ = cache[key]
            solutions[k] = Solution(np.array(theta), float(0.5 * r @ r), r, J, sims, 1,
                                    'reached the minimum of another start', 0, k,
                                    np.zeros(len(theta)))
        except BaseException as exc:     # re-raised below, in the caller's thread
            solutions[k] = exc
        finally:
            gatherer.leave()

    threads = [threading.Thread(target=one, args=(k, s), daemon=True)
               for k, s in enumerate(starts)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for s in solutions:
        if isinstance(s, BaseException):
            raise s
    best = min(solutions, key=lambda s: s.cost)
    if not np.isfinite(best.cost):
        raise NotConverged('no start gives a car that runs the records: ' + best.message)
    best.starts = [(np.array(s0), s.theta, s.cost) for s0, s in zip(starts, solutions)]
    return best


def start_points(fit: Fit) -> list[np.ndarray]:
    """The base values, then every car parameter times each START_FACTORS (inside bounds)."""
    out = [fit.theta0.copy()]
    cars = [i for i, u in enumerate(fit.unknowns) if u.kind == PARAMETER]
    if not cars:
        return out
    for f in START_FACTORS:
        p = fit.theta0.copy()
        p[cars] = p[cars] * f
        span = fit.upper - fit.lower
        margin = np.where(np.isfinite(span), 1e-6 * span, 0.0)
        p = np.clip(p, fit.lower + margin, fit.upper - margin)
        out.append(p)
    return out


def signal_rms(experiments: Sequence[Experiment], signal: str) -> float:
    values = np.concatenate([e.measured[signal] for e in experiments if signal in e.measured])
    return float(np.sqrt(np.mean(values ** 2)))


def difference_noise(experiments: Sequence[Experiment], signal: str) -> float:
    """A first estimate of a signal's white noise from its second differences, std(diff2 y) /
    sqrt(6) (white noise n has var(n[i+1] - 2 n[i] + n[i-1]) = 6 sigma^2): the noise of a
    smooth signal sampled fast (at 100 Hz a car's response bends little from one sample to the
    next), an upper bound otherwise."""
    d = np.concatenate([np.diff(e.measured[signal], 2) for e in experiments])
    return float(np.std(d) / np.sqrt(6.0)) if len(d) else 0.0


def _residual_parts(fit: Fit, solution: Solution) -> dict[str, list[np.ndarray]]:
    """Each signal's weighted residual at the solution (in units of its sigma_s), a part per
    record, cut out of the residual vector in its order (record by record, signal by signal)."""
    parts: dict[str, list] = {}
    residual = solution.residual
    assert residual is not None, 'run_fit returns a start that ran (a finite cost)'
    i = 0
    for e in fit.experiments:
        for s in e.outputs:
            n = len(e.t)
            parts.setdefault(s, []).append(residual[i:i + n])
            i += n
    return parts


def residual_rms(fit: Fit, solution: Solution) -> dict[str, float]:
    """The RMS of each signal's residual (SI units) over every record at the solution."""
    return {s: float(np.sqrt(np.mean((np.concatenate(v) * fit.sigma[s]) ** 2)))
            for s, v in _residual_parts(fit, solution).items()}


def lag1_autocorrelation(parts: Sequence[np.ndarray]) -> float:
    """The lag-1 autocorrelation of residual records taken together: sum over the records of
    (r_k - mean)(r_k+1 - mean) over the sum of (r_k - mean)^2 (0 for white noise, cos(w dt) for a
    sampled sinusoid, 0 where there is no variance)."""
    num = den = 0.0
    for r in parts:
        d = np.asarray(r, dtype=float) - float(np.mean(r))
        num += float(np.dot(d[:-1], d[1:]))
        den += float(np.dot(d, d))
    return num / den if den > 0.0 else 0.0


def residual_whiteness(fit: Fit, solution: Solution) -> list[str]:
    """A warning for each fitted signal whose residual at the solution is no white noise (a
    misfit of the model or of the replayed input): its intervals are then too narrow."""
    out = []
    for s, v in _residual_parts(fit, solution).items():
        level = float(np.sqrt(np.mean(np.concatenate(v) ** 2)))
        rho = lag1_autocorrelation(v)
        if level >= WHITENESS_LEVEL and rho > WHITENESS_LIMIT:
            out.append(f'{s}: the residual is not white noise (lag-1 autocorrelation {rho:.2f}): '
                       'the model or the replayed input misfits systematically, so the 95 % '
                       'intervals are too narrow (docs/identification.md)')
    return out


def run_fit(experiments: Sequence[Experiment], unknowns: Sequence[Unknown], base: Params,
            noise: dict[str, float], progress=None) -> tuple[Fit, Solution, list[str]]:
    """The passes (module docstring): returns the final problem, its solution and notes."""
    signals = sorted({s for e in experiments for s in e.outputs})
    scales = {s: signal_rms(experiments, s) or 1.0 for s in signals}
    sigma = {s: noise.get(s, max(difference_noise(experiments, s), NOISE_FLOOR * scales[s]))
             for s in signals}
    fit = Fit(experiments, unknowns, base, sigma)
    rounds = [0]                     # batch rounds over all passes, for the progress bar

    def counted(k: int) -> None:
        rounds[0] += 1
        if progress is not None:
            progress(rounds[0])

    solution = solve(fit, start_points(fit), counted)
    notes = []
    for _ in range(PASSES - 1):
        if all(s in noise for s in signals):
            break
        rms = residual_rms(fit, solution)
        new = {s: noise.get(s, max(rms[s], NOISE_FLOOR * scales[s])) for s in signals}
        if all(abs(new[s] - fit.sigma[s]) <= SIGMA_SETTLED * fit.sigma[s] for s in signals):
            break
        starts, sims0 = solution.starts, fit.sims0
        fit = Fit(experiments, unknowns, base, new)
        fit.sims0 = sims0
        solution = solve(fit, [solution.theta], counted)
        solution.starts = starts
    if solution.status <= 0:
        notes.append(f'least_squares: {solution.message}')
    return fit, solution, notes
