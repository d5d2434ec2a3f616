"""Linear single-track vehicle with steering system: state, inputs, equations, RK4 integrator.

Equation numbers are those of Pfeffer & Braess, "Basics of Lateral Vehicle Dynamics"
(Steering Handbook ch. 5); shared/PHYSICS.md has them cleaned up. Signs: ISO 8855 (x forward,
y left, z up; a left turn has steer angle, yaw rate and lateral acceleration > 0).

The kernels are numba-compiled scalar code over plain float64 arrays, so one step of the
complex steering level costs well under a microsecond and a batch of vehicles runs in parallel.
Arrays are indexed by the constants below (X_* state, U_* input, P_* parameter, Y_* output).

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
NX = 15

# --- inputs (held over a step) ---
U_MODE = 0           # MODE_ANGLE or MODE_TORQUE
U_SW_ANGLE = 1       # rad, steering-wheel angle command (angle mode)
U_SW_TORQUE = 2      # N m, driver torque on the steering wheel (torque mode)
U_SPEED = 3          # m/s, commanded speed
U_REAR_STEER = 4     # rad, rear-axle steer angle dR
U_FY_AERO = 5        # N, aerodynamic side force FYa at the CG (e.g. a crosswind gust)
U_MZ_AERO = 6        # N m, aerodynamic yaw moment MZa
NU = 7
MODE_ANGLE = 0.0
MODE_TORQUE = 1.0

# --- packed parameters ---
(P_MASS, P_YAW_INERTIA, P_LF, P_LR, P_V_KIN, P_TAU_V, P_A_MAX, P_CF, P_CR_TYRE, P_SIGMA,
 P_LEVEL, P_RATIO, P_CT, P_CR_AXLE, P_AS, P_TRAIL, P_JH, P_DH, P_JR, P_DR,
 P_FC_COLUMN, P_Z_COLUMN, P_FC_RACK, P_Z_RACK, P_SIGMA1_COLUMN, P_SIGMA1_RACK,
 P_CS, P_N_BOOST, P_N_BOOST_SPEED, P_SW_LOCK, P_K_STOP, P_C_STOP) = range(32)
P_BOOST_TORQUE = 32
P_BOOST_ASSIST = P_BOOST_TORQUE + MAX_CURVE_POINTS
P_BOOST_SPEED = P_BOOST_ASSIST + MAX_CURVE_POINTS
P_BOOST_FACTOR = P_BOOST_SPEED + MAX_CURVE_POINTS
NP = P_BOOST_FACTOR + MAX_CURVE_POINTS
LEVELS = {'analytic': 0, 'simple': 1, 'complex': 2}

# --- outputs ---
(Y_YAW_RATE, Y_SIDESLIP, Y_LAT_ACC, Y_SW_ANGLE, Y_SW_RATE, Y_SW_TORQUE, Y_RW_ANGLE, Y_RW_RATE,
 Y_ALIGNING_TORQUE, Y_TORSION_BAR_TORQUE, Y_ASSIST_TORQUE, Y_FY_FRONT, Y_FY_REAR, Y_SLIP_FRONT,
 Y_SLIP_REAR, Y_SPEED, Y_LON_ACC, Y_POS_X, Y_POS_Y, Y_YAW, Y_YAW_ACC, Y_STATUS) = range(22)
NY = 22
OUTPUT_NAMES = ('yaw_rate', 'sideslip_angle', 'lateral_acceleration', 'steering_wheel_angle',
                'steering_wheel_rate', 'steering_wheel_torque', 'road_wheel_angle',
                'road_wheel_rate', 'aligning_torque', 'torsion_bar_torque', 'assist_torque',
                'lateral_force_front', 'lateral_force_rear', 'slip_angle_front',
                'slip_angle_rear', 'speed', 'longitudinal_acceleration', 'x', 'y', 'yaw',
                'yaw_acceleration', 'status')
OUTPUT_UNITS = ('rad/s', 'rad', 'm/s^2', 'rad', 'rad/s', 'N m', 'rad', 'rad/s', 'N m', 'N m',
                'N m', 'N', 'N', 'rad', 'rad', 'm/s', 'm/s^2', 'm', 'm', 'rad', 'rad/s^2', '-')

# --- status bits (Y_STATUS) ---
STATUS_ABOVE_CRITICAL_SPEED = 1   # oversteering car above its critical speed (5.42): unstable
STATUS_DIVERGED = 2               # lateral states left the model's range; state held
STATUS_BEYOND_LINEAR_RANGE = 4    # |ay| > 4 m/s^2: the linear model is no longer valid
STATUS_LOW_SPEED = 8              # below vehicle.kinematic_speed: kinematic blend active
STATUS_NAMES = {STATUS_ABOVE_CRITICAL_SPEED: 'above critical speed',
                STATUS_DIVERGED: 'diverged', STATUS_BEYOND_LINEAR_RANGE: 'beyond linear range',
                STATUS_LOW_SPEED: 'low-speed kinematic blend'}

LINEAR_RANGE_LAT_ACC = 4.0        # m/s^2 (chapter: valid up to about 4 m/s^2)
DIVERGED_SIDESLIP = 0.7           # rad: |beta| beyond this ends the run as diverged
DIVERGED_YAW_RATE = 5.0           # rad/s
DIVERGED_SW_ANGLE = 50.0          # rad
KINEMATIC_TIME_CONSTANT = 0.05    # s, how fast beta and yaw rate follow the kinematic model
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
    P[P_MASS], P[P_YAW_INERTIA] = v.mass, v.yaw_inertia
    P[P_LF], P[P_LR] = v.cg_to_front_axle, v.cg_to_rear_axle
    P[P_V_KIN], P[P_TAU_V], P[P_A_MAX] = (v.kinematic_speed, v.speed_time_constant,
                                          v.max_longitudinal_acceleration)
    P[P_CF], P[P_CR_TYRE], P[P_SIGMA] = (t.cornering_stiffness_front,
                                         t.cornering_stiffness_rear, t.relaxation_length)
    P[P_LEVEL] = LEVELS[s.model]
    P[P_RATIO], P[P_CT], P[P_CR_AXLE], P[P_AS] = (s.ratio, s.torsion_bar_stiffness,
                                                 s.axle_stiffness, s.assist_ratio)
    P[P_TRAIL] = s.caster_trail + s.pneumatic_trail
    P[P_JH], P[P_DH], P[P_JR], P[P_DR] = (s.wheel_inertia, s.wheel_damping, s.rack_inertia,
                                         s.rack_damping)
    P[P_FC_COLUMN], P[P_Z_COLUMN] = s.column_friction, s.column_presliding_angle
    P[P_FC_RACK], P[P_Z_RACK] = s.rack_friction, s.rack_presliding_angle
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
    P[P_N_BOOST] = len(s.boost_torque)
    P[P_BOOST_TORQUE:P_BOOST_TORQUE + len(s.boost_torque)] = s.boost_torque
    P[P_BOOST_ASSIST:P_BOOST_ASSIST + len(s.boost_assist)] = s.boost_assist
    P[P_N_BOOST_SPEED] = len(s.boost_speed)
    P[P_BOOST_SPEED:P_BOOST_SPEED + len(s.boost_speed)] = s.boost_speed
    P[P_BOOST_FACTOR:P_BOOST_FACTOR + len(s.boost_speed_factor)] = s.boost_speed_factor
    return P


def initial_state(p: Params, speed: float | None = None) -> np.ndarray:
    """Straight running at the given speed (default simulation.initial_speed), wheel centred."""
    x = np.zeros(NX)
    x[X_SPEED] = p.simulation.initial_speed if speed is None else speed
    return x


def inputs(mode: float = MODE_ANGLE, steering_wheel_angle: float = 0.0,
           steering_wheel_torque: float = 0.0, speed: float = 0.0, rear_steer_angle: float = 0.0,
           side_force: float = 0.0, yaw_moment: float = 0.0) -> np.ndarray:
    """An input vector; speed is the commanded speed in m/s."""
    u = np.zeros(NU)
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


@numba.njit(cache=True, inline='always')
def _interp(x, P, ix, iy, n):
    """Piecewise-linear table lookup, constant beyond the ends."""
    if x <= P[ix]:
        return P[iy]
    for i in range(1, n):
        if x <= P[ix + i]:
            x0, x1 = P[ix + i - 1], P[ix + i]
            return P[iy + i - 1] + (P[iy + i] - P[iy + i - 1]) * (x - x0) / (x1 - x0)
    return P[iy + n - 1]


@numba.njit(cache=True, inline='always')
def _assist_torque(MT, v, P):
    """Assist torque MA at the pinion; rack torque is iS (MT + MA) (5.22 with AS = 1 + MA/MT)."""
    if P[P_LEVEL] == 2.0 and P[P_N_BOOST] >= 2:
        n = int(P[P_N_BOOST])
        MA = _interp(abs(MT), P, P_BOOST_TORQUE, P_BOOST_ASSIST, n)
        # beyond the table the curve continues with its last slope
        last_t, last_a = P[P_BOOST_TORQUE + n - 1], P[P_BOOST_ASSIST + n - 1]
        if abs(MT) > last_t:
            slope = (last_a - P[P_BOOST_ASSIST + n - 2]) / (last_t - P[P_BOOST_TORQUE + n - 2])
            MA = last_a + slope * (abs(MT) - last_t)
        MA = MA if MT >= 0.0 else -MA
    else:
        MA = (P[P_AS] - 1.0) * MT
    if P[P_LEVEL] == 2.0 and P[P_N_BOOST_SPEED] >= 1:
        MA *= _interp(v, P, P_BOOST_SPEED, P_BOOST_FACTOR, int(P[P_N_BOOST_SPEED]))
    return MA


@numba.njit(cache=True, inline='always')
def _forces(x, u, P):
    """Algebraic quantities of the current state.

    Returns (d, FYF, FYR, MS, MT, MA, MH, v_d, w_dyn, sw):
    road-wheel angle d, axle lateral forces, aligning torque MS, torsion-bar torque MT, assist
    torque MA, driver torque MH, the speed used in the 1/v terms, the dynamic-model weight, and
    the steering-wheel angle (the state's, or at the analytic level in torque mode 5.26's).

    Low speed: the slip forces of 5.4 are blended with the forces of the kinematic motion, the
    centripetal force m v dpsi/dt split by the yaw-moment balance, with the same weight w_dyn as
    the equations of motion; above vehicle.kinematic_speed (w_dyn = 1) they are 5.4 exactly. So
    the aligning torque fades out towards standstill, as MS = FYF r does in a real car (the
    static kingpin torque 5.40 is not modelled), and in torque mode the wheel turns to the lock.
    """
    m, lF, lR = P[P_MASS], P[P_LF], P[P_LR]
    iS, r, CS = P[P_RATIO], P[P_TRAIL], P[P_CS]
    CF, CRt = P[P_CF], P[P_CR_TYRE]
    level = P[P_LEVEL]
    lock = P[P_SW_LOCK]
    v = x[X_SPEED]
    half = 0.5 * P[P_V_KIN]
    v_d = v if v > half else half
    w_dyn = (v - half) / half
    w_dyn = 0.0 if w_dyn < 0.0 else (1.0 if w_dyn > 1.0 else w_dyn)
    beta, yaw_rate = x[X_SIDESLIP], x[X_YAW_RATE]
    alpha_kin_f = beta + lF * yaw_rate / v_d            # part of 5.8 that is not steer angle
    turn_force = m * v * yaw_rate                       # kinematic motion: m ar = m v dpsi/dt
    FYF_kin = turn_force * lR / (lF + lR)
    FYR_kin = turn_force * lF / (lF + lR)
    lag = P[P_SIGMA] > 0.0
    torque_mode = u[U_MODE] == MODE_TORQUE
    MH = 0.0
    sw = x[X_SW_ANGLE]
    if level == 0.0:
        AS = P[P_AS]
        at_lock = False
        if torque_mode:
            MH = u[U_SW_TORQUE]
            MS = iS * AS * MH                            # 5.22
            FYF = MS / r                                 # 5.21
            # the tyre (5.4, 5.8, blended) gives the road-wheel angle for this force
            if w_dyn > 0.0:
                d = alpha_kin_f + (FYF - (1.0 - w_dyn) * FYF_kin) / (w_dyn * CF)
                sw = iS * d + MS * iS / CS               # 5.26
                at_lock = abs(sw) > lock
            else:
                at_lock = FYF != FYF_kin                 # nothing but the lock holds the wheel
                d = sw / iS - r * FYF / CS
            if at_lock:
                # towards the side the free angle lies on, or (no tyre stiffness left) the side
                # the driver's torque pushes to against the kinematic force
                sw = math.copysign(lock, sw if w_dyn > 0.0 else FYF - FYF_kin)
        else:
            sw = min(max(sw, -lock), lock)
        if at_lock or not torque_mode:
            # the steering-wheel angle is given (or held by the lock): 5.26 with the tyre force
            if lag:
                FYF = x[X_FY_FRONT]
            else:
                # FYF = w CF (d - alpha_kin) + (1 - w) FYF_kin with d = sw/iS - r FYF/CS (5.26);
                # for w = 1 this is FYF = CaF,eff (sw/iS - alpha_kin) with 5.28
                FYF = (w_dyn * CF * (sw / iS - alpha_kin_f) + (1.0 - w_dyn) * FYF_kin) / \
                    (1.0 + w_dyn * CF * r / CS)
            d = sw / iS - r * FYF / CS                   # 5.26
            MS = FYF * r                                 # 5.21
        if torque_mode:
            MT = MH                                      # the lock takes what MS does not
        else:
            MT = MS / (iS * AS)                          # 5.22
            MH = MT
        MA = (AS - 1.0) * MT
    else:
        CR = P[P_CR_AXLE]
        rack = x[X_RACK_ANGLE]
        if lag:
            FYF = x[X_FY_FRONT]
            d = rack - r * FYF / CR                      # 5.24 with MS = r FYF
        else:
            # massless road wheel: CR (d* - d) = r FYF (5.24, 5.21) with the tyre force
            # FYF = w CF (d - alpha_kin) + (1 - w) FYF_kin (5.4, 5.8, blended)
            d = (CR * rack + r * (w_dyn * CF * alpha_kin_f - (1.0 - w_dyn) * FYF_kin)) / \
                (CR + r * w_dyn * CF)
            FYF = w_dyn * CF * (d - alpha_kin_f) + (1.0 - w_dyn) * FYF_kin
        MS = FYF * r
        MT = P[P_CT] * (sw - iS * rack)                  # 5.23
        MA = _assist_torque(MT, v, P)
        if torque_mode:
            MH = u[U_SW_TORQUE]
        else:
            # torque the driver needs: the wheel moves at constant rate within a step
            MH = MT + P[P_DH] * x[X_SW_RATE]
            if level == 2.0:
                MH += _friction(x[X_Z_COLUMN], x[X_SW_RATE], P[P_FC_COLUMN], P[P_Z_COLUMN],
                                P[P_SIGMA1_COLUMN])
    if lag:
        FYR = x[X_FY_REAR]
    else:
        FYR = w_dyn * CRt * (u[U_REAR_STEER] - beta + lR * yaw_rate / v_d) + \
            (1.0 - w_dyn) * FYR_kin                      # 5.4, 5.9 (blended)
    return d, FYF, FYR, MS, MT, MA, MH, v_d, w_dyn, sw


@numba.njit(cache=True, inline='always')
def _friction_rate(z, rate, z_pre):
    """Pre-sliding deflection rate dz/dt = rate - |rate| z / z_pre (LuGre, no Stribeck)."""
    return rate - abs(rate) * z / z_pre


@numba.njit(cache=True, inline='always')
def _friction(z, rate, Fc, z_pre, sigma1):
    """Friction torque sigma0 z + sigma1 dz/dt with sigma0 = Fc / z_pre; |.| -> Fc when sliding."""
    z = min(max(z, -z_pre), z_pre)
    return Fc / z_pre * z + sigma1 * _friction_rate(z, rate, z_pre)


@numba.njit(cache=True, inline='always')
def _presliding_update(z, displacement, z_pre):
    """Exact deflection after a monotonic displacement: dz/dtheta = 1 - sign(dtheta) z / z_pre.

    The element is rate-independent (Dahl/LuGre without Stribeck), so within a step in which the
    motion does not reverse, z depends only on the displacement; this replaces the RK4 value so
    that fast motion (a steering-wheel angle step) cannot make the stiff z equation overshoot.
    """
    if displacement == 0.0:
        return z
    z_slide = z_pre if displacement > 0.0 else -z_pre
    return z_slide + (z - z_slide) * math.exp(-abs(displacement) / z_pre)


@numba.njit(cache=True, inline='always')
def _check_vectors(x, u, P):
    """numba does no bounds checking: a short array would be read or written past its end."""
    if x.shape[0] != NX:
        raise ValueError('model: state vector must have NX entries')
    if u.shape[0] != NU:
        raise ValueError('model: input vector must have NU entries')
    if P.shape[0] != NP:
        raise ValueError('model: parameter vector must have NP entries (see pack())')


@numba.njit(cache=True)
def derivatives(x, u, P, dx):
    """dx/dt for state x under inputs u; fills dx and returns the longitudinal acceleration."""
    _check_vectors(x, u, P)
    if dx.shape[0] != NX:
        raise ValueError('model: derivative vector must have NX entries')
    course = x[X_YAW] + x[X_SIDESLIP]
    return _derivatives(x, u, P, dx, course, math.cos(course), math.sin(course))


@numba.njit(cache=True, inline='always')
def _derivatives(x, u, P, dx, course0, cos0, sin0):
    """derivatives(), with cos and sin of the course angle known at a nearby course0."""
    m, Iz, lF, lR = P[P_MASS], P[P_YAW_INERTIA], P[P_LF], P[P_LR]
    level = P[P_LEVEL]
    d, FYF, FYR, MS, MT, MA, MH, v_d, w_dyn, sw = _forces(x, u, P)
    v = x[X_SPEED]
    beta, yaw_rate = x[X_SIDESLIP], x[X_YAW_RATE]
    # longitudinal (5.11): net force per mass follows the speed command
    a_t = (u[U_SPEED] - v) / P[P_TAU_V]
    a_max = P[P_A_MAX]
    a_t = a_max if a_t > a_max else (-a_max if a_t < -a_max else a_t)
    if v <= 0.0 and a_t < 0.0:
        a_t = 0.0
    # lateral (5.12 with ar = v (dbeta/dt + dpsi/dt), 5.16) and yaw (5.13)
    beta_dot = 0.0
    yaw_acc = 0.0
    if w_dyn > 0.0:
        beta_dot = (FYF + FYR + u[U_FY_AERO] - m * a_t * beta) / (m * v_d) - yaw_rate
        yaw_acc = (FYF * lF - FYR * lR + u[U_MZ_AERO]) / Iz
    if w_dyn < 1.0:
        # kinematic single-track model for standstill and very low speed
        l = lF + lR
        beta_kin = (lR * d + lF * u[U_REAR_STEER]) / l
        yaw_rate_kin = v * (d - u[U_REAR_STEER]) / l
        beta_dot = w_dyn * beta_dot + (1.0 - w_dyn) * (beta_kin - beta) / KINEMATIC_TIME_CONSTANT
        yaw_acc = w_dyn * yaw_acc + (1.0 - w_dyn) * (yaw_rate_kin - yaw_rate) / \
            KINEMATIC_TIME_CONSTANT
    # course angle psi + beta: cos/sin by angle addition from course0 (series exact to rounding
    # for |delta| < 0.01 rad, i.e. within one RK4 step), so a step needs one cos/sin pair
    delta = x[X_YAW] + beta - course0
    if abs(delta) < 0.01:
        d2 = delta * delta
        cos_d = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 / 720.0))
        sin_d = delta * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 / 5040.0)))
    else:
        cos_d = math.cos(delta)
        sin_d = math.sin(delta)
    dx[X_POS_X] = v * (cos0 * cos_d - sin0 * sin_d)
    dx[X_POS_Y] = v * (sin0 * cos_d + cos0 * sin_d)
    dx[X_YAW] = yaw_rate
    dx[X_SPEED] = a_t
    dx[X_SIDESLIP] = beta_dot
    dx[X_YAW_RATE] = yaw_acc
    # tyre lag: dF/dt = v / sigma (C alpha - F), C alpha blended with the kinematic forces
    if P[P_SIGMA] > 0.0:
        k = v / P[P_SIGMA]
        alpha_f = d - beta - lF * yaw_rate / v_d                       # 5.8
        alpha_r = u[U_REAR_STEER] - beta + lR * yaw_rate / v_d         # 5.9
        turn_force = P[P_MASS] * v * yaw_rate / (lF + lR)
        dx[X_FY_FRONT] = k * (w_dyn * P[P_CF] * alpha_f + (1.0 - w_dyn) * turn_force * lR - FYF)
        dx[X_FY_REAR] = k * (w_dyn * P[P_CR_TYRE] * alpha_r + (1.0 - w_dyn) * turn_force * lF
                             - FYR)
        if level == 0.0 and u[U_MODE] == MODE_TORQUE and abs(sw) < P[P_SW_LOCK]:
            dx[X_FY_FRONT] = 0.0                 # the held torque fixes FYF (5.21, 5.22)
    else:
        dx[X_FY_FRONT] = 0.0
        dx[X_FY_REAR] = 0.0
    # steering system
    dx[X_SW_ANGLE] = x[X_SW_RATE] if (level > 0.0 or u[U_MODE] == MODE_ANGLE) else 0.0
    dx[X_SW_RATE] = 0.0
    dx[X_RACK_ANGLE] = 0.0
    dx[X_RACK_RATE] = 0.0
    dx[X_Z_COLUMN] = 0.0
    dx[X_Z_RACK] = 0.0
    dx[X_DIVERGED] = 0.0
    if level > 0.0:
        iS = P[P_RATIO]
        sw_rate, rack_rate = x[X_SW_RATE], x[X_RACK_RATE]
        F_column = 0.0
        F_rack = 0.0
        if level == 2.0:
            F_column = _friction(x[X_Z_COLUMN], sw_rate, P[P_FC_COLUMN], P[P_Z_COLUMN],
                                 P[P_SIGMA1_COLUMN])
            F_rack = _friction(x[X_Z_RACK], rack_rate, P[P_FC_RACK], P[P_Z_RACK],
                               P[P_SIGMA1_RACK])
            dx[X_Z_COLUMN] = _friction_rate(x[X_Z_COLUMN], sw_rate, P[P_Z_COLUMN])
            dx[X_Z_RACK] = _friction_rate(x[X_Z_RACK], rack_rate, P[P_Z_RACK])
        if u[U_MODE] == MODE_TORQUE:
            dx[X_SW_RATE] = (MH - MT - P[P_DH] * sw_rate - F_column) / P[P_JH]
        # steering lock: the rack's end stop at +-max_wheel_angle / iS (damped while pressing in)
        rack_lock = P[P_SW_LOCK] / iS
        excess = x[X_RACK_ANGLE] - min(max(x[X_RACK_ANGLE], -rack_lock), rack_lock)
        F_stop = P[P_K_STOP] * excess
        if excess * rack_rate > 0.0:
            F_stop += P[P_C_STOP] * rack_rate
        dx[X_RACK_ANGLE] = rack_rate
        dx[X_RACK_RATE] = (iS * (MT + MA) - MS - P[P_DR] * rack_rate - F_rack - F_stop) / P[P_JR]
    return a_t


@numba.njit(cache=True)
def step(x, u, P, h):
    """Advance state x in place by one step h under inputs u held constant (RK4)."""
    _check_vectors(x, u, P)
    scratch = np.empty((5, x.shape[0]))
    _step(x, u, P, h, scratch)


@numba.njit(cache=True)
def _step(x, u, P, h, scratch):
    """step() with caller-owned scratch space (5, NX), so loops over steps do not allocate."""
    if x[X_DIVERGED] != 0.0:
        return
    angle_mode = u[U_MODE] == MODE_ANGLE
    if angle_mode:
        # the wheel reaches the commanded angle at the end of the step, at constant rate
        x[X_SW_RATE] = (u[U_SW_ANGLE] - x[X_SW_ANGLE]) / h
    sw_angle0, rack_angle0 = x[X_SW_ANGLE], x[X_RACK_ANGLE]
    z_column0, z_rack0 = x[X_Z_COLUMN], x[X_Z_RACK]
    n = x.shape[0]
    k1, k2, k3, k4, xt = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    course0 = x[X_YAW] + x[X_SIDESLIP]
    cos0, sin0 = math.cos(course0), math.sin(course0)
    _derivatives(x, u, P, k1, course0, cos0, sin0)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k1[i]
    _derivatives(xt, u, P, k2, course0, cos0, sin0)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k2[i]
    _derivatives(xt, u, P, k3, course0, cos0, sin0)
    for i in range(n):
        xt[i] = x[i] + h * k3[i]
    _derivatives(xt, u, P, k4, course0, cos0, sin0)
    for i in range(n):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    if angle_mode:
        x[X_SW_ANGLE] = u[U_SW_ANGLE]
    if x[X_SPEED] < 0.0:
        x[X_SPEED] = 0.0
    if P[P_LEVEL] == 2.0:
        x[X_Z_COLUMN] = _presliding_update(z_column0, x[X_SW_ANGLE] - sw_angle0, P[P_Z_COLUMN])
        x[X_Z_RACK] = _presliding_update(z_rack0, x[X_RACK_ANGLE] - rack_angle0, P[P_Z_RACK])
    if P[P_LEVEL] == 0.0:
        # quasi-static steering: keep the algebraic angles in the state for outputs and restarts
        d, FYF, FYR, MS, MT, MA, MH, v_d, w_dyn, sw = _forces(x, u, P)
        x[X_RACK_ANGLE] = d + MS / P[P_CR_AXLE]
        if not angle_mode:
            x[X_SW_ANGLE] = sw                                               # 5.26
            x[X_SW_RATE] = 0.0                   # quasi-static; outputs() differentiates 5.26
            if P[P_SIGMA] > 0.0 and abs(sw) < P[P_SW_LOCK]:
                # the torque fixes the front force (5.21, 5.22): keep the lag state on it, so a
                # switch to angle mode starts from the force the car actually has
                x[X_FY_FRONT] = FYF
    ok = (abs(x[X_SIDESLIP]) <= DIVERGED_SIDESLIP and abs(x[X_YAW_RATE]) <= DIVERGED_YAW_RATE
          and abs(x[X_SW_ANGLE]) <= DIVERGED_SW_ANGLE and abs(x[X_RACK_ANGLE]) <= 1.0)
    for i in range(n):
        if not math.isfinite(x[i]):
            ok = False
    if not ok:
        for i in range(n):
            if not math.isfinite(x[i]):
                x[i] = 0.0
        x[X_DIVERGED] = 1.0


@numba.njit(cache=True)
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
    y_owner = np.empty(NY)
    scratch_owner = np.empty((5, x.shape[0]))
    # unowned views in the loop (see _unowned); the arguments are owned by the caller, the two
    # buffers are kept alive by their use after the loop
    x, U, P, Y = _unowned(x), _unowned(U), _unowned(P), _unowned(Y)
    y, scratch = _unowned(y_owner), _unowned(scratch_owner)
    for k in range(n_steps):
        u = U[k] if U.shape[0] > 1 else U[0]
        _step(x, u, P, h, scratch)
        if Y.shape[0] > 0 and (k + 1) % decimation == 0 and rows < Y.shape[0]:
            outputs(x, u, P, y)
            Y[rows, :] = y
            rows += 1
    y_owner[0] = scratch_owner[0, 0]
    return rows


@numba.njit(cache=True, parallel=True)
def run_batch(X, U, P, h, n_steps):
    """Advance N vehicles X (N, NX) in place by n_steps, inputs U (N, NU), parameters P (N, NP)."""
    if X.shape[1] != NX or U.shape[1] != NU or P.shape[1] != NP or U.shape[0] != X.shape[0] \
            or P.shape[0] != X.shape[0]:
        raise ValueError('model.run_batch: X, U, P must be (N, NX), (N, NU), (N, NP)')
    X, U, P = _unowned(X), _unowned(U), _unowned(P)        # see _unowned; caller owns them
    for j in numba.prange(X.shape[0]):
        x = X[j]
        u = U[j]
        p = P[j]
        scratch_owner = np.empty((5, x.shape[0]))
        scratch = _unowned(scratch_owner)
        for _ in range(n_steps):
            _step(x, u, p, h, scratch)
        scratch_owner[0, 0] = 0.0                           # keeps the buffer alive to here


@numba.njit(cache=True)
def outputs(x, u, P, y):
    """Fill y (NY) with the outputs of state x under inputs u (see OUTPUT_NAMES, SI units)."""
    if y.shape[0] != NY:
        raise ValueError('model.outputs: output vector must have NY entries')
    _check_vectors(x, u, P)
    d, FYF, FYR, MS, MT, MA, MH, v_d, w_dyn, sw = _forces(x, u, P)
    dx = np.empty(x.shape[0])
    a_t = derivatives(x, u, P, dx)
    v = x[X_SPEED]
    lF, lR = P[P_LF], P[P_LR]
    beta, yaw_rate = x[X_SIDESLIP], x[X_YAW_RATE]
    y[Y_YAW_RATE] = yaw_rate
    y[Y_SIDESLIP] = beta
    y[Y_LAT_ACC] = a_t * beta + v * (dx[X_SIDESLIP] + yaw_rate)       # 5.12, 5.16
    y[Y_SW_ANGLE] = x[X_SW_ANGLE]
    y[Y_SW_RATE] = x[X_SW_RATE]
    y[Y_SW_TORQUE] = MH
    y[Y_RW_ANGLE] = d
    # road-wheel rate (and at the analytic level in torque mode the steering-wheel rate): the
    # algebraic angles differentiated along the motion, a central difference over +-1 us (exact
    # to rounding where the relations are linear)
    xp = x + RATE_DIFFERENCE_STEP * dx
    xm = x - RATE_DIFFERENCE_STEP * dx
    fp = _forces(xp, u, P)
    fm = _forces(xm, u, P)
    y[Y_RW_RATE] = (fp[0] - fm[0]) / (2.0 * RATE_DIFFERENCE_STEP)
    if P[P_LEVEL] == 0.0 and u[U_MODE] == MODE_TORQUE:
        y[Y_SW_ANGLE] = sw
        y[Y_SW_RATE] = (fp[9] - fm[9]) / (2.0 * RATE_DIFFERENCE_STEP)
    y[Y_ALIGNING_TORQUE] = MS
    y[Y_TORSION_BAR_TORQUE] = MT
    y[Y_ASSIST_TORQUE] = MA
    y[Y_FY_FRONT] = FYF
    y[Y_FY_REAR] = FYR
    y[Y_SLIP_FRONT] = d - beta - lF * yaw_rate / v_d
    y[Y_SLIP_REAR] = u[U_REAR_STEER] - beta + lR * yaw_rate / v_d
    y[Y_SPEED] = v
    y[Y_LON_ACC] = a_t
    y[Y_POS_X] = x[X_POS_X]
    y[Y_POS_Y] = x[X_POS_Y]
    y[Y_YAW] = x[X_YAW]
    y[Y_YAW_ACC] = dx[X_YAW_RATE]
    status = 0
    m, CRt, CF = P[P_MASS], P[P_CR_TYRE], P[P_CF]
    Cfe = 1.0 / (1.0 / CF + P[P_TRAIL] / P[P_CS])                     # 5.28
    l = lF + lR
    K = m * (CRt * lR - Cfe * lF) / (Cfe * CRt * l * l)                # 5.42
    if K < 0.0 and v * v * (-K) >= 1.0:
        status |= STATUS_ABOVE_CRITICAL_SPEED
    if x[X_DIVERGED] != 0.0:
        status |= STATUS_DIVERGED
    if abs(y[Y_LAT_ACC]) > LINEAR_RANGE_LAT_ACC:
        status |= STATUS_BEYOND_LINEAR_RANGE
    if v < P[P_V_KIN]:
        status |= STATUS_LOW_SPEED
    y[Y_STATUS] = status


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
        rear_steer_angle, side_force, yaw_moment. They hold until changed."""
        index = {'mode': U_MODE, 'steering_wheel_angle': U_SW_ANGLE,
                 'steering_wheel_torque': U_SW_TORQUE, 'speed': U_SPEED,
                 'rear_steer_angle': U_REAR_STEER, 'side_force': U_FY_AERO,
                 'yaw_moment': U_MZ_AERO}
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
