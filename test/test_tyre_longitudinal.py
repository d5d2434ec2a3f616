"""Tyre level, longitudinal and combined slip: vehicle_sim.tyre_longitudinal against CommonRoad's
PAC2002 port (vehiclemodels.utils.tire_model, an external implementation) fed the same
coefficients, on (kappa, alpha) grids and at several loads, to round-off.

CommonRoad keeps no load dependence (dfz = 0) and lacks PEX4; at a load Fz the test hands it the
load-dependent coefficients evaluated at that load (PDX1 + PDX2 dfz, ...), written out below from
the book's equations, not taken from the code under test. Its quirks (TYRES.md Sect. 5.2): SVx
sits inside the sine, so the comparison feeds it PVX = 0 and adds our SVx term's closed form
outside; its STD model passes s = -kappa to formula_lateral_comb, so the test passes the .tir's
kappa directly (MF 5.2's ks = kappa + SHyk)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from vehicle_sim import tyre_longitudinal as TL
from vehicle_sim import tyres as T
from vehicle_sim.params.tyre_specs import _MF_LONGITUDINAL_DOCS

tire_model = pytest.importorskip('vehiclemodels.utils.tire_model')

SET_A = {name: value for name, value, _, _ in _MF_LONGITUDINAL_DOCS}
SET_A.update(fnomin=4850.0, unloaded_radius=0.344)
C = TL.coefficients(SET_A)
KAPPAS = (-1.0, -0.5, -0.2, -0.12, -0.05, -0.01, -1e-4, 0.0, 1e-4, 0.02, 0.08, 0.3, 1.0)
ALPHAS = (-0.4, -0.15, -0.05, -0.01, 0.0, 0.01, 0.06, 0.2, 0.5)
LOADS = (1500.0, 4850.0, 7500.0)


def test_set_a_is_the_tir_file():
    # pac2002_235_60R16.tir (Chrono data/vehicle/hmmwv/pactest.tir), [LONGITUDINAL_COEFFICIENTS]
    # and the combined-slip rows of [LATERAL_COEFFICIENTS], as printed there
    assert SET_A == dict(
        fnomin=4850.0, unloaded_radius=0.344, pcx1=1.6411, pdx1=1.1739, pdx2=-0.16395,
        pex1=0.46403, pex2=0.25022, pex3=0.067842, pex4=-3.7604e-05, pkx1=22.303,
        pkx2=0.48896, pkx3=0.21253, phx1=0.0012297, phx2=0.0004318, pvx1=-8.8098e-06,
        pvx2=1.862e-05, ptx1=2.3657, ptx2=1.4112, ptx3=0.56626, rbx1=13.276, rbx2=-13.778,
        rcx1=1.2568, rex1=0.65225, rex2=-0.24948, rhx1=0.0050722, rby1=7.1433, rby2=9.1916,
        rby3=-0.027856, rcy1=1.0719, rey1=-0.27572, rey2=0.32802, rhy1=5.7448e-06,
        rhy2=-3.1368e-05, rvy1=-0.027825, rvy2=0.053604, rvy4=12.12, rvy5=1.9, rvy6=-10.704)


def _commonroad_at(Fz, kappa_x_sign):
    """CommonRoad's tire parameters with set A's load-dependent terms evaluated at Fz."""
    a = SET_A
    dfz = (Fz - a['fnomin']) / a['fnomin']
    return SimpleNamespace(
        p_cx1=a['pcx1'], p_dx1=a['pdx1'] + a['pdx2'] * dfz, p_dx3=0.0,
        p_ex1=(a['pex1'] + a['pex2'] * dfz + a['pex3'] * dfz ** 2)
        * (1.0 - a['pex4'] * kappa_x_sign),
        p_kx1=(a['pkx1'] + a['pkx2'] * dfz) * math.exp(a['pkx3'] * dfz),
        p_hx1=a['phx1'] + a['phx2'] * dfz, p_vx1=0.0,
        r_bx1=a['rbx1'], r_bx2=a['rbx2'], r_cx1=a['rcx1'], r_ex1=a['rex1'] + a['rex2'] * dfz,
        r_hx1=a['rhx1'],
        r_by1=a['rby1'], r_by2=a['rby2'], r_by3=a['rby3'], r_cy1=a['rcy1'],
        r_ey1=a['rey1'] + a['rey2'] * dfz, r_hy1=a['rhy1'] + a['rhy2'] * dfz,
        r_vy1=a['rvy1'] + a['rvy2'] * dfz, r_vy3=0.0, r_vy4=a['rvy4'], r_vy5=a['rvy5'],
        r_vy6=a['rvy6']), dfz


@pytest.mark.parametrize('Fz', LOADS)
def test_pure_longitudinal_equals_commonroad(Fz):
    for mu in (1.0, 0.6):
        for kappa in KAPPAS:
            dfz = (Fz - 4850.0) / 4850.0
            kx = kappa + SET_A['phx1'] + SET_A['phx2'] * dfz
            p, _ = _commonroad_at(Fz, math.copysign(1.0, kx) if kx != 0.0 else 0.0)
            p.p_dx1 *= mu                       # LMUX = mu scales Dx only (Bx = Kx/(Cx Dx))
            # CommonRoad negates its argument (s = 1 - omega r / u = -kappa)
            expected = tire_model.formula_longitudinal(-kappa, 0.0, Fz, p) \
                + Fz * (SET_A['pvx1'] + SET_A['pvx2'] * dfz) * mu
            got = TL.longitudinal_force(kappa, Fz, mu, C, 0, 0)
            assert got == pytest.approx(expected, rel=1e-12, abs=1e-9 * Fz), (Fz, mu, kappa)


def test_pure_longitudinal_signs_and_peak():
    # driving slip drives, braking slip brakes; the braking peak of set A at Fz0 is near
    # kappa = -0.1 with mux = PDX1 (the sine's peak: Dx + SVx, SVx ~ 0)
    assert TL.longitudinal_force(0.1, 4850.0, 1.0, C, 0, 0) > 0.0
    assert TL.longitudinal_force(-0.1, 4850.0, 1.0, C, 0, 0) < 0.0
    k, F = TL.peak_slip(4850.0, 1.0, C)
    assert -0.2 < k < -0.05
    assert F == pytest.approx(-1.1739 * 4850.0 + 4850.0 * -8.8098e-06, rel=1e-9)


@pytest.mark.parametrize('Fz', LOADS)
def test_combined_weights_equal_commonroad(Fz):
    for kappa in KAPPAS:
        for alpha in ALPHAS:
            p, _ = _commonroad_at(Fz, 0.0)
            Fx0, Fy0, mu_y = 1000.0, 1000.0, 1.05
            gx = tire_model.formula_longitudinal_comb(-kappa, alpha, Fx0, p) / Fx0
            fy = tire_model.formula_lateral_comb(kappa, alpha, 0.0, mu_y, Fz, Fy0, p)
            got_gx = TL.longitudinal_weight(kappa, alpha, Fz, C, 0, 0, 1.0)
            got_gy = TL.lateral_weight(kappa, alpha, Fz, C, 0, 0, 1.0)
            got_sv = TL.kappa_induced_side_force(kappa, alpha, Fz, mu_y, C, 0, 0)
            assert got_gx == pytest.approx(gx, rel=1e-12, abs=1e-14), (kappa, alpha)
            assert got_gy * Fy0 + got_sv == pytest.approx(fy, rel=1e-12, abs=1e-9), \
                (kappa, alpha)


def test_weights_are_one_at_pure_slip_and_fall_with_the_other_slip():
    for Fz in LOADS:
        assert TL.longitudinal_weight(-0.1, 0.0, Fz, C, 0, 0, 1.0) == pytest.approx(1.0, abs=1e-15)
        assert TL.lateral_weight(0.0, 0.1, Fz, C, 0, 0, 1.0) == pytest.approx(1.0, abs=1e-15)
        assert TL.longitudinal_weight(-0.1, 0.0, Fz, C, 0, 0, 0.0) == 1.0
        assert TL.lateral_weight(0.0, 0.1, Fz, C, 0, 0, 0.0) == 1.0
        g = [TL.lateral_weight(k, 0.05, Fz, C, 0, 0, 0.0) for k in (0.0, -0.05, -0.2, -1.0)]
        assert all(a > b for a, b in zip(g, g[1:]))
        g = [TL.longitudinal_weight(-0.1, a, Fz, C, 0, 0, 0.0) for a in (0.0, 0.05, 0.2)]
        assert all(a > b for a, b in zip(g, g[1:]))


def test_axle_combined_is_the_sum_of_its_tyres_and_odd_in_alpha():
    # one packed vector holding the lateral block then the longitudinal one, as the model's P
    lat = T.coefficients(T.PAC2002_235_60R16)
    P = np.vstack([lat, C])
    b_lon = lat.shape[0]
    Fz_axle, dFz = 9000.0, 1500.0
    for kappa in (-0.3, -0.08, 0.0, 0.05):
        for alpha in (0.02, 0.08):
            FX, FY, MT = TL.axle_combined(alpha, kappa, Fz_axle, dFz, 0.9, 1.0, 1.0, P, 0, 0,
                                          b_lon, True)
            FXm, FYm, MTm = TL.axle_combined(-alpha, kappa, Fz_axle, dFz, 0.9, 1.0, 1.0, P, 0,
                                             0, b_lon, True)
            assert (FXm, FYm, MTm) == (FX, -FY, -MT)
            fx = fy = mt = 0.0
            for Fz in (0.5 * Fz_axle + dFz, 0.5 * Fz_axle - dFz):
                fy0 = T.lateral_force(alpha, Fz, 0.9, 1.0, lat, 0, 0)
                gy = TL.lateral_weight(kappa, alpha, Fz, C, 0, 0, 0.0)
                fx += TL.longitudinal_weight(kappa, alpha, Fz, C, 0, 0, 0.0) * \
                    TL.longitudinal_force(kappa, Fz, 0.9, C, 0, 0)
                fy += gy * fy0
                mt += T.pneumatic_trail(alpha, Fz, 0.9, 1.0, 1.0, lat, 0, 0) * gy * fy0
            assert (FX, FY, MT) == pytest.approx((fx, fy, mt), rel=1e-14)
    # at kappa = 0 the side force is the pure-slip axle's, bit for bit (Gyk = 1 exactly)
    FX, FY, MT = TL.axle_combined(0.05, 0.0, Fz_axle, dFz, 1.0, 1.0, 1.0, P, 0, 0, b_lon, True)
    assert (FY, MT) == T.axle(0.05, Fz_axle, dFz, 1.0, 1.0, 1.0, lat, 0, 0)


def test_relaxation_length_of_set_a():
    # MF 5.2: sigma_kappa(Fz0) = PTX1 R0 (dfz = 0)
    assert TL.relaxation_length(4850.0, C, 0, 0) == pytest.approx(2.3657 * 0.344, rel=1e-14)
