"""Build vehicle_sim bags for tests and benchmarks without the node or the Session.

`simulated_bag` follows docs/design.md's boundary order itself with model.Simulator / model.run:
at boundary k apply the commands (u_k), emit an applied-inputs record if u changed, publish the
outputs of (x_k, u_k) every `decimation` steps, then step. The CDR bytes are built by hand
(Float64 and Float64MultiArray), so this needs neither rclpy nor vehicle_sim.ros.messages.
"""
from __future__ import annotations

import json
import struct

import numpy as np
import yaml

from vehicle_sim import __version__, model
from vehicle_sim import params as prm
from vehicle_sim.bags.writer import Recorder

FLOATS = ('yaw_rate', 'sideslip_angle', 'steering_wheel_torque', 'steering_wheel_angle',
          'lateral_acceleration')
F64 = 'std_msgs/msg/Float64'
F64MA = 'std_msgs/msg/Float64MultiArray'
_F64 = struct.Struct('<4sd')
_HDR = b'\x00\x01\x00\x00'


def cdr_float64(v: float) -> bytes:
    return _F64.pack(_HDR, v)


def cdr_float64_array(values) -> bytes:
    """Float64MultiArray with an empty layout (no dims, data_offset 0)."""
    values = list(values)
    # after the 4-byte header: dim count (0), data_offset (0), data count, pad to 8, doubles
    return _HDR + struct.pack('<III', 0, 0, len(values)) + b'\x00' * 4 + \
        struct.pack(f'<{len(values)}d', *values)


def params_yaml(p: prm.Params) -> str:
    return yaml.safe_dump({'vehicle_sim': {'ros__parameters': p.to_flat()}}, sort_keys=False)


def default_params(**changes) -> prm.Params:
    p = prm.load(str(prm_path('default.yaml')))
    return p.replace(**changes) if changes else p


def prm_path(name: str):
    import pathlib
    return pathlib.Path(__file__).resolve().parents[2] / 'config' / name


def step_commands(n_steps: int, every: int = 400, seed: int = 1):
    """{k: {set_inputs kwargs}}: speed at 0, then angle steps and one torque phase."""
    rng = np.random.default_rng(seed)
    cmds = {0: {'speed': 22.0, 'mode': model.MODE_ANGLE, 'steering_wheel_angle': 0.0}}
    for k in range(every, n_steps, every):
        if (k // every) % 5 == 3:
            cmds[k] = {'mode': model.MODE_TORQUE, 'steering_wheel_torque': float(rng.uniform(-2, 2))}
        else:
            cmds[k] = {'mode': model.MODE_ANGLE,
                       'steering_wheel_angle': float(rng.uniform(-0.6, 0.6))}
    return cmds


def simulated_bag(path: str, *, params: prm.Params | None = None, seconds: float = 2.0,
                  decimation: int = 10, commands: dict | None = None, tamper=None,
                  write_inputs: bool = True, vehicle_sim_record: bool = True,
                  **recorder_kw) -> dict:
    """Write a consistent vehicle_sim bag; returns {'steps', 'outputs': {name: array}}.

    tamper(name, k, value) -> value lets a test corrupt what is recorded."""
    p = params or default_params()
    sim = model.Simulator(p)
    h_ns = round(1e9 / p.simulation.physics_rate_hz)
    n = int(round(seconds * p.simulation.physics_rate_hz))
    commands = step_commands(n) if commands is None else commands
    rec = Recorder(path, **recorder_kw)
    if vehicle_sim_record:
        rec.write_metadata('vehicle_sim', {
            'model_version': __version__, 'physics_rate_hz': repr(p.simulation.physics_rate_hz),
            'params_yaml': params_yaml(p), 'initial_state': json.dumps(sim.x.tolist()),
            'start_step': '0'})
    out = {name: [] for name in FLOATS}
    u_prev = None
    k = 0
    change_steps = sorted(commands)
    while True:
        if k in commands:
            sim.set_inputs(**commands[k])
        t = k * h_ns
        if u_prev is None or not np.array_equal(sim.u, u_prev):
            u_prev = sim.u.copy()
            if write_inputs:
                rec.write('/applied_inputs', F64MA, cdr_float64_array([k, *sim.u]), t)
        if k % decimation == 0:
            y = sim.outputs()
            for name in FLOATS:
                v = float(y[model.OUTPUT_NAMES.index(name)])
                if tamper is not None:
                    v = tamper(name, k, v)
                out[name].append(v)
                rec.write('/' + name, F64, cdr_float64(v), t)
        if k >= n:
            break
        # advance to the next boundary that has something to do, in one numba call
        nxt = min([c for c in change_steps if c > k] + [(k // decimation + 1) * decimation, n])
        sim.advance(nxt - k)
        k = nxt
    rec.close()
    assert rec.error is None, rec.error
    return {'steps': n, 'outputs': {k: np.array(v) for k, v in out.items()},
            'messages': rec.messages_written}
