"""The simulator's ROS topics by name: what each carries and its message type (no ROS imports).

One table for the node's publishers and subscribers, the Session's recorder, `vehicle_sim_bag
check` and the docs (docs/node.md lists them with units). Signs per ISO 8855, SI units.
"""
from __future__ import annotations

from . import reference_path as path_mod

# name -> (relative topic name, ROS type name). Names starting with '/' are absolute.
COMMAND_TOPICS = {
    'steering_wheel_angle_cmd': ('steering_wheel_angle_cmd', 'std_msgs/msg/Float64'),
    'steering_wheel_torque_cmd': ('steering_wheel_torque_cmd', 'std_msgs/msg/Float64'),
    'speed_cmd': ('speed_cmd', 'std_msgs/msg/Float64'),
    'rear_steer_angle_cmd': ('rear_steer_angle_cmd', 'std_msgs/msg/Float64'),
    'disturbance': ('disturbance', 'geometry_msgs/msg/Wrench'),
    # road.friction from a topic (a low-mu patch); applied and recorded as a parameter change
    'road_friction_cmd': ('road_friction_cmd', 'std_msgs/msg/Float64'),
    # EPS motor torque at the motor, N m (docs/steering_interfaces.md)
    'eps_motor_torque_cmd': ('eps_motor_torque_cmd', 'std_msgs/msg/Float64'),
    # steer-by-wire: road-wheel angle (rad) and hand-wheel feedback torque (N m) commands
    'road_wheel_angle_cmd': ('road_wheel_angle_cmd', 'std_msgs/msg/Float64'),
    'feedback_torque_cmd': ('feedback_torque_cmd', 'std_msgs/msg/Float64'),
    # 1 = throttle released (no drive force: the car coasts, 5.11), 0 = back to the speed law;
    # any speed_cmd returns to the speed law too
    'coast_cmd': ('coast_cmd', 'std_msgs/msg/Float64'),
    # vehicle.longitudinal_model force (docs/longitudinal.md): total drive torque at the wheels
    # (N m), total brake torque (N m, >= 0), longitudinal acceleration (m/s^2); the latest of
    # these and speed_cmd decides which drives
    'drive_torque_cmd': ('drive_torque_cmd', 'std_msgs/msg/Float64'),
    'brake_torque_cmd': ('brake_torque_cmd', 'std_msgs/msg/Float64'),
    'acceleration_cmd': ('acceleration_cmd', 'std_msgs/msg/Float64'),
}
FLOAT_OUTPUTS = ('yaw_rate', 'sideslip_angle', 'steering_wheel_torque', 'steering_wheel_angle',
                 'lateral_acceleration')
# More model outputs engineers look at, each a Float64 on its own topic (name = the
# model.OUTPUT_NAMES entry, so `vehicle_sim_bag check` compares them like the others).
SIGNAL_TOPICS = {
    'torsion_bar_torque': 'steering/torsion_bar_torque',      # N m, MT (5.22, 5.23)
    'assist_torque': 'steering/assist_torque',                # N m, MA at the pinion
    'road_wheel_angle': 'steering/road_wheel_angle',          # rad, delta (5.19)
    'road_wheel_rate': 'steering/road_wheel_rate',            # rad/s
    'lateral_force_front': 'tyres/lateral_force_front',       # N, FYF (5.4)
    'lateral_force_rear': 'tyres/lateral_force_rear',         # N, FYR
    'slip_angle_front': 'tyres/slip_angle_front',             # rad, alpha_F (5.8)
    'slip_angle_rear': 'tyres/slip_angle_rear',               # rad, alpha_R (5.9)
    # steer-by-wire (docs/steering_interfaces.md)
    'rack_actuator_force': 'steering/rack_actuator_force',    # N, at the rack
    'road_wheel_angle_reference': 'steering/road_wheel_angle_reference',  # rad
    'feedback_torque': 'steering/feedback_torque',            # N m, applied at the wheel
    # force longitudinal model (docs/longitudinal.md; 0 with speed_lag)
    'longitudinal_acceleration': 'longitudinal/acceleration',  # m/s^2, body x
    'wheel_speed_front': 'longitudinal/wheel_speed_front',    # rad/s
    'wheel_speed_rear': 'longitudinal/wheel_speed_rear',      # rad/s
    'slip_ratio_front': 'longitudinal/slip_ratio_front',      # -, kappa'
    'slip_ratio_rear': 'longitudinal/slip_ratio_rear',        # -
    'longitudinal_force_front': 'longitudinal/force_front',   # N, wheel frame
    'longitudinal_force_rear': 'longitudinal/force_rear',     # N
    'drive_torque': 'longitudinal/drive_torque',              # N m, applied
    'brake_torque': 'longitudinal/brake_torque',              # N m, applied
}
# The EPS controller's signals (docs/steering_interfaces.md): one sensor_msgs/JointState
# per joint, stamped with simulation time, one named joint each: name = joint name -> (topic,
# the model.OUTPUT_NAMES of its position, velocity and effort).
JOINT_TOPICS = {
    'torsion_bar': ('torsion_bar_torque',      # twist rad, rad/s; MT N m (5.23)
                    ('torsion_bar_twist', 'torsion_bar_twist_rate', 'torsion_bar_torque')),
    'eps_motor': ('motor_torque',              # at the motor: rad, rad/s, applied torque N m
                  ('motor_angle', 'motor_rate', 'motor_torque')),
    'rack': ('rack_force',                     # rack travel m, m/s; tie-rod force N (5.24)
             ('rack_travel', 'rack_velocity', 'rack_force')),
    'steering_wheel': ('steering_wheel_rate',  # dH rad, rad/s; driver torque MH N m
                       ('steering_wheel_angle', 'steering_wheel_rate', 'steering_wheel_torque')),
}
OUTPUT_TOPICS = {
    **{name: (name, 'std_msgs/msg/Float64') for name in FLOAT_OUTPUTS},
    **{name: (topic, 'std_msgs/msg/Float64') for name, topic in SIGNAL_TOPICS.items()},
    'status': ('status', 'std_msgs/msg/UInt32'),    # model.STATUS_* bits
    'odom': ('odom', 'nav_msgs/msg/Odometry'),
    'imu': ('imu', 'sensor_msgs/msg/Imu'),
    'joint_states': ('steering/joint_states', 'sensor_msgs/msg/JointState'),
    **{name: (topic, 'sensor_msgs/msg/JointState') for name, (topic, _) in JOINT_TOPICS.items()},
    'applied_inputs': ('applied_inputs', 'std_msgs/msg/Float64MultiArray'),
    # lateral errors to the reference path (vehicle_sim.reference_path), when there is one
    **{name: (name, 'std_msgs/msg/Float64') for name in path_mod.OUTPUTS},
    'clock': ('/clock', 'rosgraph_msgs/msg/Clock'),
    'diagnostics': ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray'),
}
# the reference path input (nav_msgs/Path), recorded at the boundary that applied it
PATH_TOPIC = {'reference_path': ('reference_path', 'nav_msgs/msg/Path')}
TOPICS = {**COMMAND_TOPICS, **OUTPUT_TOPICS, **PATH_TOPIC}
