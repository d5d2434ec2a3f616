"""Linear single-track vehicle with steering system: state, inputs, equations, RK4 integrator.

Equation numbers are those of Pfeffer & Braess, "Basics of Lateral Vehicle Dynamics"
(Steering Handbook ch. 5); shared/PHYSICS.md has them cleaned up. Signs: ISO 8855 (x forward,
y left, z up; a left turn has steer angle, yaw rate and lateral acceleration > 0).

The kernels are numba-compiled code over plain float64 arrays, indexed by the constants of
layout.py (X_* state, U_* input, P_* parameter, Y_* output). Inside, every vehicle is a "lane":
a column of 2-D arrays [row, lane] (dynamics.py explains the rules that keep a batch equal to
its single runs bit for bit). The subpackage:

* layout.py     the index: the vectors' layout, status bits, limits; pack(), initial_state(),
                inputs() (plain numpy)
* dynamics.py   the equations of motion per lane: steering torques, tyre forces, friction,
                dx/dt, the outputs
* integrate.py  the once-per-step actuator update, RK4 and commit; derivatives(), step(),
                run(), outputs(), Simulator
* batch.py      many vehicles per call on the same lanes: run_batch(), run_batch_outputs()
* kernel_cache.py  numba's cache stamp over every file the kernels compile (not only their own)

Everything public is importable from here (`from vehicle_sim import model; model.run(...)`).
"""
from . import kernel_cache  # noqa: F401  (before the kernels: their cache locator)
from .layout import *  # noqa: F401,F403  (the index: X_*, U_*, P_*, Y_*, STATUS_*, pack, ...)
from .integrate import (BLOCK, L_K, L_ROWS, L_XT, Simulator, derivatives,  # noqa: F401
                        outputs, run, step)
from .batch import run_batch, run_batch_outputs  # noqa: F401
