"""EPS motor as a discrete actuator, updated once per physics step outside the RK4 states.

The motor torque command c (N m at the motor, input U_EPS_MOTOR_TORQUE) reaches the steering
through, in this order (docs/steering_interfaces.md):

1. dead time of n whole steps: a shift register of the last n commands in the state vector
   (X_MOTOR_DELAY ...), so node, model.run, run_batch and a bag's re-simulation all see
   c_{k-n} at step k (the register is part of x, hence of a reset's and a bag's x_0);
2. saturation at +-T_max;
3. first-order lag, time constant tau = 1/(2 pi f_c): the exact discretisation for a command
   held over the step, T(t_{k+1}) = T(t_k) + a (c - T(t_k)), a = 1 - exp(-h / tau);
4. rate limit |T(t_{k+1}) - T(t_k)| <= R h.

The torque applied over step k is T(t_{k+1}), the actuator's value at the end of the step
(the steering wheel in angle mode reaches its target at the step's end in the same way), held
constant in the RK4 stages. So the motor_torque output at boundary k is T(t_k): a step of
amplitude A applied at boundary k0 reads, for k >= k0 + n,
    T(t_k) = A (1 - exp(-(k - k0 - n) h / tau))                (lag only)
    T(t_k) = min(A, R h (k - k0 - n))                          (rate limit only)
the continuous closed forms delayed by n h and sampled at t_k, to rounding.

While the actuator is at rest (command 0, output 0, register empty: flag X_MOTOR_SETTLED)
the update is skipped, so a car that never uses the motor runs the code it ran before.
"""
from __future__ import annotations

import math

import numba

from ..constants import MAX_DEAD_TIME_STEPS  # noqa: F401 - the register length layout.py sizes

from ..lane_math import LANE_JIT as _LANE


def lag_factor(bandwidth_hz: float, h: float) -> float:
    """a of step 3: 1 - exp(-h/tau), tau = 1/(2 pi f_c); 1 (no lag) for bandwidth 0."""
    if bandwidth_hz <= 0.0:
        return 1.0
    return -math.expm1(-2.0 * math.pi * bandwidth_hz * h)


def rate_step(rate_limit: float, h: float) -> float:
    """R h of step 4 (inf for no limit, rate 0)."""
    return math.inf if rate_limit <= 0.0 else rate_limit * h


@numba.njit(**_LANE)
def actuator_update(x, j, command, i_out, i_delay, i_settled, n_dead, limit, lag, max_step):
    """One step of the actuator of lane j (steps 1-4 above): x[i_out] becomes the output at the
    end of the step; x[i_delay .. i_delay + n_dead - 1] is the register, newest first;
    x[i_settled] is 1.0 once output, register and command are all 0 (then callers skip it)."""
    n = int(n_dead)
    c = command
    busy = command != 0.0
    if n > 0:
        c = x[i_delay + n - 1, j]
        for i in range(n - 1, 0, -1):
            x[i_delay + i, j] = x[i_delay + i - 1, j]
            busy = busy or x[i_delay + i, j] != 0.0
        x[i_delay, j] = command
    c = min(max(c, -limit), limit)                                     # step 2
    y = x[i_out, j]
    target = c if lag >= 1.0 else y + lag * (c - y)                    # step 3
    if abs(target - y) > max_step:                                     # step 4
        target = y + math.copysign(max_step, target - y)
    x[i_out, j] = target
    x[i_settled, j] = 0.0 if (busy or target != 0.0) else 1.0
