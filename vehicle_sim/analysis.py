"""Closed-form characteristics of the linear single-track model with steering compliance.

These are the closed forms of the *analytic* steering level: the steering system enters only
through the effective front cornering stiffness (5.28); inertia, damping, friction and the boost
curve of the simple and complex levels are not part of them, nor is tyre lag.  Equation numbers
are those of Pfeffer & Braess, "Basics of Lateral Vehicle Dynamics" (Steering Handbook ch. 5,
shared/PHYSICS.md); docs/characteristics.md has the derivations of the ones the OCR lost.

Symbols: m mass, Iz yaw inertia, lF/lR CG to front/rear axle, l = lF + lR, CF = CαF,eff,
CR = CαR,eff = CαR (no rear compliance), iS steering ratio, AS assist ratio, r = rτ + rP,
v speed.  SI units, radians: gains are per radian of *steering-wheel* angle δH, gradients per
m/s² of lateral acceleration ay.  Signs: ISO 8855 (a left turn is positive).

Steady-state quantities (gains, sideslip at a speed) are ``None`` at and above an oversteering
car's critical speed, where no stable steady state exists; ωn and D are ``None`` where ωn² <= 0.

The step-response measures (TA, 90 % time, peak time, overshoot) have no closed form here (the
chapter's 5.37 is unreadable in the OCR): :func:`step_response` measures them on a simulated
ideal steering-wheel angle step of the analytic level (vehicle_sim.model), and
:func:`step_response_measures` does the same for any recorded time series: both with the one
definition of the measures, vehicle_sim.standard_tests.kpis.

Plain Python and numpy; no ROS.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Optional

import numpy as np

from .params import Params

if TYPE_CHECKING:
    from .standard_tests.kpis import StepResponse


# ----------------------------------------------------------------------------------------------
# steering compliance
# ----------------------------------------------------------------------------------------------

def steering_stiffness(p: Params) -> float:
    """Total steering stiffness about the steering axes CS, N m/rad (5.27).

    1/CS = 1/CR + 1/(CT iS² AS): axle mounting / tie rods in series with the torsion bar
    seen through the ratio and the assist.
    """
    s = p.steering
    return 1.0 / (1.0 / s.axle_stiffness
                  + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2 * s.assist_ratio))


def cornering_stiffness_front_eff(p: Params) -> float:
    """Effective front cornering stiffness CαF,eff, N/rad (5.28 with CS from 5.27).

    1/CαF,eff = 1/CαF + r/CS, r = rτ + rP (5.21): the steering compliance acts like a softer
    front tyre.
    """
    r = p.steering.caster_trail + p.steering.pneumatic_trail
    return 1.0 / (1.0 / p.tyres.cornering_stiffness_front + r / steering_stiffness(p))


def cornering_stiffness_rear_eff(p: Params) -> float:
    """Effective rear cornering stiffness CαR,eff = CαR, N/rad (no rear compliance; after 5.28)."""
    return p.tyres.cornering_stiffness_rear


def _car(p: Params):
    v = p.vehicle
    return (v.mass, v.yaw_inertia, v.cg_to_front_axle, v.cg_to_rear_axle,
            cornering_stiffness_front_eff(p), cornering_stiffness_rear_eff(p))


# ----------------------------------------------------------------------------------------------
# steady-state circular driving (ISO 4138)
# ----------------------------------------------------------------------------------------------

def stability_factor(p: Params) -> float:
    """Stability factor K = m (CR lR - CF lF) / (CF CR l²), s²/m² (5.42).

    K > 0 understeer, K = 0 neutral, K < 0 oversteer.
    """
    m, _, lF, lR, CF, CR = _car(p)
    l = lF + lR
    return m * (CR * lR - CF * lF) / (CF * CR * l * l)


def self_steering_gradient(p: Params) -> float:
    """Self-steering gradient (1/iS) dδH/day - dδA/day, rad per m/s² at the road wheel (5.34-5.36).

    At constant radius dδA/day = 0 and 5.30 gives dδH/day = iS l K, so the gradient is K l
    (= m (CR lR - CF lF) / (CF CR l)); > 0 understeer, 0 neutral, < 0 oversteer.
    """
    return stability_factor(p) * p.wheelbase


def steering_wheel_angle_gradient(p: Params) -> float:
    """Steering-wheel angle gradient dδH/day at constant radius, rad per m/s² (5.30): iS K l."""
    return p.steering.ratio * self_steering_gradient(p)


def characteristic_speed(p: Params) -> Optional[float]:
    """Characteristic speed vch = sqrt(1/K), m/s (5.31); None unless understeering (K > 0).

    At vch the steady steering-wheel angle is twice the Ackermann angle and the yaw gain 5.45
    peaks.
    """
    K = stability_factor(p)
    return 1.0 / math.sqrt(K) if K > 0.0 else None


def critical_speed(p: Params) -> Optional[float]:
    """Critical speed vcrit = sqrt(-1/K), m/s (5.31 with K < 0); None unless oversteering.

    Above it the linear car is unstable (ωn² of 5.38 < 0, the yaw gain 5.45 has a pole).
    """
    K = stability_factor(p)
    return 1.0 / math.sqrt(-K) if K < 0.0 else None


def is_stable(p: Params, speed: float) -> bool:
    """True if the fixed-control linear car is asymptotically stable at this speed (1 + K v² > 0)."""
    return 1.0 + stability_factor(p) * speed * speed > 0.0


def ackermann_steering_wheel_angle(p: Params, radius: float) -> float:
    """Ackermann steering-wheel angle δH0 = iS l / R, rad (5.32; road wheel δA = l/R, 5.33)."""
    return p.steering.ratio * p.wheelbase / radius


def steering_wheel_angle_steady(p: Params, lateral_acceleration: float, radius: float) -> float:
    """Steady-state steering-wheel angle on a circle of radius R at lateral acceleration ay (5.30).

    δH = iS l / R + m iS (CR lR - CF lF) / (CF CR l) ay = δH0 + iS l K ay, rad
    (= δH0 (1 + v²/vch²) with ay = v²/R, 5.29).
    """
    return ackermann_steering_wheel_angle(p, radius) + \
        steering_wheel_angle_gradient(p) * lateral_acceleration


def yaw_gain(p: Params, speed: float) -> Optional[float]:
    """Stationary yaw gain ψ̇/δH = v / (iS l (1 + K v²)), 1/s per rad of steering-wheel angle (5.45).

    None at and above the critical speed (no stable steady state).
    """
    if not is_stable(p, speed):
        return None
    return speed / (p.steering.ratio * p.wheelbase * (1.0 + stability_factor(p) * speed ** 2))


def lateral_acceleration_gain(p: Params, speed: float) -> Optional[float]:
    """Steering response ay/δH = v ψ̇/δH, m/s² per rad of steering-wheel angle (5.46, 5.29)."""
    g = yaw_gain(p, speed)
    return None if g is None else speed * g


def sideslip_gain(p: Params, speed: float) -> Optional[float]:
    """Stationary sideslip gain β/δH, rad per rad of steering-wheel angle (derived, see docs).

    Steady state of 5.12/5.13: FYR = m ay lF / l, and FYR = CR (lR ψ̇/v - β) (5.4, 5.9), so
    β = ψ̇ (lR/v - m v lF/(CR l)) and β/δH = (lR - m v² lF/(CR l)) / (iS l (1 + K v²)).
    Positive at low speed, it changes sign at v² = CR l lR / (m lF).
    """
    g = yaw_gain(p, speed)
    if g is None:
        return None
    m, _, lF, lR, _, CR = _car(p)
    l = lF + lR
    return g * (lR / speed - m * speed * lF / (CR * l))


def sideslip_gradient(p: Params) -> float:
    """Sideslip angle gradient dβ/day at constant radius (ISO 8855), rad per m/s² (derived).

    On a circle of radius R with front steer only, β = lR/R - m lF ay / (l CR) (steady state of
    5.12/5.13, see sideslip_gain), so dβ/day|R = -m lF / (l CR), independent of the speed and of
    the front axle and steering (Table 5.1 lost in the OCR; derived, see docs).
    """
    m, _, lF, lR, _, CR = _car(p)
    return -m * lF / ((lF + lR) * CR)


def steering_wheel_sideslip_gradient(p: Params) -> Optional[float]:
    """Steering-wheel/sideslip angle gradient dδH/dβ at constant radius, rad/rad (Table 5.1).

    (dδH/day)/(dβ/day) = -iS l² CR K / (m lF) (= -iS l² CR / (vch² m lF) when understeering);
    0 for a neutral car.
    """
    return steering_wheel_angle_gradient(p) / sideslip_gradient(p)


# ----------------------------------------------------------------------------------------------
# transient behaviour (ISO 7401)
# ----------------------------------------------------------------------------------------------

def system_matrices(p: Params, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """State-space form of 5.12/5.13 (at = 0, 5.16) with the effective stiffnesses.

    d/dt [β, ψ̇] = A [β, ψ̇] + B δH, with δ = δH/iS (5.17) at the front axle, no rear steer.
    """
    m, Iz, lF, lR, CF, CR = _car(p)
    v = speed
    iS = p.steering.ratio
    A = np.array([[-(CF + CR) / (m * v), (CR * lR - CF * lF) / (m * v * v) - 1.0],
                  [(CR * lR - CF * lF) / Iz, -(CF * lF ** 2 + CR * lR ** 2) / (Iz * v)]])
    B = np.array([CF / (m * v * iS), CF * lF / (Iz * iS)])
    return A, B


def yaw_natural_frequency(p: Params, speed: float) -> Optional[float]:
    """Undamped natural yaw frequency ωn, rad/s (5.38); None where ωn² <= 0 (unstable).

    ωn² = (CF CR l² + m v² (CR lR - CF lF)) / (Iz m v²) = det A of system_matrices.
    Divide by 2π for Hz.
    """
    m, Iz, lF, lR, CF, CR = _car(p)
    l = lF + lR
    v2 = speed * speed
    wn2 = (CF * CR * l * l + m * v2 * (CR * lR - CF * lF)) / (Iz * m * v2)
    return math.sqrt(wn2) if wn2 > 0.0 else None


def yaw_damping(p: Params, speed: float) -> Optional[float]:
    """Yaw damping ratio D, dimensionless (derived; the chapter's formula is lost in the OCR).

    The characteristic polynomial of system_matrices is s² - tr(A) s + det(A) =
    s² + 2 D ωn s + ωn², so D = -tr(A) / (2 ωn) with
    -tr(A) = (CF + CR)/(m v) + (CF lF² + CR lR²)/(Iz v), i.e.
    D = (Iz (CF + CR) + m (CF lF² + CR lR²)) / (2 m Iz v ωn)  ([kg² m³ s⁻²] / [kg² m³ s⁻²]).
    None where ωn is None.
    """
    wn = yaw_natural_frequency(p, speed)
    if wn is None:
        return None
    m, Iz, lF, lR, CF, CR = _car(p)
    return (Iz * (CF + CR) + m * (CF * lF ** 2 + CR * lR ** 2)) / (2.0 * m * Iz * speed * wn)


def yaw_rate_zero_time_constant(p: Params, speed: float) -> float:
    """Numerator time constant Tψ = m v lF / (CR l), s, of ψ̇/δH(s) (derived from 5.12/5.13).

    ψ̇/δH(s) = (ψ̇/δH)stat (1 + Tψ s) / (1 + 2 D s/ωn + s²/ωn²).
    """
    m, _, lF, lR, _, CR = _car(p)
    return m * speed * lF / (CR * (lF + lR))


def yaw_rate_frequency_response(p: Params, speed: float, frequency_hz) -> np.ndarray:
    """Complex ψ̇/δH(jω), 1/s per rad, at the given frequencies in Hz (5.45 with 5.38, D, Tψ)."""
    s = 2j * math.pi * np.asarray(frequency_hz, dtype=float)
    wn, D, g = yaw_natural_frequency(p, speed), yaw_damping(p, speed), yaw_gain(p, speed)
    if wn is None or D is None or g is None:
        raise ValueError(f'no stable steady state at {speed:g} m/s')
    T = yaw_rate_zero_time_constant(p, speed)
    return g * (1.0 + T * s) / (1.0 + 2.0 * D * s / wn + s * s / wn ** 2)


# ----------------------------------------------------------------------------------------------
# steering-wheel torque (5.21, 5.22, 5.48-5.51)
# ----------------------------------------------------------------------------------------------

def steering_torque_gradient(p: Params) -> float:
    """Steering-wheel torque gradient dMH/day = r m lR / (l iS AS), N m per m/s² (5.21, 5.22).

    In steady state FYF = m ay lR / l (5.12, 5.13 with ψ̈ = 0), MS = FYF r (5.21) and
    MH = MS / (iS AS) (5.22).  Linear assist AS; the complex level's boost curve is not included.
    """
    s = p.steering
    r = s.caster_trail + s.pneumatic_trail
    return r * p.vehicle.mass * p.vehicle.cg_to_rear_axle / (p.wheelbase * s.ratio * s.assist_ratio)


def steering_torque_gain(p: Params, speed: float) -> Optional[float]:
    """Static gain (MH/δH)stat = m lR r v² / (iS² AS l² (1 + K v²)), N m/rad (5.51, derived).

    = dMH/day · ay/δH (steering_torque_gradient times 5.46); the chapter's 5.51 is this with
    AS = 1.  None at and above the critical speed.
    """
    g = lateral_acceleration_gain(p, speed)
    return None if g is None else steering_torque_gradient(p) * g


def steering_torque_time_constants(p: Params, speed: float) -> tuple[float, float]:
    """Numerator time constants of MH/δH(s): Tz1 = (m lR² + Iz)/(m v lR) (5.49), Tz2 = Iz/(CR lR)
    (5.50), s and s²."""
    m, Iz, lF, lR, _, CR = _car(p)
    return (m * lR ** 2 + Iz) / (m * speed * lR), Iz / (CR * lR)


def steering_torque_frequency_response(p: Params, speed: float, frequency_hz) -> np.ndarray:
    """Complex MH/δH(jω), N m/rad, at the given frequencies in Hz (5.48).

    (MH/δH)(s) = (MH/δH)stat (1 + Tz1 s + Tz2 s²) / (1 + 2 D s/ωn + s²/ωn²).
    """
    s = 2j * math.pi * np.asarray(frequency_hz, dtype=float)
    wn, D, g = yaw_natural_frequency(p, speed), yaw_damping(p, speed), steering_torque_gain(p, speed)
    if wn is None or D is None or g is None:
        raise ValueError(f'no stable steady state at {speed:g} m/s')
    T1, T2 = steering_torque_time_constants(p, speed)
    return g * (1.0 + T1 * s + T2 * s * s) / (1.0 + 2.0 * D * s / wn + s * s / wn ** 2)


# ----------------------------------------------------------------------------------------------
# step response: measured on a time series
# ----------------------------------------------------------------------------------------------

# The measures are defined once, in vehicle_sim.standard_tests.kpis (step_response_measures,
# its batch form, StepResponse, FRACTION_63/90); they are imported on first use so that this
# module stays plain numpy (the standard_tests package loads the model's kernels).

def step_response_measures(*args, **kwargs):
    """kpis.step_response_measures: TA (63.2 %), 90 % time, ISO 7401 peak time and overshoot
    of a step-steer time series (t, δH, ψ̇; steady values default to the last samples;
    step_time: an ideal step at that instant)."""
    from .standard_tests import kpis
    return kpis.step_response_measures(*args, **kwargs)


def step_response_measures_batch(*args, **kwargs):
    """kpis.step_response_measures_batch: step_response_measures of many series at once, bit
    for bit."""
    from .standard_tests import kpis
    return kpis.step_response_measures_batch(*args, **kwargs)


def __getattr__(name: str):
    if name in ('StepResponse', 'FRACTION_63', 'FRACTION_90'):
        from .standard_tests import kpis
        return getattr(kpis, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')


# ----------------------------------------------------------------------------------------------
# step response: simulated with the model
# ----------------------------------------------------------------------------------------------

def analytic_params(p: Params) -> Params:
    """The same car at the analytic steering level without tyre lag, on its linear tyres (a
    magic_formula car with match_linear is that car at small slip): the closed forms' model."""
    return p.replace(**{'steering.model': 'analytic', 'tyres.relaxation_length': 0.0,
                        'tyres.model': 'linear'})


def _settling_duration(p: Params, speed: float) -> float:
    """Simulated time after which the slowest mode has decayed to ~1e-11 (1 s to 120 s)."""
    A, _ = system_matrices(p, speed)
    tr, det = A[0, 0] + A[1, 1], A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    disc = tr * tr / 4.0 - det
    slowest = tr / 2.0 + math.sqrt(disc) if disc > 0.0 else tr / 2.0   # largest real part
    if slowest >= 0.0:
        return 120.0
    return min(max(25.0 / -slowest, 1.0), 120.0)


def simulate_step_response(p: Params, speed: float, amplitude: float = 0.01,
                           duration: Optional[float] = None, rate_hz: Optional[float] = None):
    """Yaw-rate response to an ideal steering-wheel angle step, simulated with vehicle_sim.model.

    The car runs straight at constant speed (m/s) at the analytic steering level (quasi-static
    compliance, no tyre lag: the model of the closed forms), the steering-wheel angle command
    jumps from 0 to amplitude (rad) at the step boundary t = 0; in angle mode the wheel reaches
    it at the end of that step (t = h, at constant rate: the closest the fixed-step model gets to
    an ideal step; the ramp acts like an ideal step at h/2).  Returns (t, δH, ψ̇, status): numpy
    arrays of every step boundary from t = 0 (before the step) to duration (default: until the
    slowest mode has decayed, at most 120 s), and the model status of the last sample.
    rate_hz overrides simulation.physics_rate_hz.
    """
    from . import model

    q = analytic_params(p)
    if rate_hz is not None:
        q = q.replace(**{'simulation.physics_rate_hz': float(rate_hz)})
    h = 1.0 / q.simulation.physics_rate_hz
    if duration is None:
        duration = _settling_duration(q, speed)
    n = int(math.ceil(duration / h - 1e-9))
    P = model.pack(q)
    x = model.initial_state(q, speed)
    U = model.inputs(mode=model.MODE_ANGLE, steering_wheel_angle=amplitude,
                     speed=speed).reshape(1, model.NU)
    Y = np.zeros((n + 1, model.NY))
    model.run(x, U, P, h, n, Y[1:], 1)
    Y[0, model.Y_SPEED] = speed
    t = np.arange(n + 1) * h
    return t, Y[:, model.Y_SW_ANGLE].copy(), Y[:, model.Y_YAW_RATE].copy(), \
        int(Y[-1, model.Y_STATUS])


def step_response(p: Params, speed: float, amplitude: float = 0.01,
                  duration: Optional[float] = None, rate_hz: Optional[float] = None,
                  ideal: bool = True) -> Optional[StepResponse]:
    """Step-response measures of an ideal steering-wheel angle step, from the simulation.

    The model turns the wheel over one step h (simulate_step_response).  To first order in h the
    response to that ramp is the response to an ideal step at its midpoint h/2, so with
    ideal=True (default) the times are measured from t = h/2: they are then the ideal step's to
    O(h²) (about 10 µs at 1 kHz).  With ideal=False the steering-wheel instants are read off the
    simulated series by the definitions (63.2 % at 0.632 h, 90 % at 0.9 h, 50 % at 0.5 h), which
    makes TA 0.13 h and the 90 % time 0.4 h shorter.  None if the car is unstable at this speed
    (at or above its critical speed) or the run diverged.
    """
    from . import model

    if not is_stable(p, speed):
        return None
    t, sw, yaw, status = simulate_step_response(p, speed, amplitude, duration, rate_hz)
    if status & model.STATUS_DIVERGED:
        return None
    h = t[1] - t[0]
    return step_response_measures(t, sw, yaw, step_time=0.5 * h if ideal else None)


# ----------------------------------------------------------------------------------------------
# everything at once
# ----------------------------------------------------------------------------------------------

def characteristics(p: Params, speed: float, with_step: bool = True) -> dict:
    """All characteristics of one parameter set at one speed (m/s), SI units, None where undefined.

    The keys are those of ``vehicle_sim_characteristics --json`` (docs/characteristics.md).
    """
    if not (speed > 0.0 and math.isfinite(speed)):
        raise ValueError(f'speed must be positive and finite, got {speed!r} m/s')
    wn = yaw_natural_frequency(p, speed)
    out = {
        'speed': speed,
        'steering_stiffness': steering_stiffness(p),
        'cornering_stiffness_front_eff': cornering_stiffness_front_eff(p),
        'cornering_stiffness_rear_eff': cornering_stiffness_rear_eff(p),
        'stability_factor': stability_factor(p),
        'self_steering_gradient': self_steering_gradient(p),
        'steering_wheel_angle_gradient': steering_wheel_angle_gradient(p),
        'characteristic_speed': characteristic_speed(p),
        'critical_speed': critical_speed(p),
        'stable': is_stable(p, speed),
        'yaw_gain': yaw_gain(p, speed),
        'lateral_acceleration_gain': lateral_acceleration_gain(p, speed),
        'sideslip_gain': sideslip_gain(p, speed),
        'sideslip_gradient': sideslip_gradient(p),
        'natural_frequency': None if wn is None else wn / (2.0 * math.pi),
        'natural_angular_frequency': wn,
        'damping_ratio': yaw_damping(p, speed),
        'steering_torque_gradient': steering_torque_gradient(p),
        'steering_torque_gain': steering_torque_gain(p, speed),
    }
    if with_step:
        sr = step_response(p, speed)
        out.update({
            'response_time_63': None if sr is None else sr.response_time_63,
            'response_time_90': None if sr is None else sr.response_time_90,
            'peak_time': None if sr is None else sr.peak_time,
            'overshoot': None if sr is None else sr.overshoot,
        })
    return out
