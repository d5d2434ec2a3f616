"""Nonlinear tyres: Magic Formula 5.2 (PAC2002) pure lateral slip and pneumatic trail per tyre,
two tyres per axle with lateral load transfer, and CommonRoad's load-linear tyre.

Equations: Pacejka, "Tyre and Vehicle Dynamics" (MF 5.2 / PAC2002, pure side slip, camber 0),
as implemented by MSC ADAMS PAC2002 and Chrono's ChPac02Tire::CalcFxyMz; cleaned up in
shared/reference/TYRES.md Sect. 1.2 (equation names below are the book's 4.E*). Simplifications,
all documented in docs/tyres.md: camber gamma = 0; the asymmetric shift terms (PHY*, PVY*, PEY3,
QHZ*) are dropped, so an axle's characteristic is odd in the slip angle (on a car the left and
right tyres cancel them, Chrono mirrors them); the residual torque Mzr (QDZ6/7, QBZ9) is dropped
(a few N m). Coefficients are taken in magnitude where the .tir sign convention differs (TNO
PKY1 < 0, Pacejka's Table A3.1 PDY1 < 0 with ISO signs), so both kinds of file give the same
curve.

Signs: the model's, i.e. ISO 8855 with the slip angle of 5.8/5.9 (alpha = steer angle minus the
direction of the axle's velocity): a positive slip angle gives a positive (leftward) force, and
the pneumatic trail t >= 0 at small slip puts the aligning torque t*Fy about the steering axis
in the sense of MS = FYF r (5.21).

Road friction mu enters as MF's LMUY: it scales the peak force D and divides the trail's slope
factor Bt (so the trail collapses at a smaller slip angle on a low-mu road), and leaves the
cornering stiffness alone (MF 6.1 has no LMUY in Kya either).

Every function here is a numba lane function (inlined into the model's kernels) and callable
from Python with scalars; the coefficient vector `c` holds COEFFICIENTS in order (see
coefficients()).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .lane_math import LANE_JIT, atan, cos_sin

# .tir names (lower case) of the coefficients the model uses, in the order of the packed vector
COEFFICIENTS = ('fnomin', 'unloaded_radius', 'pcy1', 'pdy1', 'pdy2', 'pey1', 'pey2', 'pky1',
                'pky2', 'qbz1', 'qbz2', 'qbz3', 'qcz1', 'qdz1', 'qdz2', 'qez1', 'qez2', 'qez3',
                'qez4', 'pty1', 'pty2')
(C_FNOMIN, C_R0, C_PCY1, C_PDY1, C_PDY2, C_PEY1, C_PEY2, C_PKY1, C_PKY2, C_QBZ1, C_QBZ2,
 C_QBZ3, C_QCZ1, C_QDZ1, C_QDZ2, C_QEZ1, C_QEZ2, C_QEZ3, C_QEZ4, C_PTY1, C_PTY2) = range(21)
NC = len(COEFFICIENTS)
# derived entries packed after them, so that an evaluation divides less (a division costs a
# dozen multiplications in the batch): 1/Fz0, 1/(PKY2 Fz0), 1/PCY1
C_INV_FNOMIN, C_INV_PKY2_FNOMIN, C_INV_PCY1 = NC, NC + 1, NC + 2
NPACK = NC + 3

# Set A of TYRES.md: MSC ADAMS example pac2002_235_60R16.tir (MF 5.2), as shipped by Project
# Chrono (data/vehicle/hmmwv/pactest.tir); CommonRoad's parameters_tire.yaml is a subset of it.
PAC2002_235_60R16 = dict(
    fnomin=4850.0, unloaded_radius=0.344, pcy1=1.3507, pdy1=1.0489, pdy2=-0.18033,
    pey1=-0.0074722, pey2=-0.0063208, pky1=-21.92, pky2=2.0012, qbz1=10.904, qbz2=-1.8412,
    qbz3=-0.52041, qcz1=1.2136, qdz1=0.093509, qdz2=-0.0092183, qez1=-1.5697, qez2=0.33394,
    qez3=0.0, qez4=0.26711, pty1=2.1439, pty2=1.9829)

ALPHA_MAX = 0.5 * math.pi - 0.01   # rad, slip angles are clamped to +-(pi/2 - 0.01) (tan finite)
MODEL_LINEAR, MODEL_MAGIC_FORMULA, MODEL_LOAD_LINEAR = 0.0, 1.0, 2.0
MODELS = {'linear': MODEL_LINEAR, 'magic_formula': MODEL_MAGIC_FORMULA,
          'load_linear': MODEL_LOAD_LINEAR}
_LANE = LANE_JIT


def coefficients(values: dict) -> np.ndarray:
    """The packed coefficient vector (NPACK, 1) of a {name: value} mapping (.tir names)."""
    c = [float(values[name]) for name in COEFFICIENTS]
    c += [1.0 / c[C_FNOMIN], 1.0 / (c[C_PKY2] * c[C_FNOMIN]), 1.0 / c[C_PCY1]]
    return np.array([[x] for x in c])


@numba.njit(**_LANE)
def cornering_stiffness(Fz, c, j, b):
    """Kya = |PKY1| Fz0 sin(2 atan(Fz / (PKY2 Fz0)))   (4.E25, MF 5.2: PKY4 = 2), N/rad;
    sin(2 atan x) = 2x / (1 + x^2). Maximum |PKY1| Fz0 at Fz = PKY2 Fz0 (degressive)."""
    x = Fz * c[b + C_INV_PKY2_FNOMIN, j]
    return abs(c[b + C_PKY1, j]) * c[b + C_FNOMIN, j] * (2.0 * x / (1.0 + x * x))


@numba.njit(**_LANE)
def friction_coefficient(Fz, c, j, b):
    """muy = PDY1 + PDY2 dfz, dfz = (Fz - Fz0)/Fz0   (4.E22, 4.E2a, camber 0), in magnitude."""
    return abs(c[b + C_PDY1, j] + c[b + C_PDY2, j] * (Fz - c[b + C_FNOMIN, j])
               * c[b + C_INV_FNOMIN, j])


@numba.njit(**_LANE)
def relaxation_length(Fz, c, j, b):
    """sigma_alpha = PTY1 sin(2 atan(Fz / (PTY2 Fz0))) R0   (MF 5.2, camber 0), m."""
    x = Fz / (c[b + C_PTY2, j] * c[b + C_FNOMIN, j])
    return c[b + C_PTY1, j] * (2.0 * x / (1.0 + x * x)) * c[b + C_R0, j]


@numba.njit(**_LANE)
def _shape(B, C, E, alpha):
    """sin(C atan(B alpha - E (B alpha - atan(B alpha)))): the Magic Formula itself (4.E19)."""
    Ba = B * alpha
    return cos_sin(C * atan(Ba - E * (Ba - atan(Ba))))[1]


@numba.njit(**_LANE)
def lateral_force(alpha, Fz, mu, lky, c, j, b):
    """Pure-slip lateral force Fy0 of one tyre (4.E19-4.E26, camber 0, no shifts), N.

    Fz >= 0 (N), mu road friction (LMUY), lky the stiffness scale (LKY)."""
    fz0 = c[b + C_FNOMIN, j]
    dfz = (Fz - fz0) * c[b + C_INV_FNOMIN, j]                           # 4.E2a
    Cy = c[b + C_PCY1, j]                                               # 4.E21
    Dy = abs(c[b + C_PDY1, j] + c[b + C_PDY2, j] * dfz) * mu * Fz       # 4.E22, 4.E23
    x = Fz * c[b + C_INV_PKY2_FNOMIN, j]
    Ey = min(c[b + C_PEY1, j] + c[b + C_PEY2, j] * dfz, 1.0)            # 4.E24, Ey <= 1
    # By = Ky / (Cy Dy) with Ky = |PKY1| Fz0 2x / (1 + x^2) LKY (4.E25, 4.E26), one division;
    # Dy -> 0 (no load): Fy -> 0
    By = abs(c[b + C_PKY1, j]) * fz0 * 2.0 * x * lky * c[b + C_INV_PCY1, j] / \
        ((1.0 + x * x) * max(Dy, 1e-9))
    a = min(max(alpha, -ALPHA_MAX), ALPHA_MAX)
    return Dy * _shape(By, Cy, Ey, a)


@numba.njit(**_LANE)
def pneumatic_trail(alpha, Fz, mu, lky, ltr, c, j, b):
    """Pneumatic trail t of one tyre (4.E33-4.E43, camber 0, no shifts), m; Mz0 = -t Fy0.

    The cosine form goes slightly negative beyond its zero crossing, as MF does (the aligning
    torque reverses at large slip); QEZ4's atan is taken of |alpha| (symmetric tyre)."""
    fz0 = c[b + C_FNOMIN, j]
    inv_fz0 = c[b + C_INV_FNOMIN, j]
    dfz = (Fz - fz0) * inv_fz0
    a = min(max(alpha, -ALPHA_MAX), ALPHA_MAX)
    Bt = (c[b + C_QBZ1, j] + c[b + C_QBZ2, j] * dfz + c[b + C_QBZ3, j] * dfz * dfz) \
        * lky / mu                                                       # 4.E40
    Ct = c[b + C_QCZ1, j]                                                # 4.E41
    Dt = Fz * (c[b + C_QDZ1, j] + c[b + C_QDZ2, j] * dfz) * c[b + C_R0, j] * inv_fz0 * ltr  # 4.E42
    Et = (c[b + C_QEZ1, j] + c[b + C_QEZ2, j] * dfz + c[b + C_QEZ3, j] * dfz * dfz) \
        * (1.0 + c[b + C_QEZ4, j] * (2.0 / math.pi) * atan(Bt * Ct * abs(a)))   # 4.E44
    Et = min(Et, 1.0)
    Ba = Bt * a
    return Dt * cos_sin(Ct * atan(Ba - Et * (Ba - atan(Ba))))[0] * cos_sin(a)[0]  # 4.E33


@numba.njit(**_LANE)
def load_linear_force(alpha, Fz, mu, c, j, b):
    """CommonRoad's simplified tyre (vehiclemodels.utils.tire_model.formula_lateral, camber 0):
    Ky = |PKY1| Fz, Dy = PDY1 mu Fz, C = PCY1, E = PEY1: strictly proportional to the load."""
    Cy = c[b + C_PCY1, j]
    Dy = abs(c[b + C_PDY1, j]) * mu * Fz
    By = abs(c[b + C_PKY1, j]) * Fz / (Cy * max(Dy, 1e-9))
    a = min(max(alpha, -ALPHA_MAX), ALPHA_MAX)
    return Dy * _shape(By, Cy, c[b + C_PEY1, j], a)


@numba.njit(**_LANE)
def wheel_loads(Fz_axle, dFz):
    """(outer, inner) tyre loads of an axle with lateral load transfer dFz (either sign): the
    inner tyre lifts off at Fz_axle/2 - |dFz| = 0 and the outer one then carries the axle."""
    Fz_axle = max(Fz_axle, 0.0)
    inner = max(0.5 * Fz_axle - abs(dFz), 0.0)
    return Fz_axle - inner, inner


@numba.njit(**_LANE)
def axle(alpha, Fz_axle, dFz, mu, lky, ltr, c, j, b):
    """(FY, MT) of an axle: the lateral force of its two tyres, and their trail torque
    MT = t_o Fy_o + t_i Fy_i about the steering axis (summed per tyre, never FY * mean trail)."""
    outer, inner = wheel_loads(Fz_axle, dFz)
    Fo = lateral_force(alpha, outer, mu, lky, c, j, b)
    Fi = lateral_force(alpha, inner, mu, lky, c, j, b)
    to = pneumatic_trail(alpha, outer, mu, lky, ltr, c, j, b)
    ti = pneumatic_trail(alpha, inner, mu, lky, ltr, c, j, b)
    return Fo + Fi, to * Fo + ti * Fi


@numba.njit(**_LANE)
def load_linear_axle(alpha, Fz_axle, mu, c, j, b):
    """Lateral force of an axle of CommonRoad's load-linear tyres (no load transfer, no trail)."""
    half = 0.5 * max(Fz_axle, 0.0)
    return 2.0 * load_linear_force(alpha, half, mu, c, j, b)


@numba.njit(**_LANE)
def axle_force(alpha, Fz_axle, dFz, mu, lky, c, j, b):
    """FY of axle() alone (the rear axle's trail torque acts on no steering)."""
    outer, inner = wheel_loads(Fz_axle, dFz)
    return lateral_force(alpha, outer, mu, lky, c, j, b) + \
        lateral_force(alpha, inner, mu, lky, c, j, b)
