"""Steer-by-wire: the rack position actuator (steering.system steer_by_wire).

In steer-by-wire the column and the rack are decoupled: no torsion-bar torque reaches the rack
(MT = 0, no assist), the steering wheel carries its inertia, damping and friction, the driver's
torque and the hand-wheel feedback actuator's torque T_fb (eps.py's actuator element driven by
feedback_torque_cmd), and the road wheels are positioned by a rack actuator:

    reference    d_ref: road_wheel_angle_cmd after the dead time (steps), clipped at the lock
                 (max_wheel_angle / iS) and rate-limited (eps.actuator_update, no lag)
    actuator     F_act = MS + dR d*' + JR (w^2 (d_ref + MS/CR - d*) - 2 zeta w d*'),
                 |F_act| <= F_max c_R                 (torque about the steering axes)
    rack         JR d*'' = F_act - MS - dR d*' - F_rack - F_stop        (model/dynamics)

w = 2 pi f_act, zeta the loop's damping ratio. The actuator is a position loop on the road-wheel
angle d = d* - MS/CR (5.24) with feedforward of the tie-rod load MS and of the rack damping (what
a rack controller with force sensing does), so while it is not saturated and without rack
friction (simple level) the rack follows its reference as

    d*'' = w^2 (d_ref + MS/CR - d*) - 2 zeta w d*'

a critically damped (zeta = 1) second-order lag of the reference when MS is constant (e.g. at
standstill), and in steady state d = d_ref exactly: the road-wheel angle is the command, the
car steers as with rigid steering (CaF,eff = CaF). The aligning torque MS reaches the driver
only through the feedback torque the user computes from the published rack_force.
"""
from __future__ import annotations

import numba

from ..lane_math import LANE_JIT as _LANE


@numba.njit(**_LANE)
def rack_actuator_torque(ref, rack, rack_rate, MS, inv_CR, dR, stiffness, damping, limit):
    """F_act above, about the steering axes (N m); stiffness = JR w^2, damping = 2 zeta w JR."""
    F = MS + dR * rack_rate + stiffness * (ref + MS * inv_CR - rack) - damping * rack_rate
    return min(max(F, -limit), limit)
