"""Shared helpers of the model acceptance tests: parameter sets, closed forms, linearisation.

Every expected value in the tests comes from here or from the test itself, derived from the
chapter's equations (Pfeffer & Braess, Steering Handbook ch. 5; equation numbers as in
shared/PHYSICS.md) using nothing but the parameter values. Nothing here calls
vehicle_sim.analysis or the model's own closed-form helpers (model.effective_steering_stiffness
is *checked against* `Car.CS`, never used). The model is touched only through its public
interface: params.load / Params.replace, model.pack, model.derivatives, model.run, model.Simulator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehicle_sim import model as M
from vehicle_sim import params

ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = ROOT / 'config'
CONFIG_FILES = sorted(CONFIG_DIR.glob('*.yaml'))
KMH = 1.0 / 3.6                      # m/s per km/h
SPEEDS_KMH = (20, 50, 80, 110, 140, 170, 200)

# The lateral states that make up the linear single-track + steering system (positions, yaw
# angle and speed do not feed back into them at constant speed).
LATERAL_STATES = (M.X_SIDESLIP, M.X_YAW_RATE, M.X_SW_ANGLE, M.X_SW_RATE, M.X_RACK_ANGLE,
                  M.X_RACK_RATE)
VEHICLE_STATES = (M.X_SIDESLIP, M.X_YAW_RATE)
# With the wheel held (angle mode) the steering-wheel angle and rate are inputs, not states.
WHEEL_HELD_STATES = (M.X_SIDESLIP, M.X_YAW_RATE, M.X_RACK_ANGLE, M.X_RACK_RATE)


def dynamic_states(mode: float, level: str = 'simple', lag: bool = False) -> tuple:
    """The lateral states that evolve freely in the given input mode and steering level (with
    tyre lag the two axle-force states join them)."""
    if level == 'analytic':
        states = VEHICLE_STATES
    else:
        states = WHEEL_HELD_STATES if mode == M.MODE_ANGLE else LATERAL_STATES
    if not lag:
        return states
    if level == 'analytic' and mode == M.MODE_TORQUE:
        return states + (M.X_FY_REAR,)      # the front force is fixed by the driver torque
    return states + (M.X_FY_FRONT, M.X_FY_REAR)


def load(name: str, **flat) -> params.Params:
    """A config file from config/, optionally with dotted-name overrides (key__sub -> key.sub)."""
    p = params.load(str(CONFIG_DIR / name))
    return replace(p, flat) if flat else p


def replace(p: params.Params, values: dict) -> params.Params:
    """Params with some dotted names changed (validated like a file)."""
    return p.replace(**values)


# --------------------------------------------------------------------------------------------
# Closed forms of the analytic level, derived from the chapter
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Car:
    """The parameters that enter the closed forms, in SI units."""
    m: float
    Iz: float
    lF: float
    lR: float
    CF: float       # front axle cornering stiffness (tyres only)
    CR: float       # rear axle cornering stiffness
    iS: float
    CT: float       # torsion bar
    CRaxle: float   # axle mounting / tie rods (the chapter's CR of 5.24, 5.27)
    AS: float
    r: float        # total trail r_tau + rP (5.21)

    @classmethod
    def of(cls, p: params.Params) -> 'Car':
        v, t, s = p.vehicle, p.tyres, p.steering
        return cls(m=v.mass, Iz=v.yaw_inertia, lF=v.cg_to_front_axle, lR=v.cg_to_rear_axle,
                   CF=t.cornering_stiffness_front, CR=t.cornering_stiffness_rear,
                   iS=s.ratio, CT=s.torsion_bar_stiffness, CRaxle=s.axle_stiffness,
                   AS=s.assist_ratio, r=s.caster_trail + s.pneumatic_trail)

    @property
    def l(self) -> float:
        return self.lF + self.lR

    @property
    def CS(self) -> float:
        """Total steering stiffness (5.27): 1/CS = 1/CR + 1/(CT iS^2 AS)."""
        return 1.0 / (1.0 / self.CRaxle + 1.0 / (self.CT * self.iS ** 2 * self.AS))

    @property
    def CFe(self) -> float:
        """Effective front cornering stiffness (5.28): 1/CaF,eff = 1/CaF + r/CS."""
        return 1.0 / (1.0 / self.CF + self.r / self.CS)

    @property
    def CRe(self) -> float:
        """Effective rear cornering stiffness: no rear compliance, CaR,eff = CaR (Table 5.2)."""
        return self.CR

    @property
    def K(self) -> float:
        """Stability factor (5.42): K = m (CaR,eff lR - CaF,eff lF) / (CaF,eff CaR,eff l^2)."""
        return self.m * (self.CRe * self.lR - self.CFe * self.lF) / (self.CFe * self.CRe
                                                                      * self.l ** 2)

    @property
    def critical_speed(self) -> float:
        """v_crit = 1/sqrt(-K) for an oversteering car (K < 0); inf otherwise."""
        return 1.0 / math.sqrt(-self.K) if self.K < 0 else math.inf

    def yaw_gain(self, v: float) -> float:
        """Stationary yaw gain (5.45): dpsi/dH = v / (iS l (1 + K v^2))."""
        return v / (self.iS * self.l * (1.0 + self.K * v * v))

    def _from_yaw_rate(self, v: float, yaw_rate: float) -> dict:
        """Steady cornering at constant speed with yaw rate psi' (5.29): the forces follow from
        5.12/5.13 with beta' = psi'' = 0: FYF + FYR = m ay, FYF lF = FYR lR."""
        ay = v * yaw_rate                                   # 5.29
        FYF = self.m * ay * self.lR / self.l
        FYR = self.m * ay * self.lF / self.l
        beta = self.lR * yaw_rate / v - FYR / self.CRe      # 5.9 and 5.4 solved for beta (dR = 0)
        MS = self.r * FYF                                   # 5.21
        MH = MS / (self.iS * self.AS)                       # 5.22
        d = beta + self.lF * yaw_rate / v + FYF / self.CF   # 5.8 and 5.4 solved for d
        dH = self.iS * d + MS * self.iS / self.CS           # 5.26
        return dict(yaw_rate=yaw_rate, sideslip_angle=beta, lateral_acceleration=ay,
                    lateral_force_front=FYF, lateral_force_rear=FYR, aligning_torque=MS,
                    steering_wheel_torque=MH, road_wheel_angle=d, steering_wheel_angle=dH)

    def steady_angle(self, v: float, dH: float) -> dict:
        """Steady state for a held steering-wheel angle dH at speed v (5.45 gives psi')."""
        return self._from_yaw_rate(v, self.yaw_gain(v) * dH)

    def steady_torque(self, v: float, MH: float) -> dict:
        """Steady state for a held driver torque MH: MS = iS AS MH (5.22), FYF = MS/r (5.21),
        ay = FYF l / (m lR) (moment balance), psi' = ay / v (5.29)."""
        FYF = self.iS * self.AS * MH / self.r
        ay = FYF * self.l / (self.m * self.lR)
        return self._from_yaw_rate(v, ay / v)

    def steady_radius(self, R: float, ay: float) -> dict:
        """Steady cornering on radius R at lateral acceleration ay: dH from 5.30, MH from 5.21,
        5.22 with the steady front force m ay lR / l."""
        dH = self.iS * self.l / R + self.m * self.iS * (self.CRe * self.lR - self.CFe * self.lF) \
            / (self.CFe * self.CRe * self.l) * ay                                      # 5.30
        MH = self.r * self.m * ay * self.lR / self.l / (self.iS * self.AS)
        return dict(steering_wheel_angle=dH, steering_wheel_torque=MH)

    def matrix(self, v: float) -> np.ndarray:
        """d/dt (beta, psi') = A (beta, psi') + ... at constant speed: 5.12 with ar = v (beta' +
        psi') (5.16) and at = 0, and 5.13, front/rear slip from 5.8/5.9, effective stiffnesses."""
        CF, CR, lF, lR, m, Iz = self.CFe, self.CRe, self.lF, self.lR, self.m, self.Iz
        return np.array([[-(CF + CR) / (m * v), (CR * lR - CF * lF) / (m * v * v) - 1.0],
                         [(CR * lR - CF * lF) / Iz, -(CF * lF ** 2 + CR * lR ** 2) / (Iz * v)]])

    def torque_mode_matrix(self, v: float) -> np.ndarray:
        """The same with the front force fixed by the driver torque (analytic level, torque
        mode): only the rear axle reacts to beta and psi'."""
        CR, lR, m, Iz = self.CRe, self.lR, self.m, self.Iz
        return np.array([[-CR / (m * v), CR * lR / (m * v * v) - 1.0],
                         [CR * lR / Iz, -CR * lR ** 2 / (Iz * v)]])

    def natural_frequency(self, v: float) -> float:
        """Undamped natural yaw frequency (5.38), rad/s:
        wn^2 = (CaF CaR l^2 + m v^2 (CaR lR - CaF lF)) / (Iz m v^2)."""
        CF, CR = self.CFe, self.CRe
        return math.sqrt((CF * CR * self.l ** 2 + self.m * v * v * (CR * self.lR - CF * self.lF))
                         / (self.Iz * self.m * v * v))

    def damping_ratio(self, v: float) -> float:
        """Yaw damping D, from the characteristic polynomial of the 2x2 system (derived here, the
        chapter's formula is lost): det(sI - A) = s^2 - tr(A) s + det(A) = s^2 + 2 D wn s + wn^2,
        so D = -tr(A) / (2 wn) with
        -tr(A) = (CaF + CaR)/(m v) + (CaF lF^2 + CaR lR^2)/(Iz v)   [1/s; D dimensionless].
        det(A) reduces to 5.38 (checked in test_closed_forms)."""
        CF, CR = self.CFe, self.CRe
        minus_trace = (CF + CR) / (self.m * v) + (CF * self.lF ** 2 + CR * self.lR ** 2) / \
            (self.Iz * v)
        return minus_trace / (2.0 * self.natural_frequency(v))


def neutral_lf(p: params.Params) -> float:
    """CG position that makes the car neutral: CaF,eff lF = CaR lR with lF + lR = l."""
    c = Car.of(p)
    return c.l * c.CRe / (c.CFe + c.CRe)


def parameter_sets() -> dict[str, params.Params]:
    """Named analytic-level parameter sets for the closed-form tests.

    table52: the chapter's Table 5.2 car (understeer), config/analytic.yaml.
    table52_assist: the same with AS = 2 (config/power_assist.yaml at the analytic level).
    neutral: Table 5.2 car with its CG moved back until CaF,eff lF = CaR lR (K = 0).
    oversteer: CG far back, quicker steering (iS = 14); critical speed about 240 km/h, so
        20..200 km/h is below it (asserted in the tests).
    """
    base = load('analytic.yaml')
    lF = neutral_lf(base)
    return {
        'table52': base,
        'table52_assist': load('power_assist.yaml', **{'steering.model': 'analytic'}),
        'neutral': replace(base, {'vehicle.cg_to_front_axle': lF,
                                  'vehicle.cg_to_rear_axle': base.wheelbase - lF}),
        'oversteer': replace(base, {'vehicle.cg_to_front_axle': 1.95,
                                    'vehicle.cg_to_rear_axle': 0.85, 'steering.ratio': 14.0}),
    }


# --------------------------------------------------------------------------------------------
# Simulation and linearisation
# --------------------------------------------------------------------------------------------
def jacobian(P: np.ndarray, x0: np.ndarray, u: np.ndarray, idx=LATERAL_STATES,
             eps: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of model.derivatives (vehicle_sim.stability.jacobian)."""
    from vehicle_sim.stability import jacobian as _jacobian
    return _jacobian(P, x0, u, idx, eps)


def slowest_rate(eigenvalues) -> float:
    """|Re| of the slowest eigenvalue (all must be stable)."""
    re = np.real(np.asarray(eigenvalues))
    assert np.all(re < 0.0), f'unstable eigenvalues {eigenvalues}'
    return float(np.min(-re))


def settle_steps(rate: float, h: float, decades: float = 18.0, t_min: float = 2.0,
                 t_max: float = 400.0) -> int:
    """Steps that let a transient decaying at `rate` (1/s) fall by `decades` decades: 18 decades
    is below double-precision rounding of any initial transient."""
    t = min(max(decades * math.log(10.0) / rate, t_min), t_max)
    return int(math.ceil(t / h))


def outputs_dict(y: np.ndarray) -> dict:
    return dict(zip(M.OUTPUT_NAMES, (float(v) for v in y)))


def simulator(p: params.Params, v: float, **inputs) -> M.Simulator:
    """A Simulator at straight running at speed v, speed command v, with the given inputs."""
    sim = M.Simulator(p)
    sim.reset(speed=v)
    sim.set_inputs(speed=v, **inputs)
    return sim


def run_outputs(p_or_P, x0: np.ndarray, U: np.ndarray, h: float = 1e-3,
                decimation: int = 1) -> np.ndarray:
    """model.run over the input rows U (n_steps, NU); returns the output rows."""
    P = p_or_P if isinstance(p_or_P, np.ndarray) else M.pack(p_or_P)
    U = np.ascontiguousarray(U, dtype=float)
    n = U.shape[0]
    Y = np.zeros((n // decimation, M.NY))
    x = x0.copy()
    rows = M.run(x, U, P, h, n, Y, decimation)
    assert rows == Y.shape[0]
    return Y


def rel_close(actual: float, expected: float, rel: float, scale: float = 0.0) -> bool:
    """|actual - expected| <= rel * max(|expected|, scale)."""
    return abs(actual - expected) <= rel * max(abs(expected), scale)
