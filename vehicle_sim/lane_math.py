"""Elementary functions for the lane kernels (model/, tyres.py), written so that LLVM
vectorises the loops over vehicles that call them (libm's calls do not vectorise): branch-free,
no exceptions, plain IEEE arithmetic, so a batch still equals its single runs bit for bit.
"""
import math
from typing import Literal, TypedDict

import numba


class JitOptions(TypedDict, total=False):
    """The keyword options of numba.njit the kernels use, typed so that mypy checks them
    against njit's signature (and so knows what the decorated kernels are)."""
    forceinline: bool
    inline: Literal['never', 'always']
    error_model: Literal['python', 'numpy']
    cache: bool


# code for one lane: inlined by LLVM; numpy's error model (no ZeroDivisionError checks)
LANE_JIT = JitOptions(forceinline=True, error_model='numpy')
_LANE = LANE_JIT


# cos and sin for the course angle, in code that vectorises (libm's does not): Cody-Waite
# reduction by pi/2 in three 33-bit parts, the minimax kernels of fdlibm (Sun, 1993) on
# [-pi/4, pi/4]; within 2 ulp of libm for |angle| < 1e5 rad (test_model_math.py)
_TWO_OVER_PI = 0.636619772367581343076
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_SIN = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
        2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_COS = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
        -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)


@numba.njit(**_LANE)
def cos_sin(a):
    """(cos a, sin a)."""
    k = math.floor(a * _TWO_OVER_PI + 0.5)
    k = min(max(k, -1e15), 1e15)                 # keeps int(k) defined for any input
    r = ((a - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    S1, S2, S3, S4, S5, S6 = _SIN
    C1, C2, C3, C4, C5, C6 = _COS
    s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))))
    quadrant = int(k) & 3
    cos_a = s if quadrant & 1 else c
    sin_a = c if quadrant & 1 else s
    cos_a = -cos_a if (quadrant + 1) & 2 else cos_a
    sin_a = -sin_a if quadrant & 2 else sin_a
    return cos_a, sin_a


# atan: fdlibm's s_atan.c (Sun, 1993) with its four reductions as selects instead of branches;
# within 1 ulp of libm (test_model_math.py)
_ATAN_HI = (0.0, 4.63647609000806093515e-01, 7.85398163397448278999e-01,
            9.82793723247329054082e-01, 1.57079632679489655800e+00)
_ATAN_LO = (0.0, 2.26987774529616870924e-17, 3.06161699786838301793e-17,
            1.39033110312309984516e-17, 6.12323399573676603587e-17)
_AT = (3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01,
       -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02,
       6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02,
       -3.65315727442169155270e-02, 1.62858201153657823623e-02)


@numba.njit(**_LANE)
def atan(x):
    """atan x (rad), for any finite x; +-pi/2 for +-inf."""
    a = abs(x)
    # reduction: a -> (p a - q) / (r + s a), atan a = hi + atan(reduced), by range:
    # [0, 7/16): a; [7/16, 11/16): (2a - 1)/(2 + a); [11/16, 19/16): (a - 1)/(a + 1);
    # [19/16, 39/16): (a - 1.5)/(1 + 1.5a); beyond: -1/a; one select per constant (vectorises)
    c1, c2, c3, c4 = a >= 0.4375, a >= 0.6875, a >= 1.1875, a >= 2.4375
    p = 0.0 if c4 else (1.0 if c2 else (2.0 if c1 else 1.0))
    q = 1.0 if c4 else (1.5 if c3 else (1.0 if c1 else 0.0))
    r = 0.0 if c4 else (1.0 if c2 else (2.0 if c1 else 1.0))
    s = 1.0 if c4 else (1.5 if c3 else (1.0 if c1 else 0.0))
    hi = _ATAN_HI[4] if c4 else (_ATAN_HI[3] if c3 else (
        _ATAN_HI[2] if c2 else (_ATAN_HI[1] if c1 else 0.0)))
    lo = _ATAN_LO[4] if c4 else (_ATAN_LO[3] if c3 else (
        _ATAN_LO[2] if c2 else (_ATAN_LO[1] if c1 else 0.0)))
    finite = a < 1e300
    z = (p * a - q) / (r + s * a)
    z = z if finite else 0.0
    z2 = z * z
    w = z2 * z2
    A0, A1, A2, A3, A4, A5, A6, A7, A8, A9, A10 = _AT
    s1 = z2 * (A0 + w * (A2 + w * (A4 + w * (A6 + w * (A8 + w * A10)))))
    s2 = w * (A1 + w * (A3 + w * (A5 + w * (A7 + w * A9))))
    y = hi - ((z * (s1 + s2) - lo) - z)
    return -y if x < 0.0 else y
