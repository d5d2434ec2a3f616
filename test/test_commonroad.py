"""tyres.model load_linear against CommonRoad's single-track drift model (vehicle_dynamics_std,
commonroad-vehicle-models, an external implementation): lateral and yaw derivatives at sampled
states agree to round-off (TYRES.md 5.4, recipe 2)."""
import math
import pathlib

import numpy as np
import pytest

from vehicle_sim import model as M
from vehicle_sim import params
from vehicle_sim import tyres as T

std_module = pytest.importorskip('vehiclemodels.vehicle_dynamics_std')
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def commonroad_vehicle():
    p = parameters_vehicle2()
    # CommonRoad's longitudinal tyre has a force at zero slip (S_vx inside the sine, TYRES.md
    # 5.2); without its shifts Fx = 0 at free rolling, so only the lateral forces act, as here
    p.tire.p_vx1 = 0.0
    p.tire.p_hx1 = 0.0
    return p


def our_car(cr):
    """CommonRoad vehicle 2 (BMW 320i) with the load-linear tyre."""
    base = params.load(str(ROOT / 'config' / 'limit_handling.yaml'))
    return base.replace(**{'tyres.model': 'load_linear', 'vehicle.mass': cr.m,
                           'vehicle.yaw_inertia': cr.I_z, 'vehicle.cg_to_front_axle': cr.a,
                           'vehicle.cg_to_rear_axle': cr.b})


def test_lateral_and_yaw_derivatives_match_commonroad_std():
    cr = commonroad_vehicle()
    p = our_car(cr)
    P = M.pack(p)
    c = P[M.P_MF:M.P_MF + T.NPACK].reshape(-1, 1)
    lf, lr = cr.a, cr.b
    rng = np.random.default_rng(10)
    n = 0
    for _ in range(300):
        v = rng.uniform(5.0, 40.0)
        beta = rng.uniform(-0.3, 0.3)
        r = rng.uniform(-0.8, 0.8)
        alpha_f = rng.uniform(-0.25, 0.25)           # the front slip angle the tyres see
        # CommonRoad's slip angles (its code, sign flipped to ours): the steer angle that gives
        # alpha_f, and the rear slip angle of the state
        delta = alpha_f + math.atan((v * math.sin(beta) + lf * r) / (v * math.cos(beta)))
        alpha_r = -math.atan((v * math.sin(beta) - lr * r) / (v * math.cos(beta)))
        if abs(delta) > 0.5:
            continue
        n += 1
        # our state: lagged slips at their kinematic values, the rack where the road wheel
        # sits at delta under the aligning torque MS = FYF r_tau (5.24)
        FYF = T.load_linear_axle(alpha_f, P[M.P_FZ_F], 1.0, c, 0, 0)
        x = M.initial_state(p, v)
        x[M.X_SIDESLIP], x[M.X_YAW_RATE] = beta, r
        x[M.X_SLIP_FRONT_LAG], x[M.X_SLIP_REAR_LAG] = alpha_f, alpha_r
        x[M.X_RACK_ANGLE] = delta + p.steering.caster_trail * FYF / p.steering.axle_stiffness
        x[M.X_SW_ANGLE] = p.steering.ratio * x[M.X_RACK_ANGLE]
        u = M.inputs(speed=v, steering_wheel_angle=x[M.X_SW_ANGLE])
        dx = np.zeros(M.NX)
        M.derivatives(x, u, P, dx)
        y = np.zeros(M.NY)
        M.outputs(x, u, P, y)
        assert y[M.Y_RW_ANGLE] == pytest.approx(delta, abs=1e-15)
        # CommonRoad: x = [sx, sy, delta, v, psi, psi_dot, beta, omega_f, omega_r], free rolling
        u_wf = v * math.cos(beta) * math.cos(delta) + (v * math.sin(beta) + lf * r) * \
            math.sin(delta)
        u_wr = v * math.cos(beta)
        xs = [0.0, 0.0, delta, v, 0.0, r, beta, u_wf / cr.R_w, u_wr / cr.R_w]
        f = std_module.vehicle_dynamics_std(list(xs), [0.0, 0.0], cr)
        scale_beta = 1e-12 * (1.0 + abs(f[6]))
        scale_r = 1e-12 * (1.0 + abs(f[5]))
        assert dx[M.X_SIDESLIP] == pytest.approx(f[6], abs=scale_beta)
        assert dx[M.X_YAW_RATE] == pytest.approx(f[5], abs=scale_r)
    assert n > 200


def test_commonroad_sample_point_of_tyres_md():
    # TYRES.md 5.4: x = [0,0,0.03,20,0,0.15,-0.01,20/R_w,20/R_w] gives STD psi_ddot = 0.663,
    # beta_dot = 0.106 (with CommonRoad's own Fx quirk, so only to the printed digits)
    cr = parameters_vehicle2()
    f = std_module.vehicle_dynamics_std([0, 0, 0.03, 20, 0, 0.15, -0.01, 20 / cr.R_w,
                                         20 / cr.R_w], [0.0, 0.0], cr)
    assert f[5] == pytest.approx(0.663, abs=0.001)
    assert f[6] == pytest.approx(0.106, abs=0.001)
