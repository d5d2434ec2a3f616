"""Steering actuators and driver models beside the steering system of model/.

* eps.py: the actuator element shared by the EPS motor (and later actuators): dead time in
  steps, saturation, first-order lag, rate limit, updated once per step outside RK4.
* driver.py: the hands-on driver (arm inertia, stiffness and damping holding a target angle).

Lane functions only (numba, inlined into model/'s kernels); docs/steering_interfaces.md.
"""
