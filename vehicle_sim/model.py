"""Linear single-track vehicle with steering system: state, inputs, equations, RK4 integrator.

Equation numbers are those of Pfeffer & Braess, "Basics of Lateral Vehicle Dynamics"
(Steering Handbook ch. 5); shared/PHYSICS.md has them cleaned up. Signs: ISO 8855 (x forward,
y left, z up; a left turn has steer angle, yaw rate and lateral acceleration > 0).

The kernels are numba-compiled code over plain float64 arrays, indexed by the constants below
(X_* state, U_* input, P_* parameter, Y_* output). Inside, every vehicle is a "lane": a column
of 2-D arrays [row, lane]. A single run is one lane; run_batch runs blocks of BLOCK lanes, whose
loops LLVM compiles to SIMD instructions across vehicles, with the very same per-lane code (so a
batch equals its single runs bit for bit). One step of the complex level costs ~0.15 us alone
and ~0.05 us per vehicle in a batch (BENCHMARKS.md).

Steering system (Fig. 5.3), in road-wheel steer-angle units on the axle side:

    steering wheel dH --[torsion bar CT]-- pinion dH* = iS*d* --(rack, assist)-- d* --[CR]-- d
    (inertia JH)                                                 (inertia JR)        (massless)

* torsion-bar torque         MT = CT (dH - iS d*)                               (5.23)
* rack torque on the axle    iS (MT + MA),  MA = (AS-1) MT or the boost curve   (5.22)
* axle compliance            CR (d* - d) = MS                                   (5.24)
* self-aligning torque       MS = FYF (r_tau + rP) = FYF r                      (5.21)

Levels (steering.model):
* analytic: no inertia; the chain above is quasi-static: dH = iS d + MS iS / CS   (5.26, 5.27),
  which in the vehicle equations is exactly the effective cornering stiffness (5.28).
* simple:   steering wheel JH, dH and rack JR, dR as degrees of freedom.
* complex:  simple + column and rack friction (LuGre-type element with pre-sliding stiffness,
  so it has hysteresis and does not chatter) + boost curve over torsion-bar torque and speed.

Input modes (U_MODE): MODE_ANGLE prescribes the steering-wheel angle (the wheel moves at a
constant rate within a step to reach the commanded angle at its end; the output torque is what
the driver must apply), MODE_TORQUE prescribes the driver torque (0 = free control, Fig. 5.17).
Every input is held constant over a step (zero-order hold), so a recorded command stream
re-simulates bit-identically.

Integrator: classic 4th-order Runge-Kutta at a fixed step h (default 1 ms); local error O(h^5),
global O(h^4). For the linear levels the RK4 fixed point equals the exact equilibrium, so steady
states match the closed forms to rounding. The friction deflections z are then set exactly from
each step's displacement (the element is rate-independent), which keeps them in |z| <= z_pre
however fast the motion; their RK4 stage values only shape the force within the step.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from numba.core import types as _nbtypes
from numba.extending import intrinsic as _intrinsic
from numba.np.arrayobj import populate_array as _populate_array

from . import tyres
from .steering import driver as _driver
from .steering import eps as _eps
from .steering import steer_by_wire as _sbw
from .lane_math import atan as _atan
from .lane_math import cos_sin as _cos_sin
from .params import MAX_CURVE_POINTS, Params

# --- state vector ---
X_POS_X = 0          # m, earth-fixed position of the CG
X_POS_Y = 1          # m
X_YAW = 2            # rad, yaw angle psi
X_SPEED = 3          # m/s, CG speed v (along the path)
X_SIDESLIP = 4       # rad, sideslip angle beta (5.10)
X_YAW_RATE = 5       # rad/s, yaw rate dpsi/dt
X_SW_ANGLE = 6       # rad, steering-wheel angle dH
X_SW_RATE = 7        # rad/s
X_RACK_ANGLE = 8     # rad, rack position as kinematic road-wheel angle d* (5.19)
X_RACK_RATE = 9      # rad/s
X_FY_FRONT = 10      # N, front axle lateral force state (tyre lag on)
X_FY_REAR = 11       # N, rear axle lateral force state (tyre lag on)
X_Z_COLUMN = 12      # rad, column friction pre-sliding deflection
X_Z_RACK = 13        # rad, rack friction pre-sliding deflection
X_DIVERGED = 14      # 1.0 once the lateral states left the model's range (held from then on)
# nonlinear tyres (tyres.model magic_formula / load_linear; issue 10), appended so that states
# 0..14 keep their meaning (old bags' 15-entry initial states are padded with zeros)
X_SLIP_FRONT_LAG = 15  # rad, front tyres' slip angle after relaxation (feeds force and trail)
X_SLIP_REAR_LAG = 16   # rad, rear tyres' slip angle after relaxation
X_LAT_ACC_LAG = 17     # m/s^2, lateral acceleration that transfers load, after its lag
X_LON_ACC_LAG = 18     # m/s^2, longitudinal acceleration that transfers load, after its lag
NX_RK = 19             # the states RK4 integrates (those after it are updated once per step)
# EPS motor (issue 12; vehicle_sim/steering/eps.py), discrete: outside RK4, held over a step.
# Old bags' shorter initial states are padded with zeros (the actuator at rest).
X_MOTOR_TORQUE = 19    # N m, applied EPS motor torque (after dead time, limit, lag, rate limit)
X_MOTOR_SETTLED = 20   # 1.0 while the motor actuator is at rest (its update is skipped)
X_MOTOR_DELAY = 21     # N m, dead-time register: the last commands, newest first
# steer-by-wire (steer_by_wire.py): the rack actuator's road-wheel angle reference and the
# hand-wheel feedback actuator's torque, each with its flag and dead-time register as above
X_RACK_REF = X_MOTOR_DELAY + _eps.MAX_DEAD_TIME_STEPS   # rad, road-wheel angle reference
X_RACK_REF_SETTLED = X_RACK_REF + 1
X_RACK_REF_DELAY = X_RACK_REF + 2
X_FEEDBACK_TORQUE = X_RACK_REF_DELAY + _eps.MAX_DEAD_TIME_STEPS   # N m at the steering wheel
X_FEEDBACK_SETTLED = X_FEEDBACK_TORQUE + 1
X_FEEDBACK_DELAY = X_FEEDBACK_TORQUE + 2
NX = X_FEEDBACK_DELAY + _eps.MAX_DEAD_TIME_STEPS
NX_LINEAR = 15         # the states the linear tyre uses (the others stay 0)

# --- inputs (held over a step) ---
U_MODE = 0           # MODE_ANGLE or MODE_TORQUE
U_SW_ANGLE = 1       # rad, steering-wheel angle command (angle mode)
U_SW_TORQUE = 2      # N m, driver torque on the steering wheel (torque mode)
U_SPEED = 3          # m/s, commanded speed
U_REAR_STEER = 4     # rad, rear-axle steer angle dR
U_FY_AERO = 5        # N, aerodynamic side force FYa at the CG (e.g. a crosswind gust)
U_MZ_AERO = 6        # N m, aerodynamic yaw moment MZa
U_EPS_MOTOR_TORQUE = 7   # N m at the EPS motor, command (eps_motor_torque_cmd; issue 12)
U_RW_ANGLE_CMD = 8       # rad, steer-by-wire road-wheel angle command (road_wheel_angle_cmd)
U_FEEDBACK_TORQUE = 9    # N m, steer-by-wire feedback torque on the wheel (feedback_torque_cmd)
NU = 10
NU_BEFORE_EPS = 7        # old bags' applied_inputs hold this many (the EPS command is 0)
MODE_ANGLE = 0.0
MODE_TORQUE = 1.0

# --- packed parameters ---
(P_MASS, P_LF, P_LR, P_V_KIN, P_A_MAX, P_CF, P_CR_TYRE, P_SIGMA, P_LEVEL, P_RATIO, P_CT,
 P_CR_AXLE, P_AS, P_TRAIL, P_DH, P_DR, P_Z_COLUMN, P_Z_RACK, P_SIGMA1_COLUMN, P_SIGMA1_RACK,
 P_CS, P_N_BOOST, P_N_BOOST_SPEED, P_SW_LOCK, P_K_STOP, P_C_STOP, P_BOOST_TAIL_SLOPE,
 # reciprocals and ratios, so that a derivative evaluation needs few divisions (one costs as
 # much as a dozen multiplications, and the batch is bound by them)
 P_INV_MASS, P_INV_YAW_INERTIA, P_INV_WHEELBASE, P_LF_L, P_LR_L, P_INV_HALF_V_KIN, P_INV_TAU_V,
 P_INV_SIGMA, P_INV_RATIO, P_INV_RATIO_AS, P_INV_TRAIL, P_INV_CS, P_INV_CR_AXLE, P_INV_JH,
 P_INV_JR, P_SIGMA0_COLUMN, P_INV_Z_COLUMN, P_SIGMA0_RACK, P_INV_Z_RACK) = range(46)
# boost tables, padded to MAX_CURVE_POINTS with the last point; SLOPE[i] is segment i-1..i's
P_BOOST_TORQUE = 46
P_BOOST_ASSIST = P_BOOST_TORQUE + MAX_CURVE_POINTS
P_BOOST_ASSIST_SLOPE = P_BOOST_ASSIST + MAX_CURVE_POINTS
P_BOOST_SPEED = P_BOOST_ASSIST_SLOPE + MAX_CURVE_POINTS
P_BOOST_FACTOR = P_BOOST_SPEED + MAX_CURVE_POINTS
P_BOOST_FACTOR_SLOPE = P_BOOST_FACTOR + MAX_CURVE_POINTS
# nonlinear tyres (issue 10): model, road mu, MF scale factors LKY (per axle) and LTR, caster
# trail, static axle loads, m h / l, lateral transfer per ay, 1/tau_LT, lift per v^2, 1/sigma,
# then the MF coefficient block (tyres.COEFFICIENTS)
(P_TYRE_MODEL, P_MU, P_LKY_F, P_LKY_R, P_LTR, P_CASTER, P_FZ_F, P_FZ_R, P_MH_L, P_LLT_F,
 P_LLT_R, P_INV_TAU_LT, P_LIFT_F, P_LIFT_R, P_INV_SIGMA_F, P_INV_SIGMA_R) = \
    range(P_BOOST_FACTOR_SLOPE + MAX_CURVE_POINTS, P_BOOST_FACTOR_SLOPE + MAX_CURVE_POINTS + 16)
P_MF = P_INV_SIGMA_R + 1
P_MAX_SW_RATE = P_MF + tyres.NPACK  # rad/s, angle-mode rate limit; 0 = off
# EPS motor and hands-on driver (issue 12): 1 = internal assist on (0: external), motor
# torque -> torque about the steering axes (= motor angle per rack angle d*), motor limit, lag
# factor, max change per step, dead time (steps), rack travel per d*; hands-on driver on (1),
# arm stiffness, damping, target angle
(P_ASSIST_ON, P_EPS_GAIN, P_EPS_MAX, P_EPS_LAG, P_EPS_STEP, P_EPS_DEAD, P_RACK_TRAVEL,
 P_DRIVER_ON, P_DRIVER_K, P_DRIVER_D, P_DRIVER_TARGET) = range(P_MAX_SW_RATE + 1,
                                                             P_MAX_SW_RATE + 12)
# steer-by-wire (steer_by_wire.py): on (1), rack loop stiffness JR w^2 and damping 2 zeta w JR,
# force limit about the steering axes, reference limit (the lock), reference step limit, dead
# time; feedback actuator limit, lag factor, step limit, dead time
(P_SBW_ON, P_RACK_K, P_RACK_C, P_RACK_FMAX, P_RACK_REF_MAX, P_RACK_REF_STEP, P_RACK_DEAD,
 P_FB_MAX, P_FB_LAG, P_FB_STEP, P_FB_DEAD) = range(P_DRIVER_TARGET + 1, P_DRIVER_TARGET + 12)
NP = P_FB_DEAD + 1
GRAVITY = 9.81      # m/s^2 (CommonRoad's value, so its STD model checks the loads exactly)
LEVELS = {'analytic': 0, 'simple': 1, 'complex': 2}

# --- outputs ---
(Y_YAW_RATE, Y_SIDESLIP, Y_LAT_ACC, Y_SW_ANGLE, Y_SW_RATE, Y_SW_TORQUE, Y_RW_ANGLE, Y_RW_RATE,
 Y_ALIGNING_TORQUE, Y_TORSION_BAR_TORQUE, Y_ASSIST_TORQUE, Y_FY_FRONT, Y_FY_REAR, Y_SLIP_FRONT,
 Y_SLIP_REAR, Y_SPEED, Y_LON_ACC, Y_POS_X, Y_POS_Y, Y_YAW, Y_YAW_ACC, Y_STATUS) = range(22)
# EPS controller's signals (issue 12, docs/steering_interfaces.md): motor torque, angle, rate
# at the motor; torsion-bar twist dH - iS d* and its rate; rack travel c_R d*, its velocity,
# and the tie-rod force on the rack MS / c_R (5.24); steer-by-wire: the rack actuator's force
# (N, at the rack), its road-wheel angle reference, the applied feedback torque
(Y_MOTOR_TORQUE, Y_MOTOR_ANGLE, Y_MOTOR_RATE, Y_TWIST, Y_TWIST_RATE, Y_RACK_TRAVEL,
 Y_RACK_VELOCITY, Y_RACK_FORCE, Y_RACK_ACTUATOR_FORCE, Y_RW_ANGLE_REF,
 Y_FEEDBACK_TORQUE) = range(22, 33)
NY = 33
OUTPUT_NAMES = ('yaw_rate', 'sideslip_angle', 'lateral_acceleration', 'steering_wheel_angle',
                'steering_wheel_rate', 'steering_wheel_torque', 'road_wheel_angle',
                'road_wheel_rate', 'aligning_torque', 'torsion_bar_torque', 'assist_torque',
                'lateral_force_front', 'lateral_force_rear', 'slip_angle_front',
                'slip_angle_rear', 'speed', 'longitudinal_acceleration', 'x', 'y', 'yaw',
                'yaw_acceleration', 'status', 'motor_torque', 'motor_angle', 'motor_rate',
                'torsion_bar_twist', 'torsion_bar_twist_rate', 'rack_travel', 'rack_velocity',
                'rack_force', 'rack_actuator_force', 'road_wheel_angle_reference',
                'feedback_torque')
OUTPUT_UNITS = ('rad/s', 'rad', 'm/s^2', 'rad', 'rad/s', 'N m', 'rad', 'rad/s', 'N m', 'N m',
                'N m', 'N', 'N', 'rad', 'rad', 'm/s', 'm/s^2', 'm', 'm', 'rad', 'rad/s^2', '-',
                'N m', 'rad', 'rad/s', 'rad', 'rad/s', 'm', 'm/s', 'N', 'N', 'rad', 'N m')

# --- status bits (Y_STATUS) ---
STATUS_ABOVE_CRITICAL_SPEED = 1   # oversteering car above its critical speed (5.42): unstable
STATUS_DIVERGED = 2               # lateral states left the model's range; state held
STATUS_BEYOND_LINEAR_RANGE = 4    # |ay| > 4 m/s^2: the linear model is no longer valid
STATUS_LOW_SPEED = 8              # below vehicle.kinematic_speed: kinematic blend active
# set by the Session, not by outputs(): free control (torque mode) above the speed at which the
# linearised free-control system is unstable (vehicle_sim.stability: yaw-steer flutter)
STATUS_FREE_CONTROL_UNSTABLE = 16
STATUS_SPINNING = 32              # nonlinear tyres: |beta| > SPIN_SIDESLIP, the car spins
STATUS_WHEEL_LIFT = 64            # nonlinear tyres: an inner tyre has lifted off
STATUS_NAMES = {STATUS_ABOVE_CRITICAL_SPEED: 'above critical speed',
                STATUS_DIVERGED: 'diverged', STATUS_BEYOND_LINEAR_RANGE: 'beyond linear range',
                STATUS_LOW_SPEED: 'low-speed kinematic blend',
                STATUS_FREE_CONTROL_UNSTABLE: 'unstable in free control (steering flutter)',
                STATUS_SPINNING: 'spinning', STATUS_WHEEL_LIFT: 'wheel lift-off'}
# the bits that mean the run is not trustworthy (vehicle_sim_maneuver exits non-zero)
STATUS_UNSTABLE = STATUS_ABOVE_CRITICAL_SPEED | STATUS_DIVERGED | STATUS_FREE_CONTROL_UNSTABLE

LINEAR_RANGE_LAT_ACC = 4.0        # m/s^2 (chapter: valid up to about 4 m/s^2)
DIVERGED_SIDESLIP = 0.7           # rad: |beta| beyond this ends the run as diverged
DIVERGED_YAW_RATE = 5.0           # rad/s
DIVERGED_SW_ANGLE = 50.0          # rad
# nonlinear tyres: the kinematics hold at any sideslip (beta is wrapped to [-pi, pi]), so only
# a yaw rate no car reaches ends the run; beyond SPIN_SIDESLIP no road car is still cornering
SPIN_SIDESLIP = 0.5               # rad (29 deg)
NONLINEAR_DIVERGED_YAW_RATE = 20.0  # rad/s
KINEMATIC_RATE = 20.0             # 1/s, how fast beta and yaw rate follow the kinematic model
END_STOP_FREQUENCY = 25.0         # Hz, rack on its end stop (steering lock)
RATE_DIFFERENCE_STEP = 1e-6       # s, for the rates of algebraic angles in outputs()


def effective_steering_stiffness(p: Params) -> float:
    """Total steering stiffness CS about the steering axes (5.27), N m/rad."""
    s = p.steering
    return 1.0 / (1.0 / s.axle_stiffness + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2
                                                  * s.assist_ratio))


def pack(p: Params) -> np.ndarray:
    """The kernel's parameter vector for one parameter set."""
    v, t, s = p.vehicle, p.tyres, p.steering
    P = np.zeros(NP)
    P[P_MASS] = v.mass
    P[P_LF], P[P_LR] = v.cg_to_front_axle, v.cg_to_rear_axle
    P[P_V_KIN], P[P_A_MAX] = v.kinematic_speed, v.max_longitudinal_acceleration
    P[P_CF], P[P_CR_TYRE], P[P_SIGMA] = (t.cornering_stiffness_front,
                                         t.cornering_stiffness_rear, t.relaxation_length)
    P[P_LEVEL] = LEVELS[s.model]
    P[P_RATIO], P[P_CT], P[P_CR_AXLE], P[P_AS] = (s.ratio, s.torsion_bar_stiffness,
                                                 s.axle_stiffness, s.assist_ratio)
    P[P_TRAIL] = s.caster_trail + s.pneumatic_trail
    P[P_DH], P[P_DR] = s.wheel_damping, s.rack_damping
    P[P_Z_COLUMN], P[P_Z_RACK] = s.column_presliding_angle, s.rack_presliding_angle
    # LuGre micro-damping sigma1 = 2 zeta sqrt(sigma0 J), sigma0 = Fc / z_pre
    P[P_SIGMA1_COLUMN] = 2.0 * s.presliding_damping_ratio * math.sqrt(
        s.column_friction / s.column_presliding_angle * s.wheel_inertia)
    P[P_SIGMA1_RACK] = 2.0 * s.presliding_damping_ratio * math.sqrt(
        s.rack_friction / s.rack_presliding_angle * s.rack_inertia)
    P[P_CS] = effective_steering_stiffness(p)
    # steering lock: an end stop of the rack at steering.max_wheel_angle / iS, as a stiff spring
    # whose mode (25 Hz on JR, damping 0.7) stays well inside RK4's stability region at 1 kHz
    P[P_SW_LOCK] = s.max_wheel_angle
    omega_stop = 2.0 * math.pi * END_STOP_FREQUENCY
    P[P_K_STOP] = s.rack_inertia * omega_stop ** 2
    P[P_C_STOP] = 2.0 * 0.7 * s.rack_inertia * omega_stop
    l = v.cg_to_front_axle + v.cg_to_rear_axle
    P[P_INV_MASS], P[P_INV_YAW_INERTIA] = 1.0 / v.mass, 1.0 / v.yaw_inertia
    P[P_INV_WHEELBASE] = 1.0 / l
    P[P_LF_L], P[P_LR_L] = v.cg_to_front_axle / l, v.cg_to_rear_axle / l
    P[P_INV_HALF_V_KIN], P[P_INV_TAU_V] = 2.0 / v.kinematic_speed, 1.0 / v.speed_time_constant
    P[P_INV_SIGMA] = 1.0 / t.relaxation_length if t.relaxation_length > 0.0 else 0.0
    P[P_INV_RATIO], P[P_INV_RATIO_AS] = 1.0 / s.ratio, 1.0 / (s.ratio * s.assist_ratio)
    P[P_INV_TRAIL], P[P_INV_CS], P[P_INV_CR_AXLE] = 1.0 / P[P_TRAIL], 1.0 / P[P_CS], \
        1.0 / s.axle_stiffness
    P[P_INV_JH], P[P_INV_JR] = 1.0 / s.wheel_inertia, 1.0 / s.rack_inertia
    P[P_SIGMA0_COLUMN], P[P_INV_Z_COLUMN] = (s.column_friction / s.column_presliding_angle,
                                             1.0 / s.column_presliding_angle)
    P[P_SIGMA0_RACK], P[P_INV_Z_RACK] = (s.rack_friction / s.rack_presliding_angle,
                                         1.0 / s.rack_presliding_angle)
    P[P_N_BOOST] = len(s.boost_torque)
    _pack_table(P, P_BOOST_TORQUE, P_BOOST_ASSIST, P_BOOST_ASSIST_SLOPE, s.boost_torque,
                s.boost_assist)
    if len(s.boost_torque) >= 2:
        P[P_BOOST_TAIL_SLOPE] = P[P_BOOST_ASSIST_SLOPE + len(s.boost_torque) - 1]
    P[P_MAX_SW_RATE] = s.max_wheel_rate
    P[P_N_BOOST_SPEED] = len(s.boost_speed)
    _pack_table(P, P_BOOST_SPEED, P_BOOST_FACTOR, P_BOOST_FACTOR_SLOPE, s.boost_speed,
                s.boost_speed_factor)
    _pack_tyres(P, p)
    _pack_eps(P, p)
    return P


def _pack_eps(P, p: Params) -> None:
    """The EPS motor's and hands-on driver's part of P (vehicle_sim/steering/)."""
    s = p.steering
    h = 1.0 / p.simulation.physics_rate_hz
    P[P_ASSIST_ON] = 1.0 if s.assist_source == 'internal' else 0.0
    # column: i_M at the pinion, iS i_M about the steering axes; rack: i_M c_R (N m per N m)
    P[P_EPS_GAIN] = s.eps_ratio * (s.ratio if s.eps_type == 'column' else s.rack_travel_ratio)
    P[P_EPS_MAX] = s.eps_max_torque
    P[P_EPS_LAG] = _eps.lag_factor(s.eps_bandwidth, h)
    P[P_EPS_STEP] = _eps.rate_step(s.eps_max_torque_rate, h)
    P[P_EPS_DEAD] = s.eps_dead_time_steps
    P[P_RACK_TRAVEL] = s.rack_travel_ratio
    if s.driver_model == 'hands_on':
        P[P_DRIVER_ON] = 1.0
        P[P_DRIVER_K], P[P_DRIVER_D] = s.driver_arm_stiffness, s.driver_arm_damping
        P[P_DRIVER_TARGET] = s.driver_target_angle
        P[P_INV_JH] = 1.0 / (s.wheel_inertia + s.driver_arm_inertia)   # the arms move with it
    P[P_SBW_ON] = 1.0 if s.system == 'steer_by_wire' else 0.0
    w = 2.0 * math.pi * s.rack_actuator_bandwidth
    P[P_RACK_K] = s.rack_inertia * w * w
    P[P_RACK_C] = 2.0 * s.rack_actuator_damping_ratio * w * s.rack_inertia
    P[P_RACK_FMAX] = s.rack_actuator_max_force * s.rack_travel_ratio
    P[P_RACK_REF_MAX] = s.max_wheel_angle / s.ratio
    P[P_RACK_REF_STEP] = _eps.rate_step(s.rack_actuator_max_rate, h)
    P[P_RACK_DEAD] = s.rack_actuator_dead_time_steps
    P[P_FB_MAX] = s.feedback_max_torque
    P[P_FB_LAG] = _eps.lag_factor(s.feedback_bandwidth, h)
    P[P_FB_STEP] = _eps.rate_step(s.feedback_max_torque_rate, h)
    P[P_FB_DEAD] = s.feedback_dead_time_steps


def _pack_tyres(P, p: Params) -> None:
    """The nonlinear tyres' part of P (tyres.py; docs/tyres.md)."""
    v, t, s = p.vehicle, p.tyres, p.steering
    l = v.cg_to_front_axle + v.cg_to_rear_axle
    c = tyres.coefficients({n: getattr(t, 'magic_formula_' + n) for n in tyres.COEFFICIENTS})
    P[P_MF:P_MF + tyres.NPACK] = c[:, 0]
    P[P_TYRE_MODEL] = tyres.MODELS[t.model]
    P[P_MU] = p.road.friction
    P[P_CASTER] = s.caster_trail
    P[P_FZ_F] = v.mass * GRAVITY * v.cg_to_rear_axle / l              # static axle loads
    P[P_FZ_R] = v.mass * GRAVITY * v.cg_to_front_axle / l
    P[P_LKY_F] = P[P_LKY_R] = P[P_LTR] = 1.0
    if t.model == 'magic_formula':
        P[P_MH_L] = v.mass * v.cg_height / l                          # dFz = -+ m ax h / l
        P[P_LLT_F] = v.load_transfer_share_front * v.mass * v.cg_height / v.track_front
        P[P_LLT_R] = (1.0 - v.load_transfer_share_front) * v.mass * v.cg_height / v.track_rear
        P[P_LIFT_F], P[P_LIFT_R] = v.lift_front, v.lift_rear
        if t.magic_formula_match_linear:
            # small-slip equivalence with the linear car: LKY per axle, LTR on the front trail
            P[P_LKY_F] = t.cornering_stiffness_front / (
                2.0 * tyres.cornering_stiffness(0.5 * P[P_FZ_F], c, 0, 0))
            P[P_LKY_R] = t.cornering_stiffness_rear / (
                2.0 * tyres.cornering_stiffness(0.5 * P[P_FZ_R], c, 0, 0))
            P[P_LTR] = s.pneumatic_trail / tyres.pneumatic_trail(
                0.0, 0.5 * P[P_FZ_F], 1.0, P[P_LKY_F], 1.0, c, 0, 0)
    P[P_INV_TAU_LT] = 1.0 / v.load_transfer_time_constant
    for i, Fz in ((P_INV_SIGMA_F, P[P_FZ_F]), (P_INV_SIGMA_R, P[P_FZ_R])):
        sigma = t.relaxation_length or tyres.relaxation_length(0.5 * Fz, c, 0, 0)
        P[i] = 1.0 / sigma


def _pack_table(P, ix, iy, islope, xs, ys):
    """A piecewise-linear table for _interp: points padded with the last one to
    MAX_CURVE_POINTS (zero-length segments add nothing), and each segment's slope."""
    n = len(xs)
    if n == 0:
        return
    P[ix:ix + MAX_CURVE_POINTS] = list(xs) + [xs[-1]] * (MAX_CURVE_POINTS - n)
    P[iy:iy + MAX_CURVE_POINTS] = list(ys) + [ys[-1]] * (MAX_CURVE_POINTS - n)
    for i in range(1, n):
        P[islope + i] = (ys[i] - ys[i - 1]) / (xs[i] - xs[i - 1])


def initial_state(p: Params, speed: float | None = None) -> np.ndarray:
    """Straight running at the given speed (default simulation.initial_speed), wheel centred."""
    x = np.zeros(NX)
    x[X_SPEED] = p.simulation.initial_speed if speed is None else speed
    return x


def inputs(mode: float = MODE_ANGLE, steering_wheel_angle: float = 0.0,
           steering_wheel_torque: float = 0.0, speed: float = 0.0, rear_steer_angle: float = 0.0,
           side_force: float = 0.0, yaw_moment: float = 0.0,
           eps_motor_torque: float = 0.0, road_wheel_angle: float = 0.0,
           feedback_torque: float = 0.0) -> np.ndarray:
    """An input vector; speed is the commanded speed in m/s."""
    u = np.zeros(NU)
    u[U_EPS_MOTOR_TORQUE] = eps_motor_torque
    u[U_RW_ANGLE_CMD], u[U_FEEDBACK_TORQUE] = road_wheel_angle, feedback_torque
    u[U_MODE], u[U_SW_ANGLE], u[U_SW_TORQUE], u[U_SPEED] = (mode, steering_wheel_angle,
                                                            steering_wheel_torque, speed)
    u[U_REAR_STEER], u[U_FY_AERO], u[U_MZ_AERO] = rear_steer_angle, side_force, yaw_moment
    return u


@_intrinsic
def _unowned(typingctx, arr):
    """A view of arr without its owner reference (meminfo NULL), so that handing it from kernel
    to kernel costs no atomic reference-count updates (numba increfs/decrefs every array at
    every call and inlined call: two locked instructions each, most of a step's time otherwise).
    Performance only; the caller keeps the owning array alive while the view is in use."""
    if not isinstance(arr, _nbtypes.Array):
        return None

    def codegen(context, builder, sig, args):
        src = context.make_array(sig.args[0])(context, builder, value=args[0])
        dst = context.make_array(sig.return_type)(context, builder)
        _populate_array(dst, data=src.data, shape=src.shape, strides=src.strides,
                        itemsize=src.itemsize, meminfo=None)
        return dst._getvalue()

    return arr(arr), codegen


# Every kernel below is written for "lanes": x, u, P and dx are 2-D, one row per quantity and
# one column per vehicle, indexed [X_..., j]. A single vehicle is one lane; run_batch runs
# blocks of BLOCK lanes, and because the loops over j contain no calls (bar the rare exact
# cos/sin and the friction's exp, kept in loops of their own) and no exceptions (error_model
# 'numpy': x/0 is inf, caught as divergence), LLVM compiles them to SIMD instructions across
# vehicles. IEEE arithmetic is the same in both (no fast-math, no FMA contraction), so a batch
# equals its single runs bit for bit.
BLOCK = 64                        # vehicles per block in run_batch (its rows stay in L1/L2)
_NJIT = dict(cache=True, error_model='numpy')
_LANE = dict(forceinline=True, error_model='numpy')      # code for one lane: inlined by LLVM
_LOOP = dict(inline='always', error_model='numpy')      # loops over lanes: inlined by numba


@numba.njit(**_LANE)
def _interp(xq, P, j, ix, iy, islope):
    """Piecewise-linear table lookup, constant beyond the ends: a sum over the table's segments
    (padded by pack() with zero-length segments), so it has no data-dependent loop."""
    y = P[iy, j]
    for i in range(1, MAX_CURVE_POINTS):
        x0 = P[ix + i - 1, j]
        t = min(max(xq, x0), P[ix + i, j])
        y += P[islope + i, j] * (t - x0)
    return y


@numba.njit(**_LANE)
def _assist_torque(MT, v, P, j, level):
    """Assist torque MA at the pinion; rack torque is iS (MT + MA) (5.22 with AS = 1 + MA/MT)."""
    MA = (P[P_AS, j] - 1.0) * MT
    complex_level = level == 2.0
    if complex_level and P[P_N_BOOST, j] >= 2:
        a = abs(MT)
        # beyond the table the curve continues with its last slope
        MA_curve = _interp(a, P, j, P_BOOST_TORQUE, P_BOOST_ASSIST, P_BOOST_ASSIST_SLOPE) + \
            P[P_BOOST_TAIL_SLOPE, j] * max(a - P[P_BOOST_TORQUE + MAX_CURVE_POINTS - 1, j], 0.0)
        MA = MA_curve if MT >= 0.0 else -MA_curve
    if complex_level and P[P_N_BOOST_SPEED, j] >= 1:
        MA *= _interp(v, P, j, P_BOOST_SPEED, P_BOOST_FACTOR, P_BOOST_FACTOR_SLOPE)
    return MA * P[P_ASSIST_ON, j]           # steering.assist_source external: 0 (exact 1 else)


@numba.njit(**_LANE)
def _steering_torques(x, u, P, j, level, v, sw, rack, ext=-1.0):
    """(MT, MA, MH) of the simple and complex levels: torsion-bar, assist and driver torque.

    ext: 0.0 if no lane runs steer-by-wire or a hands-on driver (a constant: their code drops
    out of run_batch's SIMD blocks), -1.0 to read it per lane."""
    MT = P[P_CT, j] * (sw - P[P_RATIO, j] * rack)    # 5.23
    MA = _assist_torque(MT, v, P, j, level)
    if ext != 0.0 and P[P_SBW_ON, j] != 0.0:
        MT = 0.0                                     # steer-by-wire: wheel and rack decoupled
        MA = 0.0
    if u[U_MODE, j] == MODE_TORQUE:
        MH = u[U_SW_TORQUE, j]
        if ext != 0.0 and P[P_DRIVER_ON, j] != 0.0:
            MH = _driver.hands_on_torque(MH, sw, x[X_SW_RATE, j], P[P_DRIVER_K, j],
                                         P[P_DRIVER_D, j], P[P_DRIVER_TARGET, j])
    else:
        # torque the driver needs: the wheel moves at constant rate within a step (against the
        # steer-by-wire feedback torque, 0 in a mechanical system)
        MH = MT + P[P_DH, j] * x[X_SW_RATE, j]
        if ext != 0.0 and P[P_SBW_ON, j] != 0.0:
            MH -= x[X_FEEDBACK_TORQUE, j]
        if level == 2.0:
            MH += _friction(x[X_Z_COLUMN, j], x[X_SW_RATE, j], P[P_SIGMA0_COLUMN, j],
                            P[P_Z_COLUMN, j], P[P_INV_Z_COLUMN, j], P[P_SIGMA1_COLUMN, j])
    return MT, MA, MH


@numba.njit(**_LANE)
def _speed_terms(v, P, j):
    """(1/v of 5.8/5.9 with v held at v_kin/2 or above, dynamic-model weight w_dyn)."""
    half = 0.5 * P[P_V_KIN, j]
    v_d = v if v > half else half
    w_dyn = (v - half) * P[P_INV_HALF_V_KIN, j]
    w_dyn = 0.0 if w_dyn < 0.0 else (1.0 if w_dyn > 1.0 else w_dyn)
    return 1.0 / v_d, w_dyn


@numba.njit(**_LANE)
def _forces_nonlinear(x, u, P, j, level):
    """_forces() for tyres.model magic_formula and load_linear (simple and complex levels).

    The axle forces come from the lagged slip angles (X_SLIP_*_LAG) and the wheel loads: static
    axle loads, longitudinal transfer m ax h / l, lateral transfer lambda m ay h / t (lagged
    accelerations, so there is no algebraic loop) and aerodynamic lift c_z v^2 (tyres.py). The
    aligning torque is MS = FYF r_tau + sum(t Fy) over the front tyres (never divided by FY),
    and the road wheel sits where the axle compliance balances it: CR (d* - d) = MS (5.24).
    Below vehicle.kinematic_speed the forces blend with the kinematic ones as in _forces()."""
    m = P[P_MASS, j]
    v = x[X_SPEED, j]
    inv_v, w_dyn = _speed_terms(v, P, j)
    turn_force = m * v * x[X_YAW_RATE, j]
    mu = P[P_MU, j]
    alpha_f, alpha_r = x[X_SLIP_FRONT_LAG, j], x[X_SLIP_REAR_LAG, j]
    if P[P_TYRE_MODEL, j] == tyres.MODEL_LOAD_LINEAR:
        FYF_t = tyres.load_linear_axle(alpha_f, P[P_FZ_F, j], mu, P, j, P_MF)
        FYR_t = tyres.load_linear_axle(alpha_r, P[P_FZ_R, j], mu, P, j, P_MF)
        MT_f = 0.0
    else:
        v2 = v * v
        dFz_x = P[P_MH_L, j] * x[X_LON_ACC_LAG, j]
        FzF = P[P_FZ_F, j] - dFz_x - P[P_LIFT_F, j] * v2
        FzR = P[P_FZ_R, j] + dFz_x - P[P_LIFT_R, j] * v2
        ay = x[X_LAT_ACC_LAG, j]
        FYF_t, MT_f = tyres.axle(alpha_f, FzF, P[P_LLT_F, j] * ay, mu, P[P_LKY_F, j],
                                 P[P_LTR, j], P, j, P_MF)
        FYR_t = tyres.axle_force(alpha_r, FzR, P[P_LLT_R, j] * ay, mu, P[P_LKY_R, j], P, j, P_MF)
    FYF = w_dyn * FYF_t + (1.0 - w_dyn) * turn_force * P[P_LR_L, j]
    FYR = w_dyn * FYR_t + (1.0 - w_dyn) * turn_force * P[P_LF_L, j]
    MS = P[P_CASTER, j] * FYF + w_dyn * MT_f
    sw, rack = x[X_SW_ANGLE, j], x[X_RACK_ANGLE, j]
    d = rack - MS * P[P_INV_CR_AXLE, j]                  # 5.24
    MT, MA, MH = _steering_torques(x, u, P, j, level, v, sw, rack)
    return d, FYF, FYR, MS, MT, MA, MH, inv_v, w_dyn, sw


@numba.njit(**_LANE)
def _forces(x, u, P, j, level, tyre, ext):
    """Algebraic quantities of the current state of lane j, steering level `level` (P_LEVEL).

    Returns (d, FYF, FYR, MS, MT, MA, MH, inv_v, w_dyn, sw):
    road-wheel angle d, axle lateral forces, aligning torque MS, torsion-bar torque MT, assist
    torque MA, driver torque MH, the 1/v of 5.8/5.9 (v held at v_kin/2 or above), the
    dynamic-model weight, and
    the steering-wheel angle (the state's, or at the analytic level in torque mode 5.26's).

    tyre: 0.0 if the lane's tyres are linear, 1.0 if they are not (constants: the other code
    drops out), -1.0 to read it per lane (P_TYRE_MODEL). ext: see _steering_torques.

    Low speed: the slip forces of 5.4 are blended with the forces of the kinematic motion, the
    centripetal force m v dpsi/dt split by the yaw-moment balance, with the same weight w_dyn as
    the equations of motion; above vehicle.kinematic_speed (w_dyn = 1) they are 5.4 exactly. So
    the aligning torque fades out towards standstill, as MS = FYF r does in a real car (the
    static kingpin torque 5.40 is not modelled), and in torque mode the wheel turns to the lock.
    """
    if tyre > 0.0 or (tyre < 0.0 and P[P_TYRE_MODEL, j] != 0.0):
        return _forces_nonlinear(x, u, P, j, level)
    m, lF, lR = P[P_MASS, j], P[P_LF, j], P[P_LR, j]
    iS, r = P[P_RATIO, j], P[P_TRAIL, j]
    inv_iS, inv_CS = P[P_INV_RATIO, j], P[P_INV_CS, j]        # 1/iS, 1/CS
    CF, CRt = P[P_CF, j], P[P_CR_TYRE, j]
    lock = P[P_SW_LOCK, j]
    v = x[X_SPEED, j]
    inv_v, w_dyn = _speed_terms(v, P, j)
    beta, yaw_rate = x[X_SIDESLIP, j], x[X_YAW_RATE, j]
    alpha_kin_f = beta + lF * yaw_rate * inv_v          # part of 5.8 that is not steer angle
    turn_force = m * v * yaw_rate                       # kinematic motion: m ar = m v dpsi/dt
    FYF_kin = turn_force * P[P_LR_L, j]                 # lR / l of it at the front axle
    FYR_kin = turn_force * P[P_LF_L, j]
    lag = P[P_SIGMA, j] > 0.0
    torque_mode = u[U_MODE, j] == MODE_TORQUE
    MH = 0.0
    sw = x[X_SW_ANGLE, j]
    if level == 0.0:
        AS = P[P_AS, j]
        at_lock = False
        if torque_mode:
            MH = u[U_SW_TORQUE, j]
            MS = iS * AS * MH                            # 5.22
            FYF = MS * P[P_INV_TRAIL, j]                 # 5.21
            # the tyre (5.4, 5.8, blended) gives the road-wheel angle for this force
            if w_dyn > 0.0:
                d = alpha_kin_f + (FYF - (1.0 - w_dyn) * FYF_kin) / (w_dyn * CF)
                sw = iS * d + MS * iS * inv_CS           # 5.26
                at_lock = abs(sw) > lock
            else:
                at_lock = FYF != FYF_kin                 # nothing but the lock holds the wheel
                d = sw * inv_iS - r * FYF * inv_CS
            if at_lock:
                # towards the side the free angle lies on, or (no tyre stiffness left) the side
                # the driver's torque pushes to against the kinematic force
                sw = math.copysign(lock, sw if w_dyn > 0.0 else FYF - FYF_kin)
        else:
            sw = min(max(sw, -lock), lock)
        if at_lock or not torque_mode:
            # the steering-wheel angle is given (or held by the lock): 5.26 with the tyre force
            if lag:
                FYF = x[X_FY_FRONT, j]
            else:
                # FYF = w CF (d - alpha_kin) + (1 - w) FYF_kin with d = sw/iS - r FYF/CS (5.26);
                # for w = 1 this is FYF = CaF,eff (sw/iS - alpha_kin) with 5.28
                FYF = (w_dyn * CF * (sw * inv_iS - alpha_kin_f) + (1.0 - w_dyn) * FYF_kin) / \
                    (1.0 + w_dyn * CF * r * inv_CS)
            d = sw * inv_iS - r * FYF * inv_CS           # 5.26
            MS = FYF * r                                 # 5.21
        if torque_mode:
            MT = MH                                      # the lock takes what MS does not
        else:
            MT = MS * P[P_INV_RATIO_AS, j]               # 5.22: MS / (iS AS)
            MH = MT
        MA = (AS - 1.0) * MT
    else:
        CR = P[P_CR_AXLE, j]
        rack = x[X_RACK_ANGLE, j]
        if lag:
            FYF = x[X_FY_FRONT, j]
            d = rack - r * FYF * P[P_INV_CR_AXLE, j]     # 5.24 with MS = r FYF
        else:
            # massless road wheel: CR (d* - d) = r FYF (5.24, 5.21) with the tyre force
            # FYF = w CF (d - alpha_kin) + (1 - w) FYF_kin (5.4, 5.8, blended)
            d = (CR * rack + r * (w_dyn * CF * alpha_kin_f - (1.0 - w_dyn) * FYF_kin)) / \
                (CR + r * w_dyn * CF)
            FYF = w_dyn * CF * (d - alpha_kin_f) + (1.0 - w_dyn) * FYF_kin
        MS = FYF * r
        MT, MA, MH = _steering_torques(x, u, P, j, level, v, sw, rack, ext)
    if lag:
        FYR = x[X_FY_REAR, j]
    else:
        FYR = w_dyn * CRt * (u[U_REAR_STEER, j] - beta + lR * yaw_rate * inv_v) + \
            (1.0 - w_dyn) * FYR_kin                      # 5.4, 5.9 (blended)
    return d, FYF, FYR, MS, MT, MA, MH, inv_v, w_dyn, sw


@numba.njit(**_LANE)
def _friction_rate(z, rate, inv_z_pre):
    """Pre-sliding deflection rate dz/dt = rate - |rate| z / z_pre (LuGre, no Stribeck)."""
    return rate - abs(rate) * z * inv_z_pre


@numba.njit(**_LANE)
def _friction(z, rate, sigma0, z_pre, inv_z_pre, sigma1):
    """Friction torque sigma0 z + sigma1 dz/dt with sigma0 = Fc / z_pre; |.| -> Fc when sliding."""
    z = min(max(z, -z_pre), z_pre)
    return sigma0 * z + sigma1 * _friction_rate(z, rate, inv_z_pre)


@numba.njit(**_LANE)
def _wheel_target(command, angle, h, max_rate):
    """Angle mode: where the steering wheel is at the end of a step that starts at `angle`: the
    command, or as far toward it as steering.max_wheel_rate allows (a steering robot's rate
    limit; max_rate 0 = no limit). Exactly the command once it is within reach."""
    if max_rate <= 0.0 or abs(command - angle) <= max_rate * h:
        return command
    return angle + math.copysign(max_rate * h, command - angle)


@numba.njit(**_LANE)
def _presliding_update(z, displacement, z_pre, inv_z_pre):
    """Exact deflection after a monotonic displacement: dz/dtheta = 1 - sign(dtheta) z / z_pre.

    The element is rate-independent (Dahl/LuGre without Stribeck), so within a step in which the
    motion does not reverse, z depends only on the displacement; this replaces the RK4 value so
    that fast motion (a steering-wheel angle step) cannot make the stiff z equation overshoot.
    """
    if displacement == 0.0:
        return z
    z_slide = z_pre if displacement > 0.0 else -z_pre
    return z_slide + (z - z_slide) * math.exp(-abs(displacement) * inv_z_pre)


@numba.njit(**_LANE)
def _check_vectors(x, u, P):
    """numba does no bounds checking: a short array would be read or written past its end."""
    if x.shape[0] != NX:
        raise ValueError('model: state vector must have NX entries')
    if u.shape[0] != NU:
        raise ValueError('model: input vector must have NU entries')
    if P.shape[0] != NP:
        raise ValueError('model: parameter vector must have NP entries (see pack())')


@numba.njit(**_LANE)
def _kinematic_blend(x, u, P, j, d, v, w_dyn, beta_dot, yaw_acc):
    """(beta_dot, yaw_acc) blended below v_kin with the kinematic single-track model."""
    if w_dyn < 1.0:
        # kinematic single-track model for standstill and very low speed
        lF, lR = P[P_LF, j], P[P_LR, j]
        beta, yaw_rate = x[X_SIDESLIP, j], x[X_YAW_RATE, j]
        inv_l = P[P_INV_WHEELBASE, j]
        beta_kin = (lR * d + lF * u[U_REAR_STEER, j]) * inv_l
        yaw_rate_kin = v * (d - u[U_REAR_STEER, j]) * inv_l
        beta_dot = w_dyn * beta_dot + (1.0 - w_dyn) * (beta_kin - beta) * KINEMATIC_RATE
        yaw_acc = w_dyn * yaw_acc + (1.0 - w_dyn) * (yaw_rate_kin - yaw_rate) * KINEMATIC_RATE
    return beta_dot, yaw_acc


@numba.njit(**_LANE)
def _body_nonlinear(x, u, P, dx, j, d, FYF, FYR, inv_v, w_dyn, a_t):
    """Nonlinear tyres: (dv/dt, dbeta/dt, yaw acceleration) from the planar equations without
    small angles, and the rates of the lagged slip angles and accelerations.

    The speed command drives along the body x axis (m a_t, a_t of 5.11, within mu g, against
    the motion when the car slides backwards); the front force acts
    in the steered wheel's frame. With Fx = m a_t - FYF sin d, Fy = FYF cos d + FYR + FYa:
        m dv/dt              = Fx cos(beta) + Fy sin(beta)
        m v (dbeta/dt + r)   = Fy cos(beta) - Fx sin(beta)          (5.12 without small angles)
        Iz dr/dt             = FYF cos(d) lF - FYR lR + MZa          (5.13 likewise)
    (CommonRoad's STD model with Fx = 0 at the wheels). Slip angles: atan of the axle's lateral
    over its longitudinal velocity, |u| held at v_kin/2 or above, so they stay finite at any
    sideslip and standstill; relaxation d(alpha')/dt = max(v, v_kin/2)/sigma (alpha - alpha')."""
    m, lF, lR = P[P_MASS, j], P[P_LF, j], P[P_LR, j]
    inv_m = P[P_INV_MASS, j]
    v = x[X_SPEED, j]
    beta, yaw_rate = x[X_SIDESLIP, j], x[X_YAW_RATE, j]
    cos_d, sin_d = _cos_sin(d)
    cos_b, sin_b = _cos_sin(beta)
    # the drive/brake force: no more than the road can carry (mu g; pure slip, no friction
    # ellipse), along the direction the wheels roll (a car sliding backwards brakes forwards)
    a_road = P[P_MU, j] * GRAVITY
    a_t = a_road if a_t > a_road else (-a_road if a_t < -a_road else a_t)
    a_x = -a_t if cos_b < 0.0 else a_t
    Fx = m * a_x - FYF * sin_d
    Fy = FYF * cos_d + FYR + u[U_FY_AERO, j]
    v_dot = (Fx * cos_b + Fy * sin_b) * inv_m
    beta_dot = 0.0
    yaw_acc = 0.0
    if w_dyn > 0.0:
        beta_dot = (Fy * cos_b - Fx * sin_b) * inv_m * inv_v - yaw_rate
        yaw_acc = (FYF * cos_d * lF - FYR * lR + u[U_MZ_AERO, j]) * P[P_INV_YAW_INERTIA, j]
    beta_dot, yaw_acc = _kinematic_blend(x, u, P, j, d, v, w_dyn, beta_dot, yaw_acc)
    v_dot = w_dyn * v_dot + (1.0 - w_dyn) * a_t
    half = 0.5 * P[P_V_KIN, j]
    u_x = abs(v * cos_b)
    inv_u = 1.0 / (u_x if u_x > half else half)
    v_y = v * sin_b
    alpha_f = d - _atan((v_y + lF * yaw_rate) * inv_u)
    alpha_r = u[U_REAR_STEER, j] - _atan((v_y - lR * yaw_rate) * inv_u)
    k = v if v > half else half
    dx[X_SLIP_FRONT_LAG, j] = k * P[P_INV_SIGMA_F, j] * (alpha_f - x[X_SLIP_FRONT_LAG, j])
    dx[X_SLIP_REAR_LAG, j] = k * P[P_INV_SIGMA_R, j] * (alpha_r - x[X_SLIP_REAR_LAG, j])
    dx[X_LAT_ACC_LAG, j] = (Fy * inv_m - x[X_LAT_ACC_LAG, j]) * P[P_INV_TAU_LT, j]
    dx[X_LON_ACC_LAG, j] = (Fx * inv_m - x[X_LON_ACC_LAG, j]) * P[P_INV_TAU_LT, j]
    dx[X_FY_FRONT, j] = 0.0
    dx[X_FY_REAR, j] = 0.0
    return v_dot, beta_dot, yaw_acc


@numba.njit(**_LANE)
def _derivatives(x, u, P, dx, j, level, tyre, ext, course0, cos0, sin0):
    """dx/dt of lane j at steering level `level` (P_LEVEL), tyres `tyre` (see _forces),
    extensions `ext` (see _steering_torques); returns the longitudinal acceleration. cos and sin
    of the course angle are known at a nearby course0; the position rates are right for
    |course - course0| < 0.01 rad (one step's change), _course_fixup() corrects the rare lanes
    beyond."""
    m, lF, lR = P[P_MASS, j], P[P_LF, j], P[P_LR, j]
    d, FYF, FYR, MS, MT, MA, MH, inv_v, w_dyn, sw = _forces(x, u, P, j, level, tyre, ext)
    v = x[X_SPEED, j]
    beta, yaw_rate = x[X_SIDESLIP, j], x[X_YAW_RATE, j]
    # longitudinal (5.11): net force per mass follows the speed command
    a_t = (u[U_SPEED, j] - v) * P[P_INV_TAU_V, j]
    a_max = P[P_A_MAX, j]
    a_t = a_max if a_t > a_max else (-a_max if a_t < -a_max else a_t)
    if v <= 0.0 and a_t < 0.0:
        a_t = 0.0
    nonlinear = tyre > 0.0 or (tyre < 0.0 and P[P_TYRE_MODEL, j] != 0.0)
    if nonlinear:
        a_t, beta_dot, yaw_acc = _body_nonlinear(x, u, P, dx, j, d, FYF, FYR, inv_v, w_dyn, a_t)
    else:
        # lateral (5.12 with ar = v (dbeta/dt + dpsi/dt), 5.16) and yaw (5.13)
        beta_dot = 0.0
        yaw_acc = 0.0
        if w_dyn > 0.0:
            beta_dot = (FYF + FYR + u[U_FY_AERO, j] - m * a_t * beta) * P[P_INV_MASS, j] \
                * inv_v - yaw_rate
            yaw_acc = (FYF * lF - FYR * lR + u[U_MZ_AERO, j]) * P[P_INV_YAW_INERTIA, j]
        beta_dot, yaw_acc = _kinematic_blend(x, u, P, j, d, v, w_dyn, beta_dot, yaw_acc)
        if tyre != 0.0:
            for i in range(NX_LINEAR, NX_RK):
                dx[i, j] = 0.0
    # course angle psi + beta: cos/sin by angle addition from course0 (series exact to rounding
    # for |delta| < 0.01 rad, i.e. within one RK4 step), so a step needs one cos/sin pair
    delta = x[X_YAW, j] + beta - course0
    d2 = delta * delta
    cos_d = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)))
    sin_d = delta * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))))
    dx[X_POS_X, j] = v * (cos0 * cos_d - sin0 * sin_d)
    dx[X_POS_Y, j] = v * (sin0 * cos_d + cos0 * sin_d)
    dx[X_YAW, j] = yaw_rate
    dx[X_SPEED, j] = a_t
    dx[X_SIDESLIP, j] = beta_dot
    dx[X_YAW_RATE, j] = yaw_acc
    # tyre lag: dF/dt = v / sigma (C alpha - F), C alpha blended with the kinematic forces
    if not nonlinear:
        dx[X_FY_FRONT, j] = 0.0
        dx[X_FY_REAR, j] = 0.0
    if not nonlinear and P[P_SIGMA, j] > 0.0:
        k = v * P[P_INV_SIGMA, j]
        alpha_f = d - beta - lF * yaw_rate * inv_v                     # 5.8
        alpha_r = u[U_REAR_STEER, j] - beta + lR * yaw_rate * inv_v    # 5.9
        turn_force = m * v * yaw_rate * P[P_INV_WHEELBASE, j]
        dx[X_FY_REAR, j] = k * (w_dyn * P[P_CR_TYRE, j] * alpha_r
                                + (1.0 - w_dyn) * turn_force * lF - FYR)
        if not (level == 0.0 and u[U_MODE, j] == MODE_TORQUE and abs(sw) < P[P_SW_LOCK, j]):
            # (else the held torque fixes FYF, 5.21 and 5.22)
            dx[X_FY_FRONT, j] = k * (w_dyn * P[P_CF, j] * alpha_f
                                     + (1.0 - w_dyn) * turn_force * lR - FYF)
    # steering system
    dx[X_SW_ANGLE, j] = x[X_SW_RATE, j] if (level > 0.0 or u[U_MODE, j] == MODE_ANGLE) else 0.0
    dx[X_SW_RATE, j] = 0.0
    dx[X_RACK_ANGLE, j] = 0.0
    dx[X_RACK_RATE, j] = 0.0
    dx[X_Z_COLUMN, j] = 0.0
    dx[X_Z_RACK, j] = 0.0
    dx[X_DIVERGED, j] = 0.0
    if level > 0.0:
        iS = P[P_RATIO, j]
        sw_rate, rack_rate = x[X_SW_RATE, j], x[X_RACK_RATE, j]
        F_column = 0.0
        F_rack = 0.0
        if level == 2.0:
            F_column = _friction(x[X_Z_COLUMN, j], sw_rate, P[P_SIGMA0_COLUMN, j],
                                 P[P_Z_COLUMN, j], P[P_INV_Z_COLUMN, j], P[P_SIGMA1_COLUMN, j])
            F_rack = _friction(x[X_Z_RACK, j], rack_rate, P[P_SIGMA0_RACK, j], P[P_Z_RACK, j],
                               P[P_INV_Z_RACK, j], P[P_SIGMA1_RACK, j])
            dx[X_Z_COLUMN, j] = _friction_rate(x[X_Z_COLUMN, j], sw_rate, P[P_INV_Z_COLUMN, j])
            dx[X_Z_RACK, j] = _friction_rate(x[X_Z_RACK, j], rack_rate, P[P_INV_Z_RACK, j])
        if u[U_MODE, j] == MODE_TORQUE:
            M_wheel = MH - MT
            if ext != 0.0 and P[P_SBW_ON, j] != 0.0:
                M_wheel += x[X_FEEDBACK_TORQUE, j]       # steer-by-wire feedback torque
            dx[X_SW_RATE, j] = (M_wheel - P[P_DH, j] * sw_rate - F_column) * P[P_INV_JH, j]
        # steering lock: the rack's end stop at +-max_wheel_angle / iS (damped while pressing in)
        rack_lock = P[P_SW_LOCK, j] * P[P_INV_RATIO, j]
        excess = x[X_RACK_ANGLE, j] - min(max(x[X_RACK_ANGLE, j], -rack_lock), rack_lock)
        F_stop = P[P_K_STOP, j] * excess
        if excess * rack_rate > 0.0:
            F_stop += P[P_C_STOP, j] * rack_rate
        dx[X_RACK_ANGLE, j] = rack_rate
        # the EPS motor torque (held over the step, 0 when unused) about the steering axes
        drive = iS * (MT + MA) + P[P_EPS_GAIN, j] * x[X_MOTOR_TORQUE, j]
        if ext != 0.0 and P[P_SBW_ON, j] != 0.0:
            drive += _rack_actuator(x, P, j, MS)                 # MT = MA = 0 (steer-by-wire)
        dx[X_RACK_RATE, j] = (drive - MS - P[P_DR, j] * rack_rate - F_rack - F_stop) \
            * P[P_INV_JR, j]
    return a_t


@numba.njit(**_LANE)
def _rack_actuator(x, P, j, MS):
    """Steer-by-wire rack actuator torque about the steering axes (steer_by_wire.py)."""
    return _sbw.rack_actuator_torque(x[X_RACK_REF, j], x[X_RACK_ANGLE, j], x[X_RACK_RATE, j], MS,
                                     P[P_INV_CR_AXLE, j], P[P_DR, j], P[P_RACK_K, j],
                                     P[P_RACK_C, j], P[P_RACK_FMAX, j])


@numba.njit(**_LANE)
def _course_fixup(x, dx, j, course0, cos0, sin0):
    """Exact position rates of lane j where the course angle is 0.01 rad or more from course0."""
    delta = x[X_YAW, j] + x[X_SIDESLIP, j] - course0
    if abs(delta) >= 0.01:
        cos_d, sin_d = math.cos(delta), math.sin(delta)
        v = x[X_SPEED, j]
        dx[X_POS_X, j] = v * (cos0 * cos_d - sin0 * sin_d)
        dx[X_POS_Y, j] = v * (sin0 * cos_d + cos0 * sin_d)


@numba.njit(**_LANE)
def _derivatives_at_rest(x, u, P, dx, j, level):
    """_derivatives of lane j on its own, outside an RK4 step: course0 is the lane's course
    angle, so the series is exact (delta = 0) and no fix-up is needed."""
    course = x[X_YAW, j] + x[X_SIDESLIP, j]
    cos0, sin0 = _cos_sin(course)
    return _derivatives(x, u, P, dx, j, level, 0.0 if P[P_TYRE_MODEL, j] == 0.0 else 1.0, -1.0,
                        course, cos0, sin0)


@numba.njit(**_LOOP)
def _evaluate(x, u, P, dx, aux, lanes, level, tyre, ext):
    """One RK4 stage: dx = f(x, u) in every lane (aux rows: course0, cos0, sin0)."""
    for j in range(lanes):
        _derivatives(x, u, P, dx, j, P[P_LEVEL, j] if level < 0.0 else level, tyre, ext,
                     aux[0, j], aux[1, j], aux[2, j])
    for j in range(lanes):
        _course_fixup(x, dx, j, aux[0, j], aux[1, j], aux[2, j])


@numba.njit(**_LOOP)
def _step_lanes(x, u, P, k1, k2, k3, k4, xt, aux, h, lanes, level, tyre, ext):
    """Advance every lane of x by one step h under inputs u held constant (RK4).

    level: the steering level of every lane (P_LEVEL), or -1.0 to read it per lane; run_batch
    passes a constant for blocks of one level, so the other levels' code drops out.
    tyre: 0.0 if every lane's tyres are linear (their code only, on the NX_LINEAR states), 1.0
    if none are, -1.0 to read the tyre model per lane (P_TYRE_MODEL).
    ext: 0.0 if no lane runs steer-by-wire or a hands-on driver, -1.0 to read it per lane."""
    nx = NX_LINEAR if tyre == 0.0 else NX_RK
    for j in range(lanes):
        if x[X_DIVERGED, j] == 0.0 and (u[U_EPS_MOTOR_TORQUE, j] != 0.0
                                        or x[X_MOTOR_SETTLED, j] == 0.0):
            # the EPS motor's torque for this step (vehicle_sim/steering/eps.py)
            _eps.actuator_update(x, j, u[U_EPS_MOTOR_TORQUE, j], X_MOTOR_TORQUE, X_MOTOR_DELAY,
                                 X_MOTOR_SETTLED, P[P_EPS_DEAD, j], P[P_EPS_MAX, j],
                                 P[P_EPS_LAG, j], P[P_EPS_STEP, j])
        xt[X_MOTOR_TORQUE, j] = x[X_MOTOR_TORQUE, j]          # held in the RK4 stages
        if x[X_DIVERGED, j] == 0.0 and (u[U_RW_ANGLE_CMD, j] != 0.0
                                        or x[X_RACK_REF_SETTLED, j] == 0.0):
            # steer-by-wire rack reference: dead time, lock, rate limit (no lag)
            _eps.actuator_update(x, j, u[U_RW_ANGLE_CMD, j], X_RACK_REF, X_RACK_REF_DELAY,
                                 X_RACK_REF_SETTLED, P[P_RACK_DEAD, j], P[P_RACK_REF_MAX, j], 1.0,
                                 P[P_RACK_REF_STEP, j])
        if x[X_DIVERGED, j] == 0.0 and (u[U_FEEDBACK_TORQUE, j] != 0.0
                                        or x[X_FEEDBACK_SETTLED, j] == 0.0):
            _eps.actuator_update(x, j, u[U_FEEDBACK_TORQUE, j], X_FEEDBACK_TORQUE,
                                 X_FEEDBACK_DELAY, X_FEEDBACK_SETTLED, P[P_FB_DEAD, j],
                                 P[P_FB_MAX, j], P[P_FB_LAG, j], P[P_FB_STEP, j])
        xt[X_RACK_REF, j] = x[X_RACK_REF, j]
        xt[X_FEEDBACK_TORQUE, j] = x[X_FEEDBACK_TORQUE, j]
        if x[X_DIVERGED, j] == 0.0 and u[U_MODE, j] == MODE_ANGLE:
            # the wheel reaches the commanded angle (or what the rate limit allows of it) at the
            # end of the step, at constant rate; aux[5] keeps that target for the commit
            aux[5, j] = _wheel_target(u[U_SW_ANGLE, j], x[X_SW_ANGLE, j], h, P[P_MAX_SW_RATE, j])
            x[X_SW_RATE, j] = (aux[5, j] - x[X_SW_ANGLE, j]) / h
        elif u[U_MODE, j] == MODE_ANGLE:
            aux[5, j] = _wheel_target(u[U_SW_ANGLE, j], x[X_SW_ANGLE, j], h, P[P_MAX_SW_RATE, j])
        course = x[X_YAW, j] + x[X_SIDESLIP, j]
        aux[0, j] = course
        aux[1, j], aux[2, j] = _cos_sin(course)
    _evaluate(x, u, P, k1, aux, lanes, level, tyre, ext)
    for i in range(nx):
        for j in range(lanes):
            xt[i, j] = x[i, j] + 0.5 * h * k1[i, j]
    _evaluate(xt, u, P, k2, aux, lanes, level, tyre, ext)
    for i in range(nx):
        for j in range(lanes):
            xt[i, j] = x[i, j] + 0.5 * h * k2[i, j]
    _evaluate(xt, u, P, k3, aux, lanes, level, tyre, ext)
    for i in range(nx):
        for j in range(lanes):
            xt[i, j] = x[i, j] + h * k3[i, j]
    _evaluate(xt, u, P, k4, aux, lanes, level, tyre, ext)
    # the new state, in xt until it is committed
    for i in range(nx):
        for j in range(lanes):
            xt[i, j] = x[i, j] + h / 6.0 * (k1[i, j] + 2.0 * k2[i, j] + 2.0 * k3[i, j] + k4[i, j])
    for j in range(lanes):
        if u[U_MODE, j] == MODE_ANGLE:
            xt[X_SW_ANGLE, j] = aux[5, j]
        if xt[X_SPEED, j] < 0.0:
            xt[X_SPEED, j] = 0.0
    if level < 0.0 or level == 2.0:
        for j in range(lanes):
            if P[P_LEVEL, j] == 2.0:
                # pre-sliding deflections from the step's displacements, exactly
                xt[X_Z_COLUMN, j] = _presliding_update(x[X_Z_COLUMN, j],
                                                       xt[X_SW_ANGLE, j] - x[X_SW_ANGLE, j],
                                                       P[P_Z_COLUMN, j], P[P_INV_Z_COLUMN, j])
                xt[X_Z_RACK, j] = _presliding_update(x[X_Z_RACK, j],
                                                     xt[X_RACK_ANGLE, j] - x[X_RACK_ANGLE, j],
                                                     P[P_Z_RACK, j], P[P_INV_Z_RACK, j])
    if level < 0.0 or level == 0.0:
        for j in range(lanes):
            if P[P_LEVEL, j] == 0.0:
                # quasi-static steering: keep the algebraic angles in the state for outputs and
                # restarts
                d, FYF, FYR, MS, MT, MA, MH, inv_v, w_dyn, sw = _forces(xt, u, P, j, 0.0, 0.0,
                                                                        0.0)
                xt[X_RACK_ANGLE, j] = d + MS * P[P_INV_CR_AXLE, j]
                if u[U_MODE, j] != MODE_ANGLE:
                    xt[X_SW_ANGLE, j] = sw                                   # 5.26
                    xt[X_SW_RATE, j] = 0.0       # quasi-static; outputs() differentiates 5.26
                    if P[P_SIGMA, j] > 0.0 and abs(sw) < P[P_SW_LOCK, j]:
                        # the torque fixes the front force (5.21, 5.22): keep the lag state on
                        # it, so a switch to angle mode starts from the force the car has
                        xt[X_FY_FRONT, j] = FYF
    # commit, unless the lane had diverged before (its state is held); a lane whose states leave
    # the model's range (or are not finite: set to 0) is marked diverged
    for j in range(lanes):
        beta_limit, yaw_rate_limit = DIVERGED_SIDESLIP, DIVERGED_YAW_RATE
        if tyre > 0.0 or (tyre < 0.0 and P[P_TYRE_MODEL, j] != 0.0):
            # nonlinear tyres: valid at any sideslip (wrapped to [-pi, pi]), so a car spins
            beta = xt[X_SIDESLIP, j]
            xt[X_SIDESLIP, j] = beta - 2.0 * math.pi * math.floor((beta + math.pi)
                                                                  / (2.0 * math.pi))
            beta_limit, yaw_rate_limit = math.inf, NONLINEAR_DIVERGED_YAW_RATE
        ok = (abs(xt[X_SIDESLIP, j]) <= beta_limit
              and abs(xt[X_YAW_RATE, j]) <= yaw_rate_limit
              and abs(xt[X_SW_ANGLE, j]) <= DIVERGED_SW_ANGLE
              and abs(xt[X_RACK_ANGLE, j]) <= 1.0)
        aux[3, j] = 1.0 if ok else 0.0
        aux[4, j] = x[X_DIVERGED, j]
    for i in range(nx):
        for j in range(lanes):
            value = xt[i, j]
            finite = math.isfinite(value)
            if not finite:
                aux[3, j] = 0.0
            if aux[4, j] == 0.0:
                x[i, j] = value if finite else 0.0
    for j in range(lanes):
        if aux[4, j] == 0.0 and aux[3, j] == 0.0:
            x[X_DIVERGED, j] = 1.0


# lane buffer rows: x, u, P, then k1..k4 (the NX_RK integrated states) and the RK4 stage state
# xt, then aux (course0, cos0, sin0, the new state's ok flag, diverged before the step, the
# angle-mode wheel target)
L_K = NX + NU + NP
L_XT = L_K + 4 * NX_RK
L_ROWS = L_XT + NX + 6


@numba.njit(**_LOOP)
def _lane_views(S):
    """x, u, P, k1, k2, k3, k4, xt, aux: the rows of a lane buffer (see L_ROWS)."""
    return (S[0:NX], S[NX:NX + NU], S[NX + NU:NX + NU + NP],
            S[L_K:L_K + NX_RK], S[L_K + NX_RK:L_K + 2 * NX_RK],
            S[L_K + 2 * NX_RK:L_K + 3 * NX_RK], S[L_K + 3 * NX_RK:L_XT], S[L_XT:L_XT + NX],
            S[L_XT + NX:L_ROWS])


@numba.njit(**_LOOP)
def _column(a):
    """A copy of vector a as a one-lane (len, 1) array."""
    c = np.empty((a.shape[0], 1))
    for i in range(a.shape[0]):
        c[i, 0] = a[i]
    return c


@numba.njit(**_NJIT)
def derivatives(x, u, P, dx):
    """dx/dt for state x under inputs u; fills dx and returns the longitudinal acceleration."""
    _check_vectors(x, u, P)
    if dx.shape[0] != NX:
        raise ValueError('model: derivative vector must have NX entries')
    xs, us, Ps, dxs = _column(x), _column(u), _column(P), np.zeros((NX, 1))
    a_t = _derivatives_at_rest(xs, us, Ps, dxs, 0, P[P_LEVEL])      # (discrete states: 0)
    for i in range(NX):
        dx[i] = dxs[i, 0]
    return a_t


@numba.njit(**_NJIT)
def step(x, u, P, h):
    """Advance state x in place by one step h under inputs u held constant (RK4)."""
    _check_vectors(x, u, P)
    run(x, u.reshape((1, NU)), P, h, 1, np.empty((0, NY)), 1)


@numba.njit(**_NJIT)
def run(x, U, P, h, n_steps, Y, decimation):
    """Advance x in place n_steps times; U is (n_steps, NU) or (1, NU) for constant inputs.

    Writes outputs after every `decimation`-th step into Y (rows as needed; pass an empty
    (0, NY) array to skip outputs). Returns the number of rows written.
    """
    if U.shape[0] == 0 or (U.shape[0] != 1 and U.shape[0] < n_steps):
        raise ValueError('model.run: U needs one row per step (or a single row)')
    _check_vectors(x, U[0], P)
    if Y.shape[0] > 0 and (Y.shape[1] != NY or decimation < 1):
        raise ValueError('model.run: Y must be (rows, NY) and decimation >= 1')
    rows = 0
    S_owner = np.empty((L_ROWS, 1))
    y_owner = np.empty(NY)
    # unowned views in the loop (see _unowned); the arguments are owned by the caller, the two
    # buffers are kept alive by their use after the loop
    x, U, P, Y = _unowned(x), _unowned(U), _unowned(P), _unowned(Y)
    S, y = _unowned(S_owner), _unowned(y_owner)
    xs, us, Ps, k1, k2, k3, k4, xt, aux = _lane_views(S)
    for i in range(NX):
        xs[i, 0] = x[i]
    for i in range(NP):
        Ps[i, 0] = P[i]
    linear = P[P_TYRE_MODEL] == 0.0
    # issue 12's steer-by-wire and hands-on driver code only where they are on
    plain = P[P_SBW_ON] == 0.0 and P[P_DRIVER_ON] == 0.0
    for k in range(n_steps):
        if k == 0 or U.shape[0] > 1:
            for i in range(NU):
                us[i, 0] = U[k, i]
        # the tyre model as a constant: the linear car runs exactly its own code
        if linear and plain:
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, 1, -1.0, 0.0, 0.0)
        elif linear:
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, 1, -1.0, 0.0, -1.0)
        else:
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, 1, -1.0, 1.0, -1.0)
        if Y.shape[0] > 0 and (k + 1) % decimation == 0 and rows < Y.shape[0]:
            _outputs(xs, us, Ps, y)
            Y[rows, :] = y
            rows += 1
    for i in range(NX):
        x[i] = xs[i, 0]
    y_owner[0] = S_owner[0, 0]
    return rows


@numba.njit(**_LOOP)
def _advance_block(S, h, n_steps):
    """Advance the BLOCK lanes of lane buffer S (L_ROWS, BLOCK) by n_steps under their inputs.

    A block of one steering level runs code for that level only (the commonest case); a block
    with linear tyres only, the linear tyre's code on its states only. Inlined by numba into
    run_batch and run_batch_outputs: there S's shape is the constant of its np.empty, which
    LLVM needs to vectorise the lanes (as a compiled function of its own, with S's shape a
    run-time value, run_batch ran 3.7 times slower)."""
    xs, us, Ps, k1, k2, k3, k4, xt, aux = _lane_views(S)
    level = Ps[P_LEVEL, 0]
    n_linear = 0
    n_ext = 0
    for j in range(BLOCK):
        if Ps[P_LEVEL, j] != level:
            level = -1.0
        if Ps[P_TYRE_MODEL, j] == 0.0:
            n_linear += 1
        if Ps[P_SBW_ON, j] != 0.0 or Ps[P_DRIVER_ON, j] != 0.0:
            n_ext += 1
    if n_ext > 0:
        # steer-by-wire or a hands-on driver in the block (issue 12): everything per lane
        for _ in range(n_steps):
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, BLOCK, -1.0, -1.0, -1.0)
    elif n_linear == 0 and level == 2.0:
        for _ in range(n_steps):
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, BLOCK, 2.0, 1.0, 0.0)
    elif n_linear == 0 and level == 1.0:
        for _ in range(n_steps):
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, BLOCK, 1.0, 1.0, 0.0)
    elif n_linear < BLOCK:
        for _ in range(n_steps):
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, BLOCK, -1.0, -1.0, 0.0)
    elif level == 0.0:
        for _ in range(n_steps):
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, BLOCK, 0.0, 0.0, 0.0)
    elif level == 1.0:
        for _ in range(n_steps):
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, BLOCK, 1.0, 0.0, 0.0)
    elif level == 2.0:
        for _ in range(n_steps):
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, BLOCK, 2.0, 0.0, 0.0)
    else:
        for _ in range(n_steps):
            _step_lanes(xs, us, Ps, k1, k2, k3, k4, xt, aux, h, BLOCK, -1.0, 0.0, 0.0)


@numba.njit(**_LOOP)
def _load_block(S, X, U, P, j0, lanes):
    """Copy vehicles j0 .. j0 + lanes - 1 into the lanes of S; the block's last lanes, where
    there are fewer than BLOCK vehicles, repeat its first vehicle (their results are dropped)."""
    xs, us, Ps = S[0:NX], S[NX:NX + NU], S[NX + NU:NX + NU + NP]
    for j in range(BLOCK):
        src = j0 + j if j < lanes else j0
        for i in range(NX):
            xs[i, j] = X[src, i]
        for i in range(NU):
            us[i, j] = U[src, i]
        for i in range(NP):
            Ps[i, j] = P[src, i]


@numba.njit(**_LOOP)
def _store_block(S, X, j0, lanes):
    """Copy the states of the block's vehicles back into X."""
    for j in range(lanes):
        for i in range(NX):
            X[j0 + j, i] = S[i, j]


@numba.njit(cache=True, parallel=True, error_model='numpy')
def run_batch(X, U, P, h, n_steps):
    """Advance N vehicles X (N, NX) in place by n_steps, inputs U (N, NU), parameters P (N, NP).

    The vehicles run in blocks of BLOCK lanes (both cores share the blocks); a block's last
    lanes, where N is not a multiple of BLOCK, repeat its first vehicle and are discarded."""
    if X.shape[1] != NX or U.shape[1] != NU or P.shape[1] != NP or U.shape[0] != X.shape[0] \
            or P.shape[0] != X.shape[0]:
        raise ValueError('model.run_batch: X, U, P must be (N, NX), (N, NU), (N, NP)')
    n = X.shape[0]
    X, U, P = _unowned(X), _unowned(U), _unowned(P)        # see _unowned; caller owns them
    for b in numba.prange((n + BLOCK - 1) // BLOCK):
        j0 = b * BLOCK
        lanes = min(BLOCK, n - j0)
        S_owner = np.empty((L_ROWS, BLOCK))
        S = _unowned(S_owner)
        _load_block(S, X, U, P, j0, lanes)
        _advance_block(S, h, n_steps)
        _store_block(S, X, j0, lanes)
        S_owner[0, 0] = 0.0                                 # keeps the buffer alive to here


# the outputs _outputs() copies from a state (-1: computed); the steering-wheel angle and rate
# are computed at the analytic level in torque mode (5.26), where run_batch_outputs computes them
_OUTPUT_STATE = np.full(NY, -1, dtype=np.int64)
for _y, _x in ((Y_YAW_RATE, X_YAW_RATE), (Y_SIDESLIP, X_SIDESLIP), (Y_SW_ANGLE, X_SW_ANGLE),
               (Y_SW_RATE, X_SW_RATE), (Y_SPEED, X_SPEED), (Y_POS_X, X_POS_X),
               (Y_POS_Y, X_POS_Y), (Y_YAW, X_YAW)):
    _OUTPUT_STATE[_y] = _x
del _y, _x


@numba.njit(cache=True, parallel=True, error_model='numpy')
def run_batch_outputs(X, U, P, h, n_steps, Y, decimation, outputs, commands, commanded):
    """run_batch that records outputs as run does for one car, and takes commands per step.

    X (N, NX), U (N, NU), P (N, NP) as in run_batch (X advanced in place, U not changed).
    Outputs: after every `decimation`-th step, output outputs[i] (a Y_* index) of vehicle j goes
    to Y[j, row, i], for as many rows as Y (N, rows, len(outputs)) has (an empty outputs array
    or rows = 0 records nothing). Returns the number of rows written: min(n_steps //
    decimation, rows).
    Commands: step k runs with U[j, commanded[i]] replaced by commands[k, i] in every vehicle
    (commands (n_steps, len(commanded)), shared by all vehicles: a manoeuvre's steering profile
    over cars that differ in speed and parameters); an empty `commanded` holds U over the call.
    Per vehicle the states and every row of Y equal, bit for bit, those of a single
    run(x, U_j, p, h, n_steps, Y_j, decimation) with U_j its inputs per step: each block keeps
    its lanes in its buffer over the whole call and records from there."""
    if X.shape[1] != NX or U.shape[1] != NU or P.shape[1] != NP or U.shape[0] != X.shape[0] \
            or P.shape[0] != X.shape[0]:
        raise ValueError('model.run_batch_outputs: X, U, P must be (N, NX), (N, NU), (N, NP)')
    n, n_out = X.shape[0], outputs.shape[0]
    if Y.shape[0] != n or Y.shape[2] != n_out or decimation < 1:
        raise ValueError('model.run_batch_outputs: Y must be (N, rows, len(outputs)) and '
                         'decimation >= 1')
    for i in range(n_out):
        if outputs[i] < 0 or outputs[i] >= NY:
            raise ValueError('model.run_batch_outputs: outputs must be Y_* indices (0 .. NY-1)')
    n_cmd = commanded.shape[0]
    if n_cmd > 0 and (commands.shape[1] != n_cmd or commands.shape[0] < n_steps):
        raise ValueError('model.run_batch_outputs: commands must be (n_steps, len(commanded))')
    for i in range(n_cmd):
        if commanded[i] < 0 or commanded[i] >= NU:
            raise ValueError('model.run_batch_outputs: commanded must be U_* indices (0 .. NU-1)')
    rows = min(n_steps // decimation, Y.shape[1]) if n_out > 0 else 0
    # outputs that are states are copied from the lanes (the full outputs cost about as much as
    # 2 steps of a car: at every 10th step, 13 % of the run)
    direct = True
    for i in range(n_out):
        if _OUTPUT_STATE[outputs[i]] < 0:
            direct = False
    X, U, P, Y = _unowned(X), _unowned(U), _unowned(P), _unowned(Y)
    outputs, commands, commanded = _unowned(outputs), _unowned(commands), _unowned(commanded)
    for b in numba.prange((n + BLOCK - 1) // BLOCK):
        j0 = b * BLOCK
        lanes = min(BLOCK, n - j0)
        S_owner = np.empty((L_ROWS, BLOCK))
        y_owner = np.empty(NY)
        S, y = _unowned(S_owner), _unowned(y_owner)
        _load_block(S, X, U, P, j0, lanes)
        xs, us, Ps = S[0:NX], S[NX:NX + NU], S[NX + NU:NX + NU + NP]
        k, row = 0, 0
        while k < n_steps:
            # run to the next recording or the next change of the commands, whichever is first
            stop = (k // decimation + 1) * decimation if row < rows else n_steps
            stop = min(stop, n_steps)
            m = 1
            if n_cmd > 0:
                for i in range(n_cmd):
                    for j in range(BLOCK):
                        us[commanded[i], j] = commands[k, i]
                same = True
                while same and k + m < stop:
                    for i in range(n_cmd):
                        if commands[k + m, i] != commands[k, i]:
                            same = False
                    if same:
                        m += 1
            else:
                m = stop - k
            _advance_block(S, h, m)
            k += m
            if row < rows and k % decimation == 0:
                for j in range(lanes):
                    if direct and not (Ps[P_LEVEL, j] == 0.0 and us[U_MODE, j] == MODE_TORQUE):
                        for i in range(n_out):
                            Y[j0 + j, row, i] = xs[_OUTPUT_STATE[outputs[i]], j]
                    else:
                        _outputs(xs[:, j:j + 1], us[:, j:j + 1], Ps[:, j:j + 1], y)
                        for i in range(n_out):
                            Y[j0 + j, row, i] = y[outputs[i]]
                row += 1
        _store_block(S, X, j0, lanes)
        S_owner[0, 0] = 0.0                                 # keeps the buffers alive to here
        y_owner[0] = 0.0
    return rows


@numba.njit(**_LOOP)
def _outputs(x, u, P, y):
    """outputs() of the one-lane state x (NX, 1) under u (NU, 1), parameters P (NP, 1)."""
    level, tyre = P[P_LEVEL, 0], P[P_TYRE_MODEL, 0]
    d, FYF, FYR, MS, MT, MA, MH, inv_v, w_dyn, sw = _forces(x, u, P, 0, level, tyre, -1.0)
    dx = np.zeros((NX, 1))
    a_t = _derivatives_at_rest(x, u, P, dx, 0, level)
    v = x[X_SPEED, 0]
    lF, lR = P[P_LF, 0], P[P_LR, 0]
    beta, yaw_rate = x[X_SIDESLIP, 0], x[X_YAW_RATE, 0]
    y[Y_YAW_RATE] = yaw_rate
    y[Y_SIDESLIP] = beta
    y[Y_LAT_ACC] = a_t * beta + v * (dx[X_SIDESLIP, 0] + yaw_rate)    # 5.12, 5.16
    y[Y_SW_ANGLE] = x[X_SW_ANGLE, 0]
    y[Y_SW_RATE] = x[X_SW_RATE, 0]
    y[Y_SW_TORQUE] = MH
    y[Y_RW_ANGLE] = d
    # road-wheel rate (and at the analytic level in torque mode the steering-wheel rate): the
    # algebraic angles differentiated along the motion, a central difference over +-1 us (exact
    # to rounding where the relations are linear)
    xp = x + RATE_DIFFERENCE_STEP * dx
    xm = x - RATE_DIFFERENCE_STEP * dx
    fp = _forces(xp, u, P, 0, level, tyre, -1.0)
    fm = _forces(xm, u, P, 0, level, tyre, -1.0)
    y[Y_RW_RATE] = (fp[0] - fm[0]) / (2.0 * RATE_DIFFERENCE_STEP)
    if level == 0.0 and u[U_MODE, 0] == MODE_TORQUE:
        y[Y_SW_ANGLE] = sw
        y[Y_SW_RATE] = (fp[9] - fm[9]) / (2.0 * RATE_DIFFERENCE_STEP)
    if tyre != 0.0:
        # without small angles: the CG's acceleration in the body frame (what an IMU measures)
        cos_b, sin_b = math.cos(beta), math.sin(beta)
        a_path = v * (dx[X_SIDESLIP, 0] + yaw_rate)
        y[Y_LAT_ACC] = a_t * sin_b + a_path * cos_b
        a_t = a_t * cos_b - a_path * sin_b
    y[Y_ALIGNING_TORQUE] = MS
    y[Y_TORSION_BAR_TORQUE] = MT
    y[Y_ASSIST_TORQUE] = MA
    y[Y_FY_FRONT] = FYF
    y[Y_FY_REAR] = FYR
    y[Y_SLIP_FRONT] = d - beta - lF * yaw_rate * inv_v
    y[Y_SLIP_REAR] = u[U_REAR_STEER, 0] - beta + lR * yaw_rate * inv_v
    if tyre != 0.0:
        # the slip angles the tyres see (after relaxation)
        y[Y_SLIP_FRONT], y[Y_SLIP_REAR] = x[X_SLIP_FRONT_LAG, 0], x[X_SLIP_REAR_LAG, 0]
    y[Y_SPEED] = v
    y[Y_LON_ACC] = a_t
    y[Y_POS_X] = x[X_POS_X, 0]
    y[Y_POS_Y] = x[X_POS_Y, 0]
    y[Y_YAW] = x[X_YAW, 0]
    y[Y_YAW_ACC] = dx[X_YAW_RATE, 0]
    # the EPS controller's signals (issue 12): at the analytic level the algebraic angles'
    # rates by the same central difference as the road-wheel rate
    iS, c_R = P[P_RATIO, 0], P[P_RACK_TRAVEL, 0]
    rack = x[X_RACK_ANGLE, 0]
    if level == 0.0:
        twist = MT / P[P_CT, 0]                                         # 5.23
        twist_rate = (fp[4] - fm[4]) / (2.0 * RATE_DIFFERENCE_STEP * P[P_CT, 0])
        rack_rate = y[Y_RW_RATE] + (fp[3] - fm[3]) / (2.0 * RATE_DIFFERENCE_STEP) \
            * P[P_INV_CR_AXLE, 0]                                       # 5.24: d* = d + MS/CR
    else:
        twist = y[Y_SW_ANGLE] - iS * rack                               # 5.23
        rack_rate = x[X_RACK_RATE, 0]
        twist_rate = x[X_SW_RATE, 0] - iS * rack_rate
    y[Y_RACK_ACTUATOR_FORCE] = 0.0
    if P[P_SBW_ON, 0] != 0.0:
        twist = 0.0                                   # steer-by-wire: no torsion-bar path
        twist_rate = 0.0
        y[Y_RACK_ACTUATOR_FORCE] = _rack_actuator(x, P, 0, MS) / c_R
    y[Y_RW_ANGLE_REF] = x[X_RACK_REF, 0]
    y[Y_FEEDBACK_TORQUE] = x[X_FEEDBACK_TORQUE, 0]
    y[Y_MOTOR_TORQUE] = x[X_MOTOR_TORQUE, 0]
    y[Y_MOTOR_ANGLE] = P[P_EPS_GAIN, 0] * rack
    y[Y_MOTOR_RATE] = P[P_EPS_GAIN, 0] * rack_rate
    y[Y_TWIST] = twist
    y[Y_TWIST_RATE] = twist_rate
    y[Y_RACK_TRAVEL] = c_R * rack
    y[Y_RACK_VELOCITY] = c_R * rack_rate
    y[Y_RACK_FORCE] = MS / c_R                                          # 5.24: CR (d* - d) / c_R
    status = 0
    m, CRt, CF = P[P_MASS, 0], P[P_CR_TYRE, 0], P[P_CF, 0]
    Cfe = 1.0 / (1.0 / CF + P[P_TRAIL, 0] / P[P_CS, 0])              # 5.28
    l = lF + lR
    K = m * (CRt * lR - Cfe * lF) / (Cfe * CRt * l * l)                # 5.42
    if K < 0.0 and v * v * (-K) >= 1.0:
        status |= STATUS_ABOVE_CRITICAL_SPEED
    if x[X_DIVERGED, 0] != 0.0:
        status |= STATUS_DIVERGED
    if abs(y[Y_LAT_ACC]) > LINEAR_RANGE_LAT_ACC:
        status |= STATUS_BEYOND_LINEAR_RANGE
    if v < P[P_V_KIN, 0]:
        status |= STATUS_LOW_SPEED
    if tyre != 0.0:
        if abs(beta) > SPIN_SIDESLIP:
            status |= STATUS_SPINNING
        if tyre == tyres.MODEL_MAGIC_FORMULA:
            ay = x[X_LAT_ACC_LAG, 0]
            for Fz, dFz in ((P[P_FZ_F, 0], P[P_LLT_F, 0] * ay), (P[P_FZ_R, 0], P[P_LLT_R, 0] * ay)):
                if abs(dFz) >= 0.5 * Fz:
                    status |= STATUS_WHEEL_LIFT
    y[Y_STATUS] = status


@numba.njit(**_NJIT)
def outputs(x, u, P, y):
    """Fill y (NY) with the outputs of state x under inputs u (see OUTPUT_NAMES, SI units)."""
    if y.shape[0] != NY:
        raise ValueError('model.outputs: output vector must have NY entries')
    _check_vectors(x, u, P)
    _outputs(_column(x), _column(u), _column(P), y)


class Simulator:
    """One vehicle, stepped at a fixed rate: the object the node and offline tools drive.

    >>> sim = Simulator(params.load('config/default.yaml'))
    >>> sim.set_inputs(steering_wheel_angle=0.1)
    >>> sim.advance(1000)       # one second
    >>> sim.output('yaw_rate')
    """

    def __init__(self, params: Params):
        self.params = params
        self.P = pack(params)
        self.h = 1.0 / params.simulation.physics_rate_hz
        self.reset()

    def reset(self, speed: float | None = None) -> None:
        self.x = initial_state(self.params, speed)
        self.u = inputs(speed=self.x[X_SPEED])
        self.step_index = 0
        self._y = np.empty(NY)
        self._no_rows = np.empty((0, NY))

    def set_params(self, params: Params) -> None:
        """New parameters from the next step on; the state is kept (the rate too)."""
        self.params = params
        self.P = pack(params)

    def set_inputs(self, **kw: float) -> None:
        """Change some inputs: mode, steering_wheel_angle, steering_wheel_torque, speed,
        rear_steer_angle, side_force, yaw_moment, eps_motor_torque, road_wheel_angle,
        feedback_torque. They hold until changed."""
        index = {'mode': U_MODE, 'steering_wheel_angle': U_SW_ANGLE,
                 'steering_wheel_torque': U_SW_TORQUE, 'speed': U_SPEED,
                 'rear_steer_angle': U_REAR_STEER, 'side_force': U_FY_AERO,
                 'yaw_moment': U_MZ_AERO, 'eps_motor_torque': U_EPS_MOTOR_TORQUE,
                 'road_wheel_angle': U_RW_ANGLE_CMD, 'feedback_torque': U_FEEDBACK_TORQUE}
        for key, value in kw.items():
            self.u[index[key]] = value

    def advance(self, n_steps: int = 1) -> None:
        run(self.x, self.u.reshape(1, NU), self.P, self.h, n_steps, self._no_rows, 1)
        self.step_index += n_steps

    @property
    def time(self) -> float:
        return self.step_index * self.h

    def outputs(self) -> np.ndarray:
        outputs(self.x, self.u, self.P, self._y)
        return self._y.copy()

    def output(self, name: str) -> float:
        return float(self.outputs()[OUTPUT_NAMES.index(name)])
