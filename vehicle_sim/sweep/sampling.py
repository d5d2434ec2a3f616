"""The car table of a study: grids, lists, explicit cars, random and Latin-hypercube samples,
derived parameters.

Order of the cars (the table's `car` index): explicit `cars:` outermost, then the grid axes in
`vary:` order (the last one fastest), then the random samples innermost.  The `samples` random
draws are the same at every grid point and explicit car (common random numbers: differences
between grid points are not blurred by different draws).

Random values come from one `numpy.random.default_rng(seed)`: a uniform u in [0, 1) per sample
and distribution, mapped through the distribution's inverse CDF (`statistics.NormalDist`, which
is exact to ~1e-16 in the tails).  With `sampling: latin_hypercube` each distribution's u is
stratified instead: u = (permutation(N) + U(0, 1)) / N, so each of the N equal-probability strata
of every distribution holds exactly one sample, and the permutations pair them at random.

Derived parameters are expressions over parameter names (the car's own values: varied, earlier
derived, or the base), evaluated in order on whole columns (expressions.py: a small AST
whitelist, no eval).
"""
from __future__ import annotations

import itertools
from statistics import NormalDist

import numpy as np

from .. import params as params_mod
from .expressions import compile_expression
from .spec import Distribution, Grid, Study

# ----------------------------------------------------------------------------------------------
# distributions
# ----------------------------------------------------------------------------------------------

_STD_NORMAL = NormalDist()


def _norm_ppf(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, np.nextafter(0.0, 1.0), np.nextafter(1.0, 0.0))   # (0, 1) for inv_cdf
    return np.array([_STD_NORMAL.inv_cdf(float(x)) for x in u])


def inverse_cdf(dist: Distribution, u: np.ndarray) -> np.ndarray:
    """The distribution's quantiles at probabilities u (array in [0, 1))."""
    a = dist.args
    if dist.kind == 'uniform':
        return a['low'] + (a['high'] - a['low']) * u
    if dist.kind == 'normal':
        return a['mean'] + a['std'] * _norm_ppf(u)
    if dist.kind == 'truncated_normal':
        lo = _STD_NORMAL.cdf((a['low'] - a['mean']) / a['std'])
        hi = _STD_NORMAL.cdf((a['high'] - a['mean']) / a['std'])
        x = a['mean'] + a['std'] * _norm_ppf(lo + (hi - lo) * u)
        return np.clip(x, a['low'], a['high'])
    raise AssertionError(dist.kind)


def probabilities(n: int, d: int, seed: int | None, latin_hypercube: bool) -> np.ndarray:
    """(n, d) uniforms in [0, 1): independent, or Latin-hypercube stratified per column."""
    rng = np.random.default_rng(seed)
    if not latin_hypercube:
        return rng.random((n, d))
    u = np.empty((n, d))
    for k in range(d):
        u[:, k] = (rng.permutation(n) + rng.random(n)) / n
    return u


# ----------------------------------------------------------------------------------------------
# the car table
# ----------------------------------------------------------------------------------------------

def design(study: Study) -> tuple[dict[str, np.ndarray], list[str]]:
    """(columns, names): every varied and derived parameter's value per car (float arrays, or
    object arrays of strings for choices), and each car's name ('' unless explicit cars)."""
    cars = list(study.cars) or [{'name': ''}]
    grids: list[Grid] = list(study.grids)
    dists: list[Distribution] = list(study.distributions)
    n_samples = study.samples if dists else 1
    samples: dict[str, np.ndarray] = {}    # per distribution (none without them)
    if dists:
        u = probabilities(n_samples, len(dists), study.seed, study.sampling == 'latin_hypercube')
        samples = {d.name: inverse_cdf(d, u[:, k]) for k, d in enumerate(dists)}
    combos = list(itertools.product(range(len(cars)), *(range(len(g.values)) for g in grids)))
    n = len(combos) * n_samples
    columns: dict[str, np.ndarray] = {}
    idx = np.array(combos, dtype=np.int64).reshape(len(combos), 1 + len(grids))
    car_of = np.repeat(idx[:, 0], n_samples)
    not_from_cars = {e.name for e in study.entries} | {name for name, _ in study.derived}
    for name in study.varied:
        if name in not_from_cars:
            continue
        values = [car.get(name, study.base[name]) for car in cars]
        columns[name] = _column(name, [values[c] for c in car_of])
    for k, g in enumerate(grids):
        columns[g.name] = _column(g.name, [g.values[i] for i in np.repeat(idx[:, 1 + k],
                                                                         n_samples)])
    for d in dists:
        columns[d.name] = np.tile(samples[d.name], len(combos))
    env = _Columns(columns, study.base, n)
    derived_names = [name for name, _ in study.derived]
    for i, (name, expr) in enumerate(study.derived):
        fn = compile_expression(f"{study.path or 'study'}: derived '{name}'", expr,
                                study.base.keys(), derived_names[i + 1:])
        value = np.asarray(fn(env), dtype=float)
        columns[name] = np.broadcast_to(value, (n,)).copy()
    ordered = {name: columns[name] for name in study.varied}
    names = [cars[c]['name'] for c in car_of]
    return ordered, names


def _column(name: str, values: list) -> np.ndarray:
    if params_mod.SPECS[name].kind is str:
        return np.array(values, dtype=object)
    return np.array(values, dtype=float)


class _Columns(dict):
    """name -> column for expressions: a varied/derived column, else the base value."""

    def __init__(self, columns, base, n):
        super().__init__()
        self.columns, self.base, self.n = columns, base, n

    def __getitem__(self, name):
        if name in self.columns:
            return self.columns[name]
        return float(self.base[name])
