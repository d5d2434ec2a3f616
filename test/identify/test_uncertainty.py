"""uncertainty.analyse against the closed form of linear least squares (no simulation).

For residuals r = (X theta - y)/sigma the covariance is s^2 (X^T X)^-1 (here inverted by
numpy.linalg.inv, not by the SVD analyse uses), s^2 = |r|^2 / (m - n).
"""
import math

import numpy as np
import pytest
from scipy import stats

from vehicle_sim.identify.names import PARAMETER, Unknown
from vehicle_sim.identify.uncertainty import analyse


def unknown(name, low=-math.inf, high=math.inf):
    return Unknown(name, PARAMETER, '', 1.0, low, high, 1.0)


def test_linear_regression_std_interval_and_correlation():
    rng = np.random.default_rng(4)
    x = np.linspace(0.0, 10.0, 200)
    X = np.column_stack([x, np.ones_like(x)])
    y = 2.0 * x + 1.0 + 0.3 * rng.standard_normal(len(x))
    theta, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = X @ theta - y
    s2 = r @ r / (len(x) - 2)
    cov = s2 * np.linalg.inv(X.T @ X)
    got = analyse([unknown('a'), unknown('b')], theta, r, X, np.zeros(2))
    assert got.std == pytest.approx(np.sqrt(np.diag(cov)), rel=1e-9)
    t = stats.t.ppf(0.975, len(x) - 2)
    assert got.ci95[0] == pytest.approx([theta[0] - t * got.std[0], theta[0] + t * got.std[0]])
    assert got.correlation[0][1] == pytest.approx(cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1]))
    assert got.identified == [True, True] and got.warnings == []


def test_a_combination_only_names_its_members_and_reports_none_of_them():
    """y depends on a + b only (two equal columns): neither is identified, both named."""
    x = np.linspace(1.0, 2.0, 50)
    J = np.column_stack([x, x, x ** 2])
    r = np.full(50, 1e-3)
    got = analyse([unknown('a'), unknown('b'), unknown('c')], np.ones(3), r, J, np.zeros(3))
    assert got.identified == [False, False, True]
    assert got.std[:2] == [None, None] and got.std[2] is not None
    assert any('a' in w and 'b' in w and 'combination' in w for w in got.warnings)


def test_an_unknown_on_its_bound_or_without_effect_is_not_identified():
    x = np.linspace(1.0, 2.0, 50)
    J = np.column_stack([x, np.zeros(50), x ** 2])
    got = analyse([unknown('a', low=1.0), unknown('b'), unknown('c')], np.ones(3),
                  np.full(50, 1e-3), J, np.array([-1, 0, 0]))
    assert got.identified == [False, False, True]
    assert any('a = 1 sits on its bound 1' in w for w in got.warnings)
    assert any(w.startswith('b: the fitted signals do not depend on it') for w in got.warnings)
