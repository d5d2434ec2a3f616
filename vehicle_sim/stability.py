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
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from . import model
from .input_limits import MAX_SPEED
from .params import Params

LATERAL_STATES = (model.X_SIDESLIP, model.X_YAW_RATE, model.X_SW_ANGLE, model.X_SW_RATE,
                  model.X_RACK_ANGLE, model.X_RACK_RATE)


def jacobian(P: np.ndarray, x0: np.ndarray, u: np.ndarray, idx=LATERAL_STATES,
             eps: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of model.derivatives w.r.t. the states idx at (x0, u).
    Exact to rounding where the model is linear (central differences cancel the constant and
    every even-order term)."""
    idx = list(idx)
    A = np.zeros((len(idx), len(idx)))
    fp, fm = np.zeros(model.NX), np.zeros(model.NX)
    for j, i in enumerate(idx):
        xp, xm = x0.copy(), x0.copy()
        xp[i] += eps
        xm[i] -= eps
        model.derivatives(xp, u, P, fp)
        model.derivatives(xm, u, P, fm)
        A[:, j] = (fp[idx] - fm[idx]) / (2.0 * eps)
    return A


def free_control_growth_rate(P: np.ndarray, x_template: np.ndarray, speed: float) -> float:
    """Largest real part (1/s) of the free-control eigenvalues at this speed."""
    x0 = x_template.copy()
    x0[model.X_SPEED] = speed
    u = model.inputs(mode=model.MODE_TORQUE, steering_wheel_torque=0.0, speed=speed)
    return float(np.max(np.linalg.eigvals(jacobian(P, x0, u)).real))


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
        if free_control_growth_rate(P, x, float(v)) > 0.0:
            a, b = prev, float(v)
            while b - a > 1e-3:
                mid = 0.5 * (a + b)
                if free_control_growth_rate(P, x, mid) > 0.0:
                    b = mid
                else:
                    a = mid
            return b
        prev = float(v)
    return None
