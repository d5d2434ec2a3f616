"""docs/angle_ramp.png: steering-wheel torque and rate of a 100 Hz angle-command ramp (1 rad/s at
80 km/h, default.yaml, 1 kHz physics) applied three ways: each command at its boundary (the
default), with steering.max_wheel_rate, and with angle_command_interpolation.

    .venv/bin/python tools/plot_angle_ramp.py [OUT.png]
"""
from __future__ import annotations

import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vehicle_sim import model, params  # noqa: E402
from vehicle_sim.session import Session  # noqa: E402

RAMP_RATE = 1.0        # rad/s of steering-wheel angle
COMMAND_STEPS = 10     # 100 Hz commands at 1 kHz physics
START, END = 1000, 3000


def ramp_run(**changes) -> np.ndarray:
    """Outputs at every physics step of the ramp (model.OUTPUT_NAMES columns)."""
    p = params.load(str(ROOT / 'config' / 'default.yaml')).replace(**changes)
    s = Session(p)
    out, y = [], np.empty(model.NY)
    for k in range(END):
        if k >= START and k % COMMAND_STEPS == 0:
            s.submit('steering_wheel_angle_cmd', RAMP_RATE * (k - START) * s.h_ns * 1e-9,
                     at_step=k)
        s.run_to(k)
        model.outputs(s.sim.x, s.sim.u, s.sim.P, y)
        out.append(y.copy())
    return np.array(out)


CASES = {'each command at its boundary (default)': {},
         'steering.max_wheel_rate = 1.2 rad/s': {'steering.max_wheel_rate': 1.2},
         'angle_command_interpolation = true': {'angle_command_interpolation': True}}


def main(path: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    t = np.arange(END) * 1e-3
    styles = ({'lw': 0.8}, {'lw': 1.0, 'ls': '--'}, {'lw': 2.0})
    for (label, changes), style in zip(CASES.items(), styles):
        Y = ramp_run(**changes)
        a1.plot(t, Y[:, model.Y_SW_TORQUE], label=label, **style)
        a2.plot(t, Y[:, model.Y_SW_RATE], label=label, **style)
    a1.set_ylabel('steering-wheel torque [N m]')
    a2.set_ylabel('steering-wheel rate [rad/s]')
    a2.set_xlabel('simulation time [s]')
    a1.set_xlim(0.9, 1.6)
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.ticklabel_format(axis='y', useOffset=False)
    a1.legend(fontsize=7)
    fig.suptitle(f'{RAMP_RATE:g} rad/s steering-wheel angle ramp sent at 100 Hz, 80 km/h, '
                 '1 kHz physics', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else str(ROOT / 'docs' / 'angle_ramp.png'))
