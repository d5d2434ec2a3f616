"""Free-control stability: the speed above which the released steering wheel flutters (no ROS).

Above its critical speed (5.42) an oversteering car is unstable whatever the steering does
(status 'above critical speed'). A second instability needs the steering system's dynamics: in
free control (torque mode, driver torque 0) the yaw-steer mode loses damping with speed and,
for the Table 5.2 car, becomes unstable above 263 km/h (255 km/h with AS = 2): the classic
free-control flutter of the linear single-track model with steering (README, "Table 5.2").

`free_control_unstable_speed(p)` finds that speed from the eigenvalues of the model linearised
about straight running (central differences of model.derivatives, exact for the linear simple
level) on a 1 m/s grid, refined by bisection to 1 mm/s. The complex level is linearised as the
simple one (its friction, linearised at rest, is a stiff spring to ground and says nothing about
a moving wheel); the analytic level has no steering dynamics and never flutters. The Session
raises model.STATUS_FREE_CONTROL_UNSTABLE while the car runs in torque mode above that speed.

Which states: every state the configuration's equations evolve (dynamic_states), so that each
has a non-zero row in the Jacobian: speed, sideslip, yaw rate, the steering wheel and rack, and
the tyre model's own lags (linear tyres with relaxation: the axle forces; nonlinear tyres: the
relaxed slip angles and the lagged accelerations that transfer load). Left out: the position and
yaw angle, pure integrators that nothing at straight running depends on (their eigenvalue 0 is no
motion of the car), the friction deflections (the complex level is linearised as the simple one)
and the discrete actuator states (held over a step, outside RK4). A state left out while the
equations still move it would leave a zero row/column pair in the block and its eigenvalue 0
turns into +-1e-14 round-off: with MF tyres and only the six lateral states the tyre forces (of
the lagged slips) were frozen, beta and yaw rate made a double zero eigenvalue, and a stable car
was flagged from v_kin up.

Decision: unstable when the largest real part exceeds GROWTH_TOLERANCE times the largest
eigenvalue modulus (relative to the spectrum, not an absolute 0).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from . import model
from .input_limits import MAX_SPEED
from .params import Params

LATERAL_STATES = (model.X_SIDESLIP, model.X_YAW_RATE, model.X_SW_ANGLE, model.X_SW_RATE,
                  model.X_RACK_ANGLE, model.X_RACK_RATE)
# linear tyres with relaxation (tyres.relaxation_length > 0): first-order axle-force lags
LINEAR_LAG_STATES = (model.X_FY_FRONT, model.X_FY_REAR)
# nonlinear tyres (magic_formula, load_linear): relaxed slip angles and the load-transfer lags
NONLINEAR_STATES = (model.X_SLIP_FRONT_LAG, model.X_SLIP_REAR_LAG, model.X_LAT_ACC_LAG,
                    model.X_LON_ACC_LAG)
# pure integrators: their rates are other states, nothing else depends on them at straight running
PURE_INTEGRATORS = (model.X_POS_X, model.X_POS_Y, model.X_YAW)
FD_STEP = 1e-6          # relative central-difference step (of max(1, |x0|))
# The Jacobian's entries carry rounding errors of about eps_machine / FD_STEP = 2.2e-16 / 1e-6
# = 2.2e-10 relative to the largest entries (the perturbed state and the differenced derivatives
# are rounded to eps_machine of their own scale, then divided by the step), and a perturbation
# dA moves eigenvalues by about ||dA||: a zero or marginal mode can therefore show a real part of
# up to ~2e-10 max|lambda|. 1e-9, 4.5 times that, is above the noise and far below any real
# growth rate (the Table 5.2 flutter mode's real part grows by ~0.05 1/s per m/s past the
# crossing, so the tolerance shifts the speed found by ~1e-7 m/s, below the bisection's 1 mm/s).
GROWTH_TOLERANCE = 1e-9


def dynamic_states(P: np.ndarray) -> tuple[int, ...]:
    """The states the equations evolve for this packed parameter set (see the module doc)."""
    states = (model.X_SPEED,) + LATERAL_STATES
    if P[model.P_TYRE_MODEL] != 0.0:
        return states + NONLINEAR_STATES
    if P[model.P_SIGMA] > 0.0:
        return states + LINEAR_LAG_STATES
    return states


def jacobian(P: np.ndarray, x0: np.ndarray, u: np.ndarray, idx=LATERAL_STATES,
             eps: float = FD_STEP) -> np.ndarray:
    """Central-difference Jacobian of model.derivatives w.r.t. the states idx at (x0, u), step
    eps max(1, |x0_i|). Exact to rounding where the model is linear (central differences cancel
    the constant and every even-order term)."""
    idx = list(idx)
    A = np.zeros((len(idx), len(idx)))
    fp, fm = np.zeros(model.NX), np.zeros(model.NX)
    for j, i in enumerate(idx):
        xp, xm = x0.copy(), x0.copy()
        h = eps * max(1.0, abs(x0[i]))
        xp[i] += h
        xm[i] -= h
        model.derivatives(xp, u, P, fp)
        model.derivatives(xm, u, P, fm)
        A[:, j] = (fp[idx] - fm[idx]) / (xp[i] - xm[i])     # the step as represented
    return A


def free_control_eigenvalues(P: np.ndarray, x_template: np.ndarray, speed: float) -> np.ndarray:
    """Eigenvalues (1/s) of the free-control system linearised at straight running, this speed."""
    x0 = x_template.copy()
    x0[model.X_SPEED] = speed
    u = model.inputs(mode=model.MODE_TORQUE, steering_wheel_torque=0.0, speed=speed)
    return np.linalg.eigvals(jacobian(P, x0, u, dynamic_states(P)))


def free_control_growth_rate(P: np.ndarray, x_template: np.ndarray, speed: float) -> float:
    """Largest real part (1/s) of the free-control eigenvalues at this speed."""
    return float(np.max(free_control_eigenvalues(P, x_template, speed).real))


def is_unstable(eigenvalues: np.ndarray, tol: float = GROWTH_TOLERANCE) -> bool:
    """A real part above tol times the largest |lambda| (GROWTH_TOLERANCE: the Jacobian's noise)."""
    lam = np.asarray(eigenvalues)
    return bool(np.max(lam.real) > tol * np.max(np.abs(lam)))


def free_control_unstable(P: np.ndarray, x_template: np.ndarray, speed: float) -> bool:
    return is_unstable(free_control_eigenvalues(P, x_template, speed))


def free_control_unstable_speed(p: Params) -> Optional[float]:
    """The lowest speed (m/s, up to MAX_SPEED) above which free control is unstable, or None."""
    if p.steering.model == 'analytic':
        return None
    simple = p.replace(**{'steering.model': 'simple'})
    P = model.pack(simple)
    x = model.initial_state(simple, 10.0)
    lo = max(p.vehicle.kinematic_speed, 1.0)
    speeds = np.arange(lo, MAX_SPEED + 1e-9, 1.0)
    prev = lo
    for v in speeds:
        if free_control_unstable(P, x, float(v)):
            a, b = prev, float(v)
            while b - a > 1e-3:
                mid = 0.5 * (a + b)
                if free_control_unstable(P, x, mid):
                    b = mid
                else:
                    a = mid
            return b
        prev = float(v)
    return None
