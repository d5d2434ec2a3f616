"""The Magic Formula rows of the parameter table: MF 5.2 coefficients under their .tir names in
lower case (tyres.magic_formula.<name>), default MSC ADAMS pac2002_235_60R16.tir (TYRES.md set A,
Chrono's data/vehicle/hmmwv/pactest.tir), pure lateral and aligning (vehicle_sim/tyres.py) and
pure longitudinal and combined slip (vehicle_sim/tyre_longitudinal.py)."""
from __future__ import annotations

from .spec import Spec, _f

# MF 5.2 coefficients (.tir names, lower case): default value (set A), unit, meaning
_MF_DOCS = (
    ('fnomin', 4850.0, 'N', 'nominal wheel load Fz0'),
    ('unloaded_radius', 0.344, 'm', 'unloaded tyre radius R0 (scales the trail)'),
    ('pcy1', 1.3507, '-', 'shape factor Cy'),
    ('pdy1', 1.0489, '-', 'lateral friction muy at Fz0'),
    ('pdy2', -0.18033, '-', 'variation of muy with load dfz'),
    ('pey1', -0.0074722, '-', 'lateral curvature Ey at Fz0'),
    ('pey2', -0.0063208, '-', 'variation of Ey with load'),
    ('pky1', -21.92, '-', 'maximum cornering stiffness Kya / Fz0 (sign ignored)'),
    ('pky2', 2.0012, '-', 'load at which Kya is maximal, / Fz0'),
    ('qbz1', 10.904, '-', 'trail slope factor Bt at Fz0'),
    ('qbz2', -1.8412, '-', 'variation of Bt with load'),
    ('qbz3', -0.52041, '-', 'variation of Bt with load squared'),
    ('qcz1', 1.2136, '-', 'trail shape factor Ct'),
    ('qdz1', 0.093509, '-', 'trail peak Dt / R0 at Fz0 (t0 = Dt at zero slip)'),
    ('qdz2', -0.0092183, '-', 'variation of Dt with load'),
    ('qez1', -1.5697, '-', 'trail curvature Et at Fz0'),
    ('qez2', 0.33394, '-', 'variation of Et with load'),
    ('qez3', 0.0, '-', 'variation of Et with load squared'),
    ('qez4', 0.26711, '-', 'variation of Et with slip (atan(Bt Ct alpha))'),
    ('pty1', 2.1439, '-', 'peak relaxation length / R0 (used if tyres.relaxation_length is 0)'),
    ('pty2', 1.9829, '-', 'load at the relaxation-length peak, / Fz0'),
)



# longitudinal force and combined slip (tyre_longitudinal.py; docs/longitudinal.md): set A
_MF_LONGITUDINAL_DOCS = (
    ('pcx1', 1.6411, '-', 'longitudinal shape factor Cx'),
    ('pdx1', 1.1739, '-', 'longitudinal friction mux at Fz0'),
    ('pdx2', -0.16395, '-', 'variation of mux with load dfz'),
    ('pex1', 0.46403, '-', 'longitudinal curvature Ex at Fz0'),
    ('pex2', 0.25022, '-', 'variation of Ex with load'),
    ('pex3', 0.067842, '-', 'variation of Ex with load squared'),
    ('pex4', -3.7604e-05, '-', 'factor in Ex while driving (1 - PEX4 sgn(kappa_x))'),
    ('pkx1', 22.303, '-', 'longitudinal slip stiffness Kx / Fz at Fz0'),
    ('pkx2', 0.48896, '-', 'variation of Kx / Fz with load'),
    ('pkx3', 0.21253, '-', 'exponent of Kx / Fz with load (exp(PKX3 dfz))'),
    ('phx1', 0.0012297, '-', 'horizontal shift SHx at Fz0 (in slip)'),
    ('phx2', 0.0004318, '-', 'variation of SHx with load'),
    ('pvx1', -8.8098e-06, '-', 'vertical shift SVx / Fz at Fz0'),
    ('pvx2', 1.862e-05, '-', 'variation of SVx / Fz with load'),
    ('ptx1', 2.3657, '-', 'longitudinal relaxation length sigma_kappa / R0 at Fz0 (used if '
     'tyres.longitudinal_relaxation_length is 0)'),
    ('ptx2', 1.4112, '-', 'variation of sigma_kappa with load'),
    ('ptx3', 0.56626, '-', 'exponent of sigma_kappa with load (exp(-PTX3 dfz))'),
    ('rbx1', 13.276, '-', 'combined slip: slope factor of the Fx reduction by slip angle'),
    ('rbx2', -13.778, '-', 'combined slip: variation of that slope with kappa'),
    ('rcx1', 1.2568, '-', 'combined slip: shape factor of the Fx reduction'),
    ('rex1', 0.65225, '-', 'combined slip: curvature of the Fx reduction'),
    ('rex2', -0.24948, '-', 'combined slip: variation of that curvature with load'),
    ('rhx1', 0.0050722, 'rad', 'combined slip: slip-angle shift of the Fx reduction (tyre level; '
     'the axle drops it, see docs/longitudinal.md)'),
    ('rby1', 7.1433, '-', 'combined slip: slope factor of the Fy reduction by kappa'),
    ('rby2', 9.1916, '-', 'combined slip: variation of that slope with slip angle'),
    ('rby3', -0.027856, 'rad', 'combined slip: slip-angle shift in that slope (tyre level; the '
     'axle drops it)'),
    ('rcy1', 1.0719, '-', 'combined slip: shape factor of the Fy reduction'),
    ('rey1', -0.27572, '-', 'combined slip: curvature of the Fy reduction'),
    ('rey2', 0.32802, '-', 'combined slip: variation of that curvature with load'),
    ('rhy1', 5.7448e-06, '-', 'combined slip: kappa shift of the Fy reduction'),
    ('rhy2', -3.1368e-05, '-', 'combined slip: variation of that shift with load'),
    ('rvy1', -0.027825, '-', 'kappa-induced side force SVyk / (muy Fz) at Fz0 (tyre level; the '
     "axle's two tyres cancel it)"),
    ('rvy2', 0.053604, '-', 'variation of SVyk / (muy Fz) with load'),
    ('rvy4', 12.12, '-', 'variation of SVyk with slip angle'),
    ('rvy5', 1.9, '-', 'variation of SVyk with kappa'),
    ('rvy6', -10.704, '-', 'variation of SVyk with atan(kappa)'),
)


def magic_formula_specs() -> list[Spec]:
    """Every tyres.magic_formula.<name> row, lateral first (their order in the table)."""
    return [_f('tyres.magic_formula.' + name, value, unit, name.upper(), 'MF 5.2',
               doc + ' (default: MSC ADAMS pac2002_235_60R16.tir, TYRES.md set A)')
            for name, value, unit, doc in _MF_DOCS + _MF_LONGITUDINAL_DOCS]
