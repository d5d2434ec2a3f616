"""Other stacks' command interfaces, mapped onto the model's own commands (no ROS imports).

* steering_actuator.py: the steering actuator behind a commanded tyre angle (Autoware's
  Control.lateral.steering_tire_angle, ackermann_msgs' drive.steering_angle) and the drive
  commands such a message stands for.
* autoware.py: simple_planning_simulator's topics, message constants and the acknowledgements
  (gear, turn indicators, hazard lights) that vehicle_sim.ros.autoware publishes.

The ROS adapters are vehicle_sim.ros.autoware and vehicle_sim.ros.ackermann (docs/autoware.md).
"""
