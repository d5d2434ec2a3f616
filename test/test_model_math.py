"""The model's own cos/sin (lane_math.cos_sin, written so that the batch's loop over vehicles
vectorises) against libm: within 2 ulp wherever a course angle can be
(and within 1e-24 absolute next to the zeros, where the reduction by pi/2 limits the relative
accuracy; a position rate v cos is then off by 1e-24 v)."""
import math

import numpy as np
import pytest

from vehicle_sim.lane_math import cos_sin


@pytest.mark.parametrize('scale', [1e-3, 1.0, 10.0, 1e3, 1e5])
def test_cos_sin_within_two_ulp_of_libm(scale):
    rng = np.random.default_rng(int(scale * 1000) % 2**32)
    angles = np.concatenate([rng.uniform(-scale, scale, 4000),
                             # quadrant edges, where the reduction switches kernels
                             np.arange(-8, 9) * (math.pi / 4) * max(1.0, scale / 10.0)])
    for a in angles:
        c, s = cos_sin(float(a))
        assert abs(c - math.cos(a)) <= max(2 * math.ulp(math.cos(a)), 1e-24), a
        assert abs(s - math.sin(a)) <= max(2 * math.ulp(math.sin(a)), 1e-24), a


def test_cos_sin_exact_cases_and_symmetry():
    assert cos_sin(0.0) == (1.0, 0.0)
    for a in (1e-9, 0.3, 2.0, 100.0):
        c, s = cos_sin(a)
        cm, sm = cos_sin(-a)
        assert (cm, sm) == (c, -s)                     # exactly even and odd (mirror symmetry)
        assert abs(c * c + s * s - 1.0) < 4e-16


def test_cos_sin_never_raises():
    for a in (1e300, -1e300, math.inf, math.nan):
        c, s = cos_sin(a)                           # garbage in, no exception, no crash
        assert isinstance(c, float) and isinstance(s, float)
