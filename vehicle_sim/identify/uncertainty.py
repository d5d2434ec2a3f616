"""Standard errors, 95 % intervals, correlations and identifiability of a least-squares solution
(no ROS).

Covariance of the unknowns: C = s^2 (J^T J)^-1, J the Jacobian of the weighted residuals at the
solution and s^2 = |r|^2 / (m - n) the residual variance per degree of freedom (m residuals,
n unknowns; about 1 when the weights are the signals' noise). Computed from the SVD of J with
unit columns, so that a direction the data do not determine shows as a singular value below
NULL_RATIO of the largest instead of an inverse of rounding errors. 95 % intervals: value +-
t(0.975, m - n) std, the Student t of m - n degrees of freedom (1.96 for long records).

Not identified (reported with a warning, its std and interval null): an unknown the residuals
do not depend on, one in a direction of the null space (the data fix only a combination of
several: named together), one correlated with another by |rho| >= UNSEPARATED (both named), and
one on a bound of its range (the interval of a constrained estimate is not the Jacobian's). A
pair correlated by |rho| >= CORRELATED is warned of but stays identified.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from .names import PARAMETER, Unknown

NULL_RATIO = 1e-7            # singular value / largest below which a direction is not determined
NULL_MEMBER = 0.1            # share of a null direction that names an unknown in it
UNSEPARATED = 0.99           # |rho| from which two unknowns are not told apart
CORRELATED = 0.95            # |rho| from which a pair is warned of
ON_BOUND = 1e-6              # distance to a bound (in units of the unknown's scale)


@dataclass
class Uncertainty:
    std: list                # SI, None where not identified
    ci95: list               # [lo, hi] or None
    correlation: list        # n x n, None entries where undefined
    identified: list         # bool per unknown
    warnings: list           # one line each


def analyse(unknowns: list[Unknown], values: np.ndarray, residual: np.ndarray,
            jacobian: np.ndarray, active: np.ndarray) -> Uncertainty:
    n, m = len(unknowns), len(residual)
    scale = np.array([u.scale for u in unknowns])
    names = [u.name for u in unknowns]
    dof = max(m - n, 1)
    s2 = float(residual @ residual) / dof
    norms = np.linalg.norm(jacobian, axis=0)
    warnings: list[str] = []
    identified = [True] * n
    flat = [i for i in range(n) if norms[i] == 0.0]
    for i in flat:
        identified[i] = False
        warnings.append(f'{names[i]}: the fitted signals do not depend on it; not identified')
    live = [i for i in range(n) if norms[i] > 0.0]
    cov = np.full((n, n), np.nan)
    if live:
        Jn = jacobian[:, live] / norms[live]
        _, sv, vt = np.linalg.svd(Jn, full_matrices=False)
        keep = sv > NULL_RATIO * sv[0]
        for k in np.nonzero(~keep)[0]:
            members = [live[i] for i in np.nonzero(np.abs(vt[k]) > NULL_MEMBER)[0]]
            for i in members:
                identified[i] = False
            warnings.append('the data determine only a combination of '
                            + _listed([names[i] for i in members])
                            + ', not each of them: not identified')
        inv = (vt[keep].T / sv[keep] ** 2) @ vt[keep]
        c = s2 * inv / np.outer(norms[live], norms[live])
        cov[np.ix_(live, live)] = c * np.outer(scale[live], scale[live])
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid='ignore', divide='ignore'):
        rho = cov / np.outer(std, std)
    pairs = []
    for i in range(n):
        for j in range(i + 1, n):
            r = rho[i, j]
            if math.isfinite(r) and abs(r) >= CORRELATED and identified[i] and identified[j]:
                pairs.append((i, j, r))
    for i, j, r in pairs:
        if abs(r) >= UNSEPARATED:
            identified[i] = identified[j] = False
            warnings.append(f'{names[i]} and {names[j]} are correlated (rho = {r:+.4f}): the '
                            'data cannot separate them; neither is identified')
        else:
            warnings.append(f'{names[i]} and {names[j]} are correlated (rho = {r:+.4f}): '
                            'their intervals hold only jointly')
    for i, u in enumerate(unknowns):
        near = min(abs(values[i] - u.low), abs(u.high - values[i])) <= ON_BOUND * u.scale
        if (active[i] != 0 or near) and (math.isfinite(u.low) or math.isfinite(u.high)):
            identified[i] = False
            bound = u.low if abs(values[i] - u.low) <= abs(u.high - values[i]) else u.high
            warnings.append(f'{u.name} = {values[i]:.6g} sits on its bound {bound:g}: the data '
                            'push it out of its range; not identified')
    t = float(stats.t.ppf(0.975, dof))
    out_std: list[float | None] = []        # None where the parameter is not determined
    out_ci: list[list[float] | None] = []
    for i in range(n):
        if identified[i] and math.isfinite(std[i]):
            out_std.append(float(std[i]))
            out_ci.append([float(values[i] - t * std[i]), float(values[i] + t * std[i])])
        else:
            out_std.append(None)
            out_ci.append(None)
    corr = [[None if not math.isfinite(rho[i, j]) else float(rho[i, j]) for j in range(n)]
            for i in range(n)]
    for i in range(n):
        if math.isfinite(std[i]) and std[i] > 0.0:
            corr[i][i] = 1.0
    weak = [i for i in range(n) if identified[i] and unknowns[i].kind == PARAMETER
            and out_std[i] is not None and out_std[i] > 0.5 * abs(values[i])]
    for i in weak:
        warnings.append(f'{names[i]}: std {out_std[i]:.3g} is more than half its value; the data '
                        'hardly determine it')
    return Uncertainty(out_std, out_ci, corr, identified, warnings)


def _listed(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ', '.join(names[:-1]) + ' and ' + names[-1]
