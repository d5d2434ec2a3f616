"""The whiteness check behind the "intervals too narrow" warning: the lag-1 autocorrelation
against its closed forms (white noise ~0 within a few 1/sqrt(N); a sampled sinusoid cos(w dt))."""
import math

import numpy as np
import pytest

from vehicle_sim.identify.fit import WHITENESS_LIMIT, lag1_autocorrelation


def test_white_noise_is_uncorrelated():
    rng = np.random.default_rng(7)
    n = 4000
    rho = lag1_autocorrelation([rng.normal(0.0, 0.3, n), rng.normal(0.0, 0.3, n)])
    # the estimate's standard deviation is 1/sqrt(2n) for white noise: 5 of them
    assert abs(rho) < 5 / math.sqrt(2 * n)
    assert rho < WHITENESS_LIMIT


@pytest.mark.parametrize('freq, dt', [(0.5, 0.01), (2.0, 0.01), (10.0, 0.01)])
def test_a_sampled_sinusoid_has_cos_w_dt(freq, dt):
    t = np.arange(0.0, 40.0, dt)                        # whole periods of each frequency
    rho = lag1_autocorrelation([np.sin(2 * math.pi * freq * t)])
    # sum sin(a k) sin(a (k+1)) / sum sin^2(a k) = cos(a) up to end terms O(1/N)
    assert rho == pytest.approx(math.cos(2 * math.pi * freq * dt), abs=2.0 / len(t))


def test_no_variance_is_no_correlation():
    assert lag1_autocorrelation([np.full(50, 3.0)]) == 0.0
