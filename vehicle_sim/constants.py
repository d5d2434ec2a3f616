"""Physical constants and unit factors of vehicle_sim, each defined once.

Unit factors convert *to* SI: `80.0 * KMH` is 80 km/h in m/s, `5.0 * DEG` is 5 degrees in rad;
divide by them to show an SI value in the engineers' unit (`v / KMH` km/h, `a / G` g).
"""
from __future__ import annotations

import math

G = 9.80665             # m/s^2: standard gravity (ISO 80000-3), one "g" of lateral acceleration,
                        # and what an IMU at rest on a flat road reads upwards
ROAD_GRAVITY = 9.81     # m/s^2: the model's gravity in its axle loads, rolling resistance and
                        # friction limit: CommonRoad's value, so its vehicle models check the loads
                        # exactly (the closed forms and stored reference runs use it too)
KMH = 1.0 / 3.6         # m/s per km/h
DEG = math.pi / 180.0   # rad per degree
MAX_DEAD_TIME_STEPS = 16   # length of an actuator's dead-time register (whole physics steps):
                           # the state vector holds that many past commands per actuator
