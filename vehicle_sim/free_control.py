"""Free control with friction (complex level): where the released steering wheel comes to rest.

With Coulomb friction the released wheel does not return to the centre: it stops where the
aligning torque has fallen to what the friction holds. At rest in free control (driver torque
MH = 0): steering wheel 0 = -MT - F_H with |F_H| <= Fc_H (column friction); rack
iS AS MT = MS + F_R with |F_R| <= Fc_R, so |MS| <= iS AS Fc_H + Fc_R. With MS = r FYF (5.21) and
the steady front force FYF = m ay lR / l (5.12, 5.13) the lateral acceleration left is bounded by

    |ay_res| <= (iS AS Fc_H + Fc_R) l / (r m lR)

and the steering-wheel angle by the steady state it is in: with MH = 0 the torsion bar carries
only the column friction (twist |MT|/CT <= Fc_H/CT), so the compliance between the wheels and
the pinion is the axle's alone, CF* = 1/(1/CaF + r/CR) (5.28 with CS -> CR), K* = m (CaR lR -
CF* lF) / (CF* CaR l^2) (5.42), and

    |dH_res| <= iS l (1 + K* v^2) / v^2 |ay_res| + Fc_H / CT        (5.30 with R = v^2/ay).

The simulated wheel stops at or inside this bound (test_free_control_residual.py). Real cars
show the same dead band; electric power steering removes it with an active-return function,
which this model does not have. No ROS import.
"""
from __future__ import annotations

from .params import Params


def residual_lateral_acceleration(p: Params) -> float:
    """Bound of the lateral acceleration left after a free-control release, m/s^2 (0 without
    friction: the analytic and simple levels return to the centre)."""
    if p.steering.model != 'complex':
        return 0.0
    s, v = p.steering, p.vehicle
    hold = s.ratio * s.assist_ratio * s.column_friction + s.rack_friction   # N m at the axes
    return hold * p.wheelbase / ((s.caster_trail + s.pneumatic_trail) * v.mass
                                 * v.cg_to_rear_axle)


def residual_steering_wheel_angle(p: Params, speed: float) -> float:
    """Bound of the steering-wheel angle at which the released wheel can stay at this speed,
    rad (0 without friction)."""
    ay = residual_lateral_acceleration(p)
    if ay == 0.0:
        return 0.0
    s, v = p.steering, p.vehicle
    lF, lR, l = v.cg_to_front_axle, v.cg_to_rear_axle, p.wheelbase
    CF = 1.0 / (1.0 / p.tyres.cornering_stiffness_front
                + (s.caster_trail + s.pneumatic_trail) / s.axle_stiffness)      # 5.28, CS -> CR
    CR = p.tyres.cornering_stiffness_rear
    K = v.mass * (CR * lR - CF * lF) / (CF * CR * l * l)                        # 5.42
    return s.ratio * l * (1.0 + K * speed ** 2) / speed ** 2 * ay \
        + s.column_friction / s.torsion_bar_stiffness


def residual(p: Params, speed: float) -> dict:
    """The characteristics keys (docs/characteristics.md)."""
    return {'free_control_residual_lateral_acceleration': residual_lateral_acceleration(p),
            'free_control_residual_steering_wheel_angle': residual_steering_wheel_angle(p, speed)}
