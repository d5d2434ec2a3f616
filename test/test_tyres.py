"""Tyre level: vehicle_sim.tyres against a hand evaluation of MF 5.2, the derived
values of shared/reference/TYRES.md Table 2.2 (set A, the ADAMS pac2002_235_60R16 file), and
CommonRoad's formula_lateral (an external implementation) for the load-linear tyre."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle_sim import tyres as T

C = T.coefficients(T.PAC2002_235_60R16)


def fy(alpha, Fz, mu=1.0, lky=1.0):
    return T.lateral_force(alpha, Fz, mu, lky, C, 0, 0)


def trail(alpha, Fz, mu=1.0, lky=1.0, ltr=1.0):
    return T.pneumatic_trail(alpha, Fz, mu, lky, ltr, C, 0, 0)


def test_set_a_is_the_tir_file():
    # the coefficients as printed in TYRES.md Sect. 2.1, column A
    assert T.PAC2002_235_60R16 == dict(
        fnomin=4850.0, unloaded_radius=0.344, pcy1=1.3507, pdy1=1.0489, pdy2=-0.18033,
        pey1=-0.0074722, pey2=-0.0063208, pky1=-21.92, pky2=2.0012, qbz1=10.904,
        qbz2=-1.8412, qbz3=-0.52041, qcz1=1.2136, qdz1=0.093509, qdz2=-0.0092183,
        qez1=-1.5697, qez2=0.33394, qez3=0.0, qez4=0.26711, pty1=2.1439, pty2=1.9829)


def test_hand_evaluated_point():
    # MF 5.2 at Fz = 4000 N, alpha = 3 deg, written out step by step (book 4.E19-4.E44)
    Fz, a = 4000.0, math.radians(3.0)
    Fz0, R0 = 4850.0, 0.344
    dfz = (Fz - Fz0) / Fz0
    Cy = 1.3507
    Dy = (1.0489 - 0.18033 * dfz) * Fz
    Ky = 21.92 * Fz0 * math.sin(2.0 * math.atan(Fz / (2.0012 * Fz0)))
    Ey = -0.0074722 - 0.0063208 * dfz
    By = Ky / (Cy * Dy)
    Fy = Dy * math.sin(Cy * math.atan(By * a - Ey * (By * a - math.atan(By * a))))
    Bt = 10.904 - 1.8412 * dfz - 0.52041 * dfz ** 2
    Ct = 1.2136
    Dt = Fz * (0.093509 - 0.0092183 * dfz) * R0 / Fz0
    Et = (-1.5697 + 0.33394 * dfz) * (1.0 + 0.26711 * 2.0 / math.pi * math.atan(Bt * Ct * a))
    t = Dt * math.cos(Ct * math.atan(Bt * a - Et * (Bt * a - math.atan(Bt * a)))) * math.cos(a)
    assert fy(a, Fz) == pytest.approx(Fy, rel=1e-14)
    assert fy(-a, Fz) == pytest.approx(-Fy, rel=1e-14)
    assert trail(a, Fz) == pytest.approx(t, rel=1e-14)
    assert trail(-a, Fz) == pytest.approx(t, rel=1e-14)          # symmetric tyre
    assert T.cornering_stiffness(Fz, C, 0, 0) == pytest.approx(Ky, rel=1e-14)


# TYRES.md Table 2.2, set A: Fz, K [kN/rad], mu_peak, alpha_peak [deg], t0 [mm],
# alpha(t=0) [deg], Mz_max [N m], alpha at Mz_max [deg]
TABLE_2_2 = [(2500, 51.4, 1.136, 9.9, 17.4, 9.2, 26, 2.8),
             (3500, 67.9, 1.099, 10.1, 23.8, 9.6, 49, 2.9),
             (4850, 85.0, 1.049, 10.7, 32.2, 10.2, 87, 3.1),
             (6000, 95.1, 1.006, 11.3, 38.9, 10.8, 124, 3.2)]


@pytest.mark.parametrize('Fz, K, mu, a_peak, t0, a_t0, mz_max, a_mz', TABLE_2_2)
def test_derived_values_of_table_2_2(Fz, K, mu, a_peak, t0, a_t0, mz_max, a_mz):
    # tolerances: half a unit of the table's last printed digit (plus the 0.001 deg grid)
    a = np.radians(np.arange(0.001, 20.0, 0.001))
    F = np.array([fy(x, Fz) for x in a])
    t = np.array([trail(x, Fz) for x in a])
    Mz = t * F
    slope = (fy(1e-6, Fz) - fy(-1e-6, Fz)) / 2e-6
    assert slope / 1e3 == pytest.approx(K, abs=0.05)
    assert T.cornering_stiffness(Fz, C, 0, 0) / 1e3 == pytest.approx(K, abs=0.05)
    assert F.max() / Fz == pytest.approx(mu, abs=0.0005)
    assert math.degrees(a[F.argmax()]) == pytest.approx(a_peak, abs=0.051)
    assert trail(0.0, Fz) * 1e3 == pytest.approx(t0, abs=0.051)     # 23.850 is printed 23.8
    assert math.degrees(a[np.argmax(t < 0.0)]) == pytest.approx(a_t0, abs=0.051)
    assert Mz.max() == pytest.approx(mz_max, abs=0.5)
    assert math.degrees(a[Mz.argmax()]) == pytest.approx(a_mz, abs=0.051)


def test_relaxation_length_of_set_a():
    # TYRES.md 2.2: 0.59 m at 4.85 kN, 0.66 m at 6 kN (PTY1 sin(2 atan(Fz/(PTY2 Fz0))) R0)
    assert T.relaxation_length(4850.0, C, 0, 0) == pytest.approx(0.59, abs=0.005)
    assert T.relaxation_length(6000.0, C, 0, 0) == pytest.approx(0.66, abs=0.005)


def test_road_friction_scales_peak_and_trail_slip_range():
    Fz = 4000.0
    for mu in (0.5, 0.2, 0.05):
        # the peak is D = mu muy(Fz) Fz (sin reaches 1 for C > 1), reached at a slip angle
        # that shrinks with mu (4.E26: B = K / (C D))
        a = np.radians(np.arange(0.0005, 20.0 * mu, 0.0005))
        Fm = np.array([fy(x, Fz, mu) for x in a])
        assert Fm.max() == pytest.approx(mu * T.friction_coefficient(Fz, C, 0, 0) * Fz, rel=1e-6)
        # K unchanged by mu, so B grows by 1/mu: Fy(alpha; mu) = mu Fy0 at B alpha / mu ...
        assert (fy(1e-7, Fz, mu) - fy(-1e-7, Fz, mu)) / 2e-7 == pytest.approx(
            (fy(1e-7, Fz) - fy(-1e-7, Fz)) / 2e-7, rel=1e-6)
        # ... and the trail is a function of alpha / mu (Bt / LMUY) but for its cos(alpha)
        for x in (0.2 * mu, 0.5 * mu, 1.0 * mu):
            assert trail(x, Fz, mu) == pytest.approx(
                trail(x / mu, Fz) * math.cos(x) / math.cos(x / mu), rel=1e-12)


def test_wheel_loads_and_lift_off():
    assert T.wheel_loads(8000.0, 1000.0) == (5000.0, 3000.0)
    assert T.wheel_loads(8000.0, -1000.0) == (5000.0, 3000.0)
    assert T.wheel_loads(8000.0, 4000.0) == (8000.0, 0.0)
    assert T.wheel_loads(8000.0, 9000.0) == (8000.0, 0.0)        # lifted: axle load conserved
    assert T.wheel_loads(-10.0, 0.0) == (0.0, 0.0)
    # the axle: the two tyres' sum, the trail torque summed per tyre
    a = 0.04
    F, M = T.axle(a, 8000.0, 1000.0, 1.0, 1.0, 1.0, C, 0, 0)
    assert F == pytest.approx(fy(a, 5000.0) + fy(a, 3000.0), rel=1e-15)
    assert M == pytest.approx(trail(a, 5000.0) * fy(a, 5000.0) + trail(a, 3000.0) * fy(a, 3000.0),
                              rel=1e-15)
    # load transfer lowers the axle's peak (mu falls with load): TYRES.md 3.3's closed form
    # for the peak forces D, 2 |PDY2| dFz^2 / Fz0 (the summed curve's peak within 3 %: the two
    # tyres peak at slightly different slip angles; TYRES.md: 708 N predicted, 716 N evaluated)
    dFz = 1500.0
    grid = np.radians(np.arange(0.0, 20.0, 0.01))
    peak = max(T.axle_force(x, 8000.0, dFz, 1.0, 1.0, C, 0, 0) for x in grid)
    peak0 = max(T.axle_force(x, 8000.0, 0.0, 1.0, 1.0, C, 0, 0) for x in grid)
    assert peak0 - peak == pytest.approx(2 * 0.18033 * dFz ** 2 / 4850.0, rel=0.03)


def test_load_linear_against_commonroad_formula_lateral():
    tire_model = pytest.importorskip('vehiclemodels.utils.tire_model')
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
    p = parameters_vehicle2()
    rng = np.random.default_rng(10)
    for _ in range(200):
        a = rng.uniform(-0.6, 0.6)
        Fz = rng.uniform(500.0, 9000.0)
        ours = T.load_linear_force(a, Fz, 1.0, C, 0, 0)
        theirs = tire_model.formula_lateral(-a, 0.0, Fz, p.tire)[0]   # CR: alpha = -ours
        assert ours == pytest.approx(theirs, rel=1e-13, abs=1e-9)
        # the axle of two tyres at Fz/2 each is CommonRoad's single tyre at the axle load
        assert T.load_linear_axle(a, Fz, 1.0, C, 0, 0) == pytest.approx(theirs, rel=1e-13,
                                                                         abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(alpha=st.floats(-10.0, 10.0), Fz=st.floats(0.0, 30000.0), mu=st.floats(0.01, 2.0),
       dFz=st.floats(-30000.0, 30000.0))
def test_finite_everywhere(alpha, Fz, mu, dFz):
    F, M = T.axle(alpha, Fz, dFz, mu, 1.4, 0.8, C, 0, 0)
    assert math.isfinite(F) and math.isfinite(M)
    # never above mu(Fz) Fz: mu(Fz) <= PDY1 + |PDY2| (Fz0 - 0)/Fz0 for Fz >= 0
    assert abs(F) <= mu * (1.0489 + 0.18033) * max(Fz, 0.0) + 1e-9
    assert math.isfinite(T.load_linear_axle(alpha, Fz, mu, C, 0, 0))


def test_coefficient_sets_load_from_yaml():
    import pathlib
    from vehicle_sim import params
    root = pathlib.Path(__file__).resolve().parents[1]
    car = str(root / 'config' / 'limit_handling.yaml')
    a = params.load(car, str(root / 'config' / 'tyres' / 'pac2002_235_60R16.yaml'))
    assert params.load(car) == a                                 # set A is the default
    b = params.load(car, str(root / 'config' / 'tyres' / 'pacejka_205_60R15.yaml'))
    cb = T.coefficients({n: getattr(b.tyres, 'magic_formula_' + n) for n in T.COEFFICIENTS})
    # TYRES.md Table 2.2, set B at 4000 N: K 46.0 kN/rad, mu 0.990, peak 14.8 deg, t0 31.3 mm,
    # t = 0 at 14.0 deg, Mz max 63 N m at 4.0 deg
    Fz = 4000.0
    a_ = np.radians(np.arange(0.001, 25.0, 0.001))
    F = np.array([T.lateral_force(x, Fz, 1.0, 1.0, cb, 0, 0) for x in a_])
    t = np.array([T.pneumatic_trail(x, Fz, 1.0, 1.0, 1.0, cb, 0, 0) for x in a_])
    assert T.cornering_stiffness(Fz, cb, 0, 0) / 1e3 == pytest.approx(46.0, abs=0.05)
    assert F.max() / Fz == pytest.approx(0.990, abs=0.0005)
    assert math.degrees(a_[F.argmax()]) == pytest.approx(14.8, abs=0.06)
    assert t[0] * 1e3 == pytest.approx(31.3, abs=0.05)
    assert math.degrees(a_[np.argmax(t < 0)]) == pytest.approx(14.0, abs=0.06)
    assert (t * F).max() == pytest.approx(63.0, abs=0.5)
    assert math.degrees(a_[(t * F).argmax()]) == pytest.approx(4.0, abs=0.06)
